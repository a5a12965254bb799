"""The one union-find of the Python side (small graphs: contours, pieces of a stack).

Large graphs (the faces and corners of a mesh) go to the core in one call
(:func:`toposlice.mesh.check.graph_labels`, ``meshcheck::graph_components``).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable

__all__ = ["UnionFind"]


class UnionFind:
    """Disjoint sets over hashable items (integers ``0 .. n-1`` when built from ``n``).

    Examples
    --------
    >>> uf = UnionFind(4)
    >>> uf.union(0, 2); uf.union(3, 2)
    >>> uf.find(3) == uf.find(0), uf.count()
    (True, 2)
    """

    __slots__ = ("_parent",)

    def __init__(self, items: int | Iterable[Hashable] = 0):
        # integers 0 .. n-1: a list (fast); other items: a dict
        self._parent = list(range(items)) if isinstance(items, int) else {x: x for x in items}

    def find(self, x):
        """The representative of ``x``'s set (path halving)."""
        parent = self._parent
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def union(self, a, b) -> None:
        """Join the sets of ``a`` and ``b`` (the set keeps ``a``'s representative)."""
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self._parent[rb] = ra

    def count(self, items=None) -> int:
        """The number of distinct sets among ``items`` (default: all)."""
        if items is None:
            items = range(len(self._parent)) if isinstance(self._parent, list) else self._parent
        return len({self.find(x) for x in items})
