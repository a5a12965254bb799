"""Counting and enumerating the candidates of an interspace (SPEC §4–5).

The heavy lifting is in the Rust core (``toposlice._core``); this module validates arguments,
makes one call and wraps the results in small immutable objects.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterator
from dataclasses import dataclass, field

from .. import _core
from ..errors import InfeasibleSingularitiesError
from .trees import TreeLike, as_parent_list

__all__ = [
    "SingularPoint",
    "Candidate",
    "count_candidates",
    "candidate_census",
    "minimum_singularities",
    "enumerate_candidates",
]

Contours = tuple[int, ...]


@dataclass(frozen=True, slots=True)
class SingularPoint:
    """One singular point of a candidate.

    Attributes
    ----------
    kind : {"e0", "e1_si", "e1_pc"}
        ``e0``: a contour vanishes (a peak or a pit); ``e1_si``: two sibling contours join;
        ``e1_pc``: a contour joins its child (a hole opens, or an island touches its hole).
    side : {"lower", "upper"}
        The slice whose tree the operator is applied to.
    joined : tuple of two tuples of int
        For ``e1``: the input contours making up each of the two contours that join (a joined
        contour of earlier joins lists all its input contours). For ``e0``: ``((j,), ())``.

    Notes
    -----
    Contour indices are positions in the slice's input (SPEC §1).
    """

    kind: str
    side: str
    joined: tuple[Contours, Contours]

    @property
    def contours(self) -> Contours:
        """Every input contour involved, ascending."""
        return tuple(sorted(self.joined[0] + self.joined[1]))


@dataclass(frozen=True, slots=True)
class Candidate:
    """One candidate of an interspace: a possible Reeb graph (SPEC §5).

    Attributes
    ----------
    index : int
        Position in the deterministic enumeration order (0 first).
    lower_e0, upper_e0 : tuple of int
        Contours of each slice that vanish (E0 sets, closed under descendants).
    lower_blocks, upper_blocks : tuple of tuple of int
        Blocks of each side: the contours that join into one. Block ``b`` is ``lower_blocks[b]``.
    lower_tree, upper_tree : tuple of int
        The reduced trees as parent lists over blocks (``-1`` is the VHC).
    matching : tuple of int
        ``matching[b]`` is the upper block matched with lower block ``b``; it is an
        isomorphism of the reduced trees.
    singular_points : tuple of SingularPoint
        Lower side first: its e0 points by contour index, then its joins in canonical order;
        then the upper side likewise. Their height order is not part of a candidate.
    rank : int or None
        Position in a ranking (0 = best), for candidates that come from one.
    cost : float or None
        The objective's cost, for ranked candidates (lower is better).

    Notes
    -----
    ``index`` is the position in enumeration order; it is ``None`` for ranked candidates.
    """

    index: int | None
    lower_e0: Contours
    upper_e0: Contours
    lower_blocks: tuple[Contours, ...]
    upper_blocks: tuple[Contours, ...]
    lower_tree: tuple[int, ...]
    upper_tree: tuple[int, ...]
    matching: tuple[int, ...]
    singular_points: tuple[SingularPoint, ...]
    rank: int | None = None
    cost: float | None = None
    # `components`, made once (the whole-stack programmes read it many times)
    _components: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def singularities(self) -> int:
        """Number of singular points, ``m + n - 2c``."""
        return len(self.singular_points)

    @property
    def components(self) -> tuple[tuple[Contours, Contours], ...]:
        """Connected pieces of the surface in the interspace, as (lower, upper) contours.

        Matched block pairs in lower-block order, then each lower E0 contour alone, then each
        upper E0 contour alone.
        """
        made = self._components
        if made is None:
            pairs = tuple((blk, self.upper_blocks[self.matching[b]]) for b, blk in enumerate(self.lower_blocks))
            made = pairs + tuple(((j,), ()) for j in self.lower_e0) + tuple(((), (j,)) for j in self.upper_e0)
            object.__setattr__(self, "_components", made)
        return made

    def to_dict(self) -> dict:
        """A JSON-ready dictionary of the candidate."""
        out = {
            "index": self.index,
            "singularities": self.singularities,
            "components": [[list(lo), list(up)] for lo, up in self.components],
            "lower": {"e0": list(self.lower_e0), "blocks": [list(b) for b in self.lower_blocks],
                      "tree": list(self.lower_tree)},
            "upper": {"e0": list(self.upper_e0), "blocks": [list(b) for b in self.upper_blocks],
                      "tree": list(self.upper_tree)},
            "matching": list(self.matching),
            "singular_points": [
                {"kind": p.kind, "side": p.side, "contours": list(p.contours),
                 "joined": [list(p.joined[0]), list(p.joined[1])]}
                for p in self.singular_points
            ],
        }
        if self.rank is not None:
            out["rank"] = self.rank
            out["cost"] = self.cost
        return out


def _singularities(value) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InfeasibleSingularitiesError(f"singularities must be an integer or None, got {value!r}")
    if int(value) >= 2**62:
        raise InfeasibleSingularitiesError(f"{int(value)} singular points is out of range")
    return int(value)


def count_candidates(lower: TreeLike, upper: TreeLike, *, singularities: int | None = None) -> int:
    """Count the candidates of an interspace exactly, without enumerating them.

    Parameters
    ----------
    lower, upper : int or (n,) sequence of int
        The contour trees of the lower and the upper slice: a number of contours side by side,
        or a parent list (``-1`` is the VHC).
    singularities : int, optional
        Number of singular points. ``None`` (default) is the interspace's minimum.

    Returns
    -------
    int
        The exact number of candidates (a Python ``int``, however large).

    Raises
    ------
    InvalidTreeError
        For a malformed tree.
    InfeasibleSingularitiesError
        For a number of wrong parity or outside the feasible range.
    TooLargeError
        For nested slices too large to count exactly (flat slices of any size and nested
        slices of up to 12 contours are always counted).

    Notes
    -----
    The count is symmetric in the two slices. With flat slices of ``m`` and ``n`` contours and
    ``c`` blocks it is ``c! S(m+1, c+1) S(n+1, c+1)``.

    Examples
    --------
    >>> count_candidates(7, 6, singularities=3)
    670320
    >>> count_candidates(3, 3)
    6
    >>> count_candidates([-1, 0], 2)
    6
    """
    lo, up = as_parent_list(lower, "lower"), as_parent_list(upper, "upper")
    return _core.count(lo, up, _singularities(singularities))


def candidate_census(lower: TreeLike, upper: TreeLike) -> dict[int, int]:
    """Every feasible number of singular points of an interspace, with its number of candidates.

    Parameters
    ----------
    lower, upper : int or (n,) sequence of int
        The contour trees (see :func:`count_candidates`).

    Returns
    -------
    dict of int to int
        ``{singular points: candidates}``, ascending, nonzero counts only. The first key is the
        minimum number of singular points.

    Examples
    --------
    >>> candidate_census(2, 2)
    {0: 2, 2: 9, 4: 1}
    """
    lo, up = as_parent_list(lower, "lower"), as_parent_list(upper, "upper")
    return dict(_core.census(lo, up))


def minimum_singularities(lower: TreeLike, upper: TreeLike) -> int:
    """The minimum number of singular points of an interspace, ``m + n - 2 c_max``.

    Examples
    --------
    >>> minimum_singularities(7, 6)
    1
    >>> minimum_singularities([-1, 0], 2)
    2
    """
    lo, up = as_parent_list(lower, "lower"), as_parent_list(upper, "upper")
    return _core.min_singularities(lo, up)


def _blocks(fate: list[int], nblocks: int) -> tuple[Contours, ...]:
    out: list[list[int]] = [[] for _ in range(nblocks)]
    for j, b in enumerate(fate):
        if b >= 0:
            out[b].append(j)
    return tuple(tuple(b) for b in out)


def _wrap(index: int | None, raw, rank: int | None = None, cost: float | None = None) -> Candidate:
    lf, lt, uf, ut, matching, points = raw
    return Candidate(
        index=index,
        lower_e0=tuple(j for j, b in enumerate(lf) if b < 0),
        upper_e0=tuple(j for j, b in enumerate(uf) if b < 0),
        lower_blocks=_blocks(lf, len(lt)),
        upper_blocks=_blocks(uf, len(ut)),
        lower_tree=tuple(lt),
        upper_tree=tuple(ut),
        matching=tuple(matching),
        singular_points=tuple(SingularPoint(k, s, (tuple(a), tuple(b))) for k, s, a, b in points),
        rank=rank,
        cost=cost,
    )


def enumerate_candidates(
    lower: TreeLike, upper: TreeLike, *, singularities: int | None = None, batch: int = 1024
) -> Iterator[Candidate]:
    """Iterate lazily over every candidate of an interspace, in a deterministic order.

    Parameters
    ----------
    lower, upper : int or (n,) sequence of int
        The contour trees (see :func:`count_candidates`).
    singularities : int, optional
        Number of singular points; ``None`` (default) is the minimum.
    batch : int, optional
        How many candidates to fetch from the core at a time.

    Yields
    ------
    Candidate
        Each candidate once. Memory stays O(contours + batch) however many there are.

    Raises
    ------
    InvalidTreeError, InfeasibleSingularitiesError
        Raised at the call, before the first candidate.

    Notes
    -----
    The order: lower transforms (the identity first, then with more joins and vanishings),
    for each the upper transforms whose reduced tree has the same shape, for each pair the
    isomorphisms of the two reduced trees.

    Examples
    --------
    >>> cands = list(enumerate_candidates(2, 2))
    >>> len(cands)
    2
    >>> cands[1].components
    (((0,), (1,)), ((1,), (0,)))
    >>> next(enumerate_candidates(2, 1)).singular_points[0].kind
    'e1_si'
    """
    lo, up = as_parent_list(lower, "lower"), as_parent_list(upper, "upper")
    if int(batch) < 1:
        raise ValueError("batch must be at least 1")
    it = _core.CandidateIterator(lo, up, _singularities(singularities))
    return _generate(it, int(batch))


def _generate(it, batch: int) -> Iterator[Candidate]:
    index = 0
    while True:
        raws = it.next_batch(batch)
        if not raws:
            return
        for raw in raws:
            yield _wrap(index, raw)
            index += 1
