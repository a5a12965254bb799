"""Ranking the candidates of an interspace by a geometric objective (exact k best).

Objectives (``objective=``), each a sum over the parts of a candidate — a matched part joins a
lower block ``A`` with an upper block ``B``; a vanishing contour is a part alone. ``h`` is the
slice spacing, distances are in the stack's units, every term is dimensionless:

``"overlap"`` (default)
    matched part: ``w_cover Σ_x f(x) (1 - cover(x)) + w_overlap (1 - IoU(A, B))
    + w_distance gap(A, B) / h + w_join MST / h + w_singular_point (|A| + |B| - 2)``, where
    ``cover(x)`` is the fraction of contour ``x``'s region that the other side's block covers
    once both are projected on one plane (summed over every contour of the part, so that a
    small contour counts as much as a large one) and ``f(x) = min(1, r_x / (cover_radius h))``
    lets a contour small against the spacing shift sideways within the interspace, IoU the overlap of the two blocks' regions (a
    block's region is its outer contours minus its holes), ``gap`` the distance between those
    regions (0 when they overlap), and MST the weight of the minimum spanning tree of the
    boundary gaps between the contours of each block (the gaps its joins must bridge).
    vanishing contour ``x`` of area ``a``: ``w_singular_point + w_vanish r / h
    + w_buried buried(x)`` with ``r = sqrt(a / pi)`` (a large contour closing within one
    spacing is implausible) and ``buried(x)`` the fraction of ``x``'s interior that the other
    slice covers with the same kind of region (material over a vanishing outer contour, void
    over a vanishing hole): a contour whose cap would run into the other slice's region is
    more likely joined than closed.
    Default weights (tuned on the shared meshes, ``benchmarks/topology_accuracy.py``):
    singular_point 0.6, cover 1, cover_radius 1, overlap 0, distance 0.5, join 0.2,
    vanish 0.5, buried 3.

``"paper"``
    The paper's: fewer singular points first (``w_singular_point`` = 1000), then shorter
    distances between the contours that a candidate connects:
    ``w_distance |centroid(A) - centroid(B)| / h + w_join MST / h`` per matched part
    (area-weighted centroids). Default weights: distance 1, join 1.

The search is a branch and bound whose bound is an admissible assignment relaxation, so the
k best are exact; only a node limit can stop it early, and the result then says so
(``exhaustive=False``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import _core
from ..errors import OutOfRangeError, TooLargeError
from ..geometry.predicates import _pack
from .candidates import Candidate, _singularities, _wrap

__all__ = ["OBJECTIVES", "Ranking", "rank_interspace"]

OBJECTIVES = ("overlap", "paper")
DEFAULT_OBJECTIVE = "overlap"
NODE_LIMIT = 200_000_000


@dataclass(frozen=True)
class Ranking:
    """The k best candidates of an interspace.

    Attributes
    ----------
    candidates : tuple of Candidate
        Best first; each has ``rank`` (0-based) and ``cost``. Ties are broken by the
        candidates' parts, deterministically.
    objective : str
    singularities : int or None
        The number asked for; ``None`` means it was chosen by the objective across every
        feasible number.
    exhaustive : bool
        True when the k best are exact (always, unless the node limit stopped the search).
    nodes : int
        Search nodes visited (when exhaustive), or complete candidates evaluated (when not).
    total : int or None
        Exact number of candidates in scope (at ``singularities``, or over every number);
        None where the interspace is beyond exact counting. Counted when first asked for.
    left_out : int or None
        0 when exhaustive; otherwise how many candidates of ``total`` the search did not
        evaluate (any of them might belong in the k best), None when ``total`` is unknown.
    """

    candidates: tuple[Candidate, ...]
    objective: str
    singularities: int | None
    exhaustive: bool
    nodes: int
    trees: tuple = field(default=((), ()), repr=False)

    @cached_property
    def total(self) -> int | None:
        lo_t, up_t = (list(t) for t in self.trees)
        s = self.singularities
        try:
            return _core.count(lo_t, up_t, s) if s is not None else sum(c for _, c in _core.census(lo_t, up_t))
        except TooLargeError:
            return None  # beyond exact counting (the ranking itself is unaffected)

    @property
    def left_out(self) -> int | None:
        if self.exhaustive:
            return 0
        return None if self.total is None else max(self.total - self.nodes, 0)

    def __len__(self) -> int:
        return len(self.candidates)

    def __iter__(self):
        return iter(self.candidates)

    def __getitem__(self, i):
        return self.candidates[i]

    @property
    def best(self) -> Candidate | None:
        return self.candidates[0] if self.candidates else None


def check_objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise OutOfRangeError(f"unknown objective {objective!r}; allowed: {', '.join(map(repr, OBJECTIVES))}")
    return objective


def rank_interspace(lower, upper, *, k: int = 20, singularities: int | None = None,
                    objective: str = DEFAULT_OBJECTIVE, weights: dict | None = None,
                    node_limit: int = NODE_LIMIT, _brute: bool = False) -> Ranking:
    """Rank the candidates between two slices (see :meth:`toposlice.Interspace.ranked`)."""
    check_objective(objective)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise OutOfRangeError(f"k must be a non-negative integer, got {k!r}")
    s = _singularities(singularities)
    lp, lo = _pack(lower.contours)
    up, uo = _pack(upper.contours)
    w = [(str(a), float(b)) for a, b in (weights or {}).items()]
    raws, exhaustive, nodes = _core.rank(lp, lo, lower.contour_tree(), up, uo, upper.contour_tree(),
                                         float(upper.z - lower.z), objective, w, int(k), s, int(node_limit), _brute)
    cands = tuple(_wrap(None, raw[2:], rank=r, cost=raw[0]) for r, raw in enumerate(raws))
    return Ranking(candidates=cands, objective=objective, singularities=s, exhaustive=exhaustive, nodes=nodes,
                   trees=(tuple(lower.contour_tree()), tuple(upper.contour_tree())))
