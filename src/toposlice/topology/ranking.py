"""Ranking the candidates of an interspace by a geometric objective (exact k best).

Objectives (``objective=``), each a sum over the parts of a candidate — a matched part joins a
lower block ``A`` with an upper block ``B``; a vanishing contour is a part alone. ``h`` is the
slice spacing, distances are in the stack's units, every term is dimensionless:

``"overlap"`` (default)
    matched part: ``w_cover Σ_x f(x) (1 - cover(x)) + w_overlap (1 - IoU(A, B))
    + w_distance gap(A, B) / h + w_join MST / h + w_singular_point (|A| + |B| - 2)``, where
    ``cover(x)`` is the fraction of contour ``x``'s region that the other side's block covers
    once both are projected on one plane (summed over every contour of the part, so that a
    small contour counts as much as a large one) — with ``cover_reach`` ρ > 0, the fraction
    within ρ h of the block's region (a surface between two slices may lean: a thin limb cut
    at a coarse spacing moves sideways by more than its width), measured on up to 128 sample
    points of ``x`` — and ``f(x) = min(1, r_x / (cover_radius h))``
    lets a contour small against the spacing shift sideways within the interspace, IoU the overlap of the two blocks' regions (a
    block's region is its outer contours minus its holes), ``gap`` the distance between those
    regions (0 when they overlap), and MST the weight of the minimum spanning tree of the
    boundary gaps between the contours of each block (the gaps its joins must bridge).
    vanishing contour ``x`` of area ``a``: ``w_singular_point + w_vanish r / h
    + w_buried f(x) buried(x)`` with ``r = sqrt(a / pi)`` (a large contour closing within one
    spacing is implausible) and ``buried(x)`` the fraction of ``x``'s interior that the other
    slice covers with the same kind of region (material over a vanishing outer contour, void
    over a vanishing hole): a contour whose cap would run into the other slice's region is
    more likely joined than closed, unless it is small against the spacing (``f(x)`` as for
    the cover: a speck of a planning system closes within the interspace); plus
    ``w_continuation f(x) continuation(x)`` where the interspace lies in a stack: how well ``x``,
    carried on as it moves from its slice's neighbour beyond the interspace, lands on the other
    slice's region (:func:`continuation_scores`): a limb that goes on is more likely joined
    than ended. Where the interspace lies in a stack a matched part also pays
    ``w_drift Σ_x f(x) drift(x, B_x)``: for each member ``x``, carried on in the same way, how
    far from the nearest member of the other block (of its depth parity) it lands
    (:func:`drift_scores`, ``1 - exp(-d / r)``): a limb that ends is not matched with a branch
    beside it. And every matched part pays its area change, ``w_area_change g |ln(a(A) / a(B))|``
    with ``a`` a block's area (its outer contours minus its holes) and ``g = min(1, r /
    (cover_radius h))``, ``r`` the equivalent radius of the smaller block: a cross-section large
    against the spacing keeps its area from slice to slice, so the contours a part joins add up
    to what they join (a limb's tip or a branch that starts, small against the spacing, may
    grow or shrink fast).
    Default weights (session 2, tuned on the shared meshes): singular_point 0.6, cover 1,
    cover_radius 1, overlap 0, distance 0.5, join 0.2, vanish 0.5, buried 3; continuation,
    drift and area_change fitted with those fixed (issue 13, ``--cross-validate
    --fixed-weights``). The weights that the
    leave-one-mesh-out protocol of ``benchmarks/topology_accuracy.py --cross-validate`` fits
    score better held out but make the exact search several times slower (``benchmarks/RESULTS.md``).

``"paper"``
    The paper's: fewer singular points first (``w_singular_point`` = 1000), then shorter
    distances between the contours that a candidate connects:
    ``w_distance |centroid(A) - centroid(B)| / h + w_join MST / h`` per matched part
    (area-weighted centroids). Default weights: distance 1, join 1.

The search is a branch and bound whose bound is an admissible assignment relaxation, so the
k best are exact; only its budget can stop it early, and the result then says so
(``exhaustive=False``).

Budget and the fast path for many islands: the exact search of one interspace runs for at most
``time_limit`` seconds (default :data:`SEARCH_TIME_LIMIT`, 2 s; the CLI's ``--search-time``)
and ``node_limit`` nodes. When it does not finish (dozens of small islands a slice, as in a
speckled label map), and the number of singular points is left to the objective, the
interspace is split into *clusters*: the top-level contours (each with what it contains) of
both slices whose bounding boxes lie within a distance of each other (the spacing, halved
until every cluster has at most :data:`CLUSTER_CONTOURS` contours, down to bounding boxes that
touch). Contours of different clusters are never joined; each cluster is ranked exactly, and
the k best sums are combined. Every cost term is local (regions that do not overlap neither
cover nor bury each other), so a candidate's cost is the same as the whole interspace's
objective gives it, but candidates that join contours of two clusters are not considered: the
result says ``exhaustive=False`` and ``method="clusters"``. An interspace with more than
:data:`EXACT_CONTOURS` contours (both slices; a slice of hundreds of islands) goes to the
clusters directly, since each node of the exact search solves an assignment of that size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import _core
from ..errors import OutOfRangeError, TooLargeError
from ..geometry.predicates import _pack
from .candidates import Candidate, _singularities, _wrap

__all__ = ["OBJECTIVES", "WEIGHTS", "TERMS", "CALIBRATION", "Ranking", "rank_interspace", "inexact_note", "clusters",
           "cost_terms", "confidence_from_margin", "continuation_scores", "drift_scores"]

#: The objectives by name (defined in the core's ``rank`` module: adding one there adds it here,
#: to the API's checks and to the CLI's choices).
OBJECTIVES = tuple(_core.OBJECTIVES)
#: The weights an objective takes by name (``weights={name: value}``).
WEIGHTS = tuple(_core.WEIGHTS)
#: The overlap objective's terms, in the order of :func:`cost_terms` (each multiplied by the
#: weight of the same name).
TERMS = tuple(_core.TERMS)
#: The overlap objective's default ``cover_reach`` (in slice spacings).
DEFAULT_COVER_REACH = float(_core.COVER_REACH)
DEFAULT_OBJECTIVE = "overlap"
NODE_LIMIT = 200_000_000
#: seconds the exact search of one interspace may take before the cluster fast path
SEARCH_TIME_LIMIT = 2.0
#: largest cluster of the fast path (contours of both slices)
CLUSTER_CONTOURS = 12
#: an interspace with more contours than this (both slices) goes straight to the fast path
EXACT_CONTOURS = 48
#: The confidence of an interspace's top candidate, a logistic function of its margin ``m``
#: over the second (``min(m, MARGIN_CAP)`` and ``log(m + 1e-3)``): ``p = σ(b0 + b1 m + b2 log(m +
#: 1e-3))``. Fitted by ``benchmarks/topology_accuracy.py --cross-validate`` on all shared meshes
#: (its held-out reliability table is in ``benchmarks/RESULTS.md``), for the default objective
#: and weights with the number of singular points chosen by the objective.
CALIBRATION = (-0.22912099532463262, 2.8042908985572943, 0.0582231550566217)
MARGIN_CAP = 50.0
#: The highest confidence of a top candidate that has a second one.
MOST_CONFIDENT = 1.0 - 1e-9


def confidence_from_margin(margin: float, calibration=CALIBRATION) -> float:
    """The calibrated probability that a top candidate is right, from its margin (see
    :data:`CALIBRATION`; the cross-validation passes each fold's own ``calibration``); 1.0
    for an interspace with a single candidate (``margin`` inf), at most
    :data:`MOST_CONFIDENT` otherwise.

    Examples
    --------
    >>> confidence_from_margin(float("inf"))
    1.0
    >>> 0.5 < confidence_from_margin(0.5) < confidence_from_margin(5.0) < 1.0
    True
    """
    if margin == float("inf"):
        return 1.0
    b0, b1, b2 = calibration
    m = min(max(float(margin), 0.0), MARGIN_CAP)
    if b1 < 0 < b2:  # never less confident for a larger margin: stop at the curve's peak
        m = min(m, -b2 / b1)
    z = b0 + b1 * m + b2 * float(np.log(m + 1e-3))
    # (a finite margin is never certainty: the logistic would round to 1.0 past a margin of
    # about 14; 1.0 is kept for an interspace with no second candidate)
    return min(float(1.0 / (1.0 + np.exp(-z))), MOST_CONFIDENT)


#: largest k (the core counts in 64 bits)
MAX_K = 2**62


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
        True when the k best are exact (always, unless the budget stopped the search).
    method : {"exact", "clusters", "partial"}
        ``"exact"``: the branch and bound finished; ``"clusters"``: the fast path (see the
        module notes); ``"partial"``: the best found when the budget ran out.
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
    method: str = "exact"
    custom_weights: bool = False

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
    def margin(self) -> float | None:
        """Cost of the second candidate minus the best's (inf with a single candidate; None when
        the ranking holds one candidate of several, ``k=1``)."""
        if len(self.candidates) >= 2:
            return float(self.candidates[1].cost - self.candidates[0].cost)
        if len(self.candidates) == 1 and self.total == 1:
            return float("inf")
        return None

    @property
    def confidence(self) -> float | None:
        """Calibrated probability that the best candidate is the right one (from
        :attr:`margin`, see :func:`confidence_from_margin`); None without a margin, or for
        another objective, other weights or a fixed number of singular points (the
        calibration holds for the defaults only)."""
        m = self.margin
        if m is None or self.objective != DEFAULT_OBJECTIVE or self.singularities is not None or self.custom_weights:
            return None
        return confidence_from_margin(m)

    @property
    def best(self) -> Candidate | None:
        return self.candidates[0] if self.candidates else None


def check_objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise OutOfRangeError(f"unknown objective {objective!r}; allowed: {', '.join(map(repr, OBJECTIVES))}")
    return objective


def continuation_scores(interspace) -> tuple[np.ndarray, np.ndarray]:
    """The continuation score of each contour of an interspace's two slices: ``(lower (m,)
    float64, upper (n,) float64)``, each in [0, 1].

    Notes
    -----
    A contour of the lower slice is read as continuing from the contour of its depth parity
    nearest to it on the slice below (``interspace.below``: regions that overlap, the largest
    overlap first, or boundaries within 2 equivalent radii r). Carried on at the same step,
    its area centroid c would reach ``2 c - c_below`` on the upper plane; its score is
    ``exp(-d / r)``, d the distance from there to the nearest upper region of its parity (0
    inside one; 0 beyond 20 r). The upper slice's contours alike, from ``interspace.above``
    toward the lower plane. Without a slice beyond (the ends of the stack), or with no contour
    near enough on it, a score is 0. A contour that would land on the other slice, yet
    vanishes in the interspace, is less plausible: the overlap objective charges its score
    times the ``continuation`` weight, scaled as the cover term is (``min(1, r / (cover_radius
    h))``: a speck small against the spacing may end within the interspace whatever its
    neighbours do).

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    >>> st = ContourStack.from_slices([(0.0, [sq(0, 4)]), (1.0, [sq(2, 4)]), (2.0, [sq(4, 4)])])
    >>> lower, upper = continuation_scores(st.interspace(1))
    >>> float(lower[0]), float(upper[0])  # the square moves 2 a slice: it lands on the next
    (1.0, 0.0)
    """
    lower, upper, _, _ = _continuation(interspace)
    return lower, upper


def drift_scores(interspace) -> tuple[np.ndarray, np.ndarray]:
    """How far from each contour of the interspace's other slice each contour would land,
    carried on as it moves from the slice beyond: ``(lower (m, n) float64, upper (n, m)
    float64)``, each in [0, 1] (m, n the lower and upper slices' contours).

    Notes
    -----
    A contour x of equivalent radius r, carried on from the slice beyond as in
    :func:`continuation_scores`, would reach the point p on the other plane; its drift toward
    contour j of the other slice, of its depth parity, is ``1 - exp(-d / r)``, d the distance
    from p to j's region (0 inside it). With nothing to carry on from (the ends of the stack, a
    contour that starts here), or toward a contour of the other parity, a drift is 0. The
    overlap objective charges a matched part, for each of its members, the least drift toward
    a member of the other block of its parity (a member with none there, a hole in a part
    whose other block has none, its least toward any contour of its parity on the other
    slice), times ``min(1, r / (cover_radius h))`` as the cover term (a speck small against the
    spacing may shift sideways whatever its neighbours did) and the ``drift`` weight: a limb
    that ends is not matched with a branch beside it.

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    >>> st = ContourStack.from_slices([(0.0, [sq(0, 2)]), (1.0, [sq(0, 2)]), (2.0, [sq(0, 2), sq(20, 2)])])
    >>> lower, upper = drift_scores(st.interspace(1))
    >>> lower.shape, float(lower[0, 0]), round(float(lower[0, 1]), 3)  # straight on: onto the first
    ((1, 2), 0.0, 1.0)
    """
    _, _, lower, upper = _continuation(interspace)
    return lower, upper


def _continuation(interspace) -> tuple:
    """(lower scores (m,), upper scores (n,), lower drifts (m, n), upper drifts (n, m)): one core
    call per slice (see :func:`continuation_scores`, :func:`drift_scores`)."""
    out = []
    for sl, beyond, toward in ((interspace.lower, interspace.below, interspace.upper),
                               (interspace.upper, interspace.above, interspace.lower)):
        m, n = len(sl.contours), len(toward.contours)
        if beyond is None or not m or not len(beyond.contours) or not n:
            out.append((np.zeros(m), np.zeros((m, n))))
            continue
        (bp, bo), (xp, xo), (tp, to) = beyond._packed(), sl._packed(), toward._packed()
        scores, drift = _core.continuation(bp, bo, list(beyond.depths()), xp, xo, list(sl.depths()),
                                           tp, to, list(toward.depths()))
        out.append((np.asarray(scores, dtype=np.float64), np.asarray(drift, dtype=np.float64).reshape(m, n)))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def rank_interspace(lower, upper, *, k: int = 20, singularities: int | None = None,
                    objective: str = DEFAULT_OBJECTIVE, weights: dict | None = None,
                    node_limit: int = NODE_LIMIT, time_limit: float | None = None,
                    fast_path: bool = True, continuation=None, drift=None, _brute: bool = False) -> Ranking:
    """Rank the candidates between two slices (see :meth:`toposlice.Interspace.ranked`).

    ``time_limit``: seconds for the exact search (default :data:`SEARCH_TIME_LIMIT`;
    ``math.inf`` for none); ``fast_path``: when it runs out, rank by clusters (module notes);
    ``continuation``: the contours' continuation scores (:func:`continuation_scores`), or
    None for none (two slices without a stack around them); ``drift``: their drifts
    (:func:`drift_scores`), or None for none.
    """
    import dataclasses

    if continuation is not None:
        continuation = tuple(np.ascontiguousarray(c, dtype=np.float64) for c in continuation)
        if len(continuation) != 2 or continuation[0].shape != (len(lower.contours),) \
                or continuation[1].shape != (len(upper.contours),):
            raise OutOfRangeError("continuation must be two arrays, one score per contour of each slice")
    if drift is not None:
        m, n = len(lower.contours), len(upper.contours)
        drift = tuple(np.ascontiguousarray(d, dtype=np.float64) for d in drift)
        if len(drift) != 2 or drift[0].shape != (m, n) or drift[1].shape != (n, m):
            raise OutOfRangeError(f"drift must be two arrays of shapes ({m}, {n}) and ({n}, {m}), one value per "
                                  "contour and contour of the other slice")
    context = _Context(continuation, drift) if continuation is not None or drift is not None else None
    r = _rank_interspace(lower, upper, k=k, singularities=singularities, objective=objective, weights=weights,
                         node_limit=node_limit, time_limit=time_limit, fast_path=fast_path, _brute=_brute,
                         continuation=context)
    return dataclasses.replace(r, custom_weights=bool(weights)) if weights else r


def check_search(k, time_limit, node_limit: int = NODE_LIMIT) -> float:
    """Checks a ranking's ``k``, ``time_limit`` and ``node_limit`` (typed errors), and returns
    the time limit in seconds (:data:`SEARCH_TIME_LIMIT` for None)."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise OutOfRangeError(f"k must be a non-negative integer, got {k!r}")
    if k > MAX_K:
        raise OutOfRangeError(f"k = {k} is too large (at most {MAX_K})")
    if isinstance(node_limit, bool) or not isinstance(node_limit, (int, np.integer)) or node_limit < 1:
        raise OutOfRangeError(f"node_limit must be a positive integer, got {node_limit!r}")
    t = SEARCH_TIME_LIMIT if time_limit is None else time_limit
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not (t >= 0):
        raise OutOfRangeError(f"time_limit must be a non-negative number of seconds, got {time_limit!r}")
    return float(t)


def _rank_interspace(lower, upper, *, k, singularities, objective, weights, node_limit, time_limit, fast_path,
                     _brute, continuation=None) -> Ranking:
    check_objective(objective)
    t = check_search(k, time_limit, node_limit)
    s = _singularities(singularities)
    w = _weights(weights)
    nodes = int(min(node_limit, 2**63 - 1))
    m, n = len(lower.contours), len(upper.contours)
    if m + n > EXACT_CONTOURS and s is None and fast_path and k > 0 and not _brute:
        # beyond exact search (each node's bound is an assignment of m x n): clusters only
        fast = _rank_by_clusters(lower, upper, k, objective, w, nodes, t, continuation)
        if fast is not None:
            return fast
    r = _rank_once(lower, upper, k, s, objective, w, nodes, t, _brute, continuation)
    if r.exhaustive or k == 0:
        return r
    fast = None
    if fast_path and s is None:
        fast = _rank_by_clusters(lower, upper, k, objective, w, nodes, t, continuation)
    if fast is not None and (not r.candidates or fast.candidates[0].cost <= r.candidates[0].cost + 1e-12):
        return fast
    if r.candidates:
        return r
    # the budget ran out before any candidate: every contour vanishes (always a candidate)
    if s is None or s == m + n:
        v = _rank_once(lower, upper, 1, m + n, objective, w, nodes, float("inf"), True, continuation)
        return Ranking(candidates=v.candidates, objective=objective, singularities=s, exhaustive=False,
                       nodes=0, trees=v.trees, method="partial")
    return r



def cost_terms(interspace, candidates, *, cover_radius: float = 1.0, cover_reach: float | None = None) -> np.ndarray:
    """The overlap objective's terms of each candidate: ``(n, len(TERMS)) float64`` in :data:`TERMS`
    order, so that a candidate's cost under weights ``w`` is ``terms @ [w[t] for t in TERMS]``
    (``cover_radius`` and ``cover_reach``, the default objective's where None, shape the
    ``cover`` term and are not multipliers).

    Parameters
    ----------
    interspace : Interspace
    candidates : sequence
        Candidates, or their components (sequences of ``(lower contours, upper contours)``).

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    >>> it = ContourStack.from_slices([(0.0, [sq(0, 4)]), (2.0, [sq(1, 3)])]).interspace(0)
    >>> w = dict(singular_point=0.6, overlap=0, cover=1, buried=3, join=0.2, vanish=0.5, distance=0.5, continuation=1,
    ...          drift=0.5, area_change=0.75)
    >>> best = it.ranked(1, weights=dict(w, cover_radius=1.0)).best
    >>> t = cost_terms(it, [best])
    >>> bool(np.isclose(t[0] @ [w[n] for n in TERMS], best.cost))
    True
    """
    lower, upper = interspace.lower, interspace.upper
    comps = [[(list(a), list(b)) for a, b in (c.components if isinstance(c, Candidate) else c)] for c in candidates]
    if not comps:
        return np.zeros((0, len(TERMS)))
    lp, lo = _packed(lower)
    up, uo = _packed(upper)
    (c_lo, c_up), (d_lo, d_up) = interspace.continuation(), interspace.drift()
    raw = _core.candidate_terms(lp, lo, list(lower.contour_tree()), up, uo, list(upper.contour_tree()),
                                float(upper.z - lower.z), float(cover_radius), comps,
                                (c_lo.tolist(), c_up.tolist()), (d_lo.ravel().tolist(), d_up.ravel().tolist()),
                                float(DEFAULT_COVER_REACH if cover_reach is None else cover_reach))
    return np.asarray(raw, dtype=np.float64).reshape(-1, len(TERMS))


def inexact_note(it, r: Ranking, time_limit: float | None) -> str:
    """The warning for a ranking of interspace ``it`` that is not exact (API words)."""
    how = "ranked by clusters of nearby contours" if r.method == "clusters" else "the best candidate found is used"
    return (f"interspace {it.index} ({len(it.lower)} and {len(it.upper)} contours) was not ranked exactly within "
            f"search_time ({SEARCH_TIME_LIMIT if time_limit is None else time_limit:g} s): {how}")


def _weights(weights) -> list:
    if weights is None:
        return []
    if not isinstance(weights, dict):
        raise OutOfRangeError(f"weights must be a dict of name -> number, got {type(weights).__name__}")
    out = []
    for a, b in weights.items():
        if isinstance(b, bool) or not isinstance(b, (int, float, np.integer, np.floating)) or not np.isfinite(b):
            raise OutOfRangeError(f"weight {a!r} must be a finite number, got {b!r}")
        out.append((str(a), float(b)))
    return out


@dataclass(frozen=True)
class _Context:
    """What an interspace's ranking reads from the slices beyond it: the continuation scores
    ``(lower (m,), upper (n,))`` and the drifts ``(lower (m, n), upper (n, m))``, either None."""

    scores: tuple | None
    drift: tuple | None

    def of(self, lo, up) -> "_Context":
        """The context of a cluster: lower contours ``lo``, upper contours ``up``."""
        return _Context(None if self.scores is None else (self.scores[0][lo], self.scores[1][up]),
                        None if self.drift is None else (self.drift[0][np.ix_(lo, up)], self.drift[1][np.ix_(up, lo)]))

    def lists(self) -> tuple:
        """(scores, drifts flattened row-major), as the core takes them."""
        return (None if self.scores is None else (self.scores[0].tolist(), self.scores[1].tolist()),
                None if self.drift is None else (self.drift[0].ravel().tolist(), self.drift[1].ravel().tolist()))


def _packed(sl) -> tuple:
    """A slice's contours as the core takes them (made once for a :class:`Slice`)."""
    return sl._packed() if hasattr(sl, "_packed") else _pack(sl.contours)


def _rank_once(lower, upper, k, s, objective, w, node_limit, time_limit, brute=False, continuation=None) -> Ranking:
    lp, lo = _packed(lower)
    up, uo = _packed(upper)
    cont, drift = (None, None) if continuation is None else continuation.lists()
    raws, exhaustive, nodes = _core.rank(lp, lo, list(lower.contour_tree()), up, uo, list(upper.contour_tree()),
                                         float(upper.z - lower.z), objective, w, int(k), s, node_limit, brute,
                                         None if time_limit == float("inf") else time_limit, cont, drift)
    cands = tuple(_wrap(None, raw[2:], rank=r, cost=raw[0]) for r, raw in enumerate(raws))
    return Ranking(candidates=cands, objective=objective, singularities=s, exhaustive=exhaustive, nodes=nodes,
                   trees=(tuple(lower.contour_tree()), tuple(upper.contour_tree())),
                   method="exact" if exhaustive else "partial")


@dataclass(frozen=True)
class _SubSlice:
    """Some of a slice's contours (a cluster), with their tree renumbered."""

    z: float
    contours: tuple
    parents: tuple

    def contour_tree(self):
        return list(self.parents)


def _subslice(sl, members: list[int]) -> _SubSlice:
    where = {j: q for q, j in enumerate(members)}
    par = sl.contour_tree()
    return _SubSlice(sl.z, tuple(sl.contours[j] for j in members),
                     tuple(where.get(par[j], -1) if par[j] >= 0 else -1 for j in members))


def clusters(lower, upper, spacing: float, max_contours: int = CLUSTER_CONTOURS):
    """The fast path's clusters: lists of ``(lower contours, upper contours)``, each top-level
    contour with its descendants (see the module notes)."""
    units = []  # (side, root, members, bbox)
    for side, sl in ((0, lower), (1, upper)):
        par = sl.contour_tree()
        root_of = []
        for j in range(len(par)):
            r = j
            while par[r] >= 0:
                r = par[r]
            root_of.append(r)
        for r in sorted(set(root_of)):
            c = np.asarray(sl.contours[r])
            units.append((side, r, [j for j in range(len(par)) if root_of[j] == r],
                          np.r_[c.min(axis=0), c.max(axis=0)]))
    if not units:
        return []
    box = np.array([u[3] for u in units])
    size = np.array([len(u[2]) for u in units])
    thr = float(spacing)
    # pairs of units whose bounding boxes lie within thr (0 when they touch or overlap), in
    # blocks of rows so that thousands of islands take little memory
    pa, pb, pg = [], [], []
    for r0 in range(0, len(units), 512):
        bl = box[r0:r0 + 512]
        gx = np.maximum(0, np.maximum(bl[:, None, 0] - box[None, :, 2], box[None, :, 0] - bl[:, None, 2]))
        gy = np.maximum(0, np.maximum(bl[:, None, 1] - box[None, :, 3], box[None, :, 1] - bl[:, None, 3]))
        gap = np.hypot(gx, gy)
        a, b = np.nonzero(gap <= thr)
        keep = a + r0 < b
        pa.append(a[keep] + r0)
        pb.append(b[keep])
        pg.append(gap[a[keep], b[keep]])
    pa, pb, pg = np.concatenate(pa), np.concatenate(pb), np.concatenate(pg)
    from ..mesh.check import graph_labels

    while True:
        sel = pg <= thr
        lab = graph_labels(len(units), pa[sel], pb[sel])
        groups: dict = {}
        for u, g in enumerate(lab.tolist()):
            groups.setdefault(g, []).append(u)
        biggest = max(int(size[g].sum()) for g in groups.values())
        if biggest <= max_contours or thr == 0.0:
            break
        thr = thr / 2 if thr > 1e-3 * max(spacing, 1e-300) else 0.0
    out = []
    for g in groups.values():
        lo = sorted(j for u in g if units[u][0] == 0 for j in units[u][2])
        up = sorted(j for u in g if units[u][0] == 1 for j in units[u][2])
        out.append((lo, up))
    out.sort()
    return out


def _rank_by_clusters(lower, upper, k, objective, w, node_limit, time_limit, continuation=None) -> Ranking | None:
    import heapq

    groups = clusters(lower, upper, upper.z - lower.z)
    if len(groups) < 2:
        return None
    per = []  # per cluster: list of (cost, components in global indices)
    each = max(0.05, time_limit / len(groups))
    for lo, up in groups:
        sub = None if continuation is None else continuation.of(lo, up)
        r = _rank_once(_subslice(lower, lo), _subslice(upper, up), k, None, objective, w, node_limit, each, False, sub)
        if not r.candidates:
            return None
        per.append([(c.cost, [(tuple(lo[a] for a in ca), tuple(up[b] for b in cb)) for ca, cb in c.components])
                    for c in r.candidates])
    # the k best sums of one choice per cluster (a heap over index vectors)
    start = tuple(0 for _ in per)
    cost0 = sum(p[0][0] for p in per)
    heap, seen, picked = [(cost0, start)], {start}, []
    while heap and len(picked) < k:
        c, idx = heapq.heappop(heap)
        picked.append((c, idx))
        for q in range(len(per)):
            if idx[q] + 1 < len(per[q]):
                nxt = idx[:q] + (idx[q] + 1,) + idx[q + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    heapq.heappush(heap, (c - per[q][idx[q]][0] + per[q][idx[q] + 1][0], nxt))
    lt, ut = list(lower.contour_tree()), list(upper.contour_tree())
    cands = []
    for rank, (c, idx) in enumerate(picked):
        comps = [comp for q, i in enumerate(idx) for comp in per[q][i][1]]
        raw = _core.candidate_from_components(lt, ut, [(list(a), list(b)) for a, b in comps])
        cands.append(_wrap(None, raw[2:], rank=rank, cost=float(c)))
    return Ranking(candidates=tuple(cands), objective=objective, singularities=None, exhaustive=False,
                   nodes=len(groups), trees=(tuple(lt), tuple(ut)), method="clusters")
