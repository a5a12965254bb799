"""Whole-stack topologies: one candidate per interspace, its surface's components and genus.

The surface of a stack is made of one piece per component of every interspace (a sphere with
one hole per contour it joins: Euler characteristic ``2 - b``) and a cap (a disc) on every
contour of the first and of the last slice. So

    χ = Σ_components (2 − b) + (contours of the first slice) + (contours of the last slice),

the number of connected pieces ``k`` of the surface follows from which contours the
components join, and the total genus is ``G = k − χ / 2`` (for a closed orientable surface,
``χ = Σ (2 − 2 g_i)``).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["StackTopology", "k_best_topologies", "surface_summary"]


def surface_summary(slice_sizes: Sequence[int], components_per_interspace: Sequence) -> tuple[int, int, int]:
    """(connected pieces, Euler characteristic, total genus) of a whole-stack topology.

    Parameters
    ----------
    slice_sizes : sequence of int
        Contours of each slice, lowest first.
    components_per_interspace : sequence of iterables of (lower contours, upper contours)
        For interspace ``i``, its components (SPEC §5): lower indices in slice ``i``, upper in
        slice ``i + 1``.

    Examples
    --------
    Two slices of one contour each, joined: a closed tube capped at both ends, a sphere.

    >>> surface_summary([1, 1], [[((0,), (0,))]])
    (1, 2, 0)
    """
    offset = [0]
    for n in slice_sizes:
        offset.append(offset[-1] + n)
    parent = list(range(offset[-1]))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    chi = 0
    for i, comps in enumerate(components_per_interspace):
        for lower, upper in comps:
            nodes = [offset[i] + j for j in lower] + [offset[i + 1] + j for j in upper]
            chi += 2 - len(nodes)
            for x in nodes[1:]:
                ra, rb = find(nodes[0]), find(x)
                if ra != rb:
                    parent[rb] = ra
    if slice_sizes:
        chi += slice_sizes[0] + (slice_sizes[-1] if len(slice_sizes) > 1 else 0)
    pieces = len({find(x) for x in range(offset[-1])})
    genus = pieces - chi // 2
    return pieces, chi, genus


@dataclass(frozen=True)
class StackTopology:
    """One candidate per interspace, with the total cost and the surface it makes.

    Attributes
    ----------
    choices : tuple of Candidate
        ``choices[i]`` for interspace ``i``.
    cost : float
        Sum of the candidates' costs.
    components : int
        Connected pieces of the closed surface.
    euler_characteristic : int
    genus : int
        Total genus (sum over the pieces).
    """

    choices: tuple
    cost: float
    components: int
    euler_characteristic: int
    genus: int

    @classmethod
    def of(cls, slice_sizes, choices) -> "StackTopology":
        k, chi, g = surface_summary(slice_sizes, [c.components for c in choices])
        return cls(tuple(choices), float(sum(c.cost or 0.0 for c in choices)), k, chi, g)


def k_best_topologies(slice_sizes, rankings, k: int) -> list[StackTopology]:
    """The ``k`` best whole-stack topologies from per-interspace rankings (exact when every
    ranking holds at least ``k`` candidates or all of its interspace's)."""
    lists = [list(r.candidates) for r in rankings]
    if any(not lst for lst in lists):
        return []
    start = (0,) * len(lists)
    cost = lambda idx: sum(lists[i][j].cost for i, j in enumerate(idx))  # noqa: E731
    heap = [(cost(start), start)]
    seen = {start}
    out = []
    while heap and len(out) < k:
        c, idx = heapq.heappop(heap)
        out.append(StackTopology.of(slice_sizes, [lists[i][j] for i, j in enumerate(idx)]))
        for i in range(len(idx)):
            if idx[i] + 1 < len(lists[i]):
                nxt = idx[:i] + (idx[i] + 1,) + idx[i + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    heapq.heappush(heap, (cost(nxt), nxt))
    return out
