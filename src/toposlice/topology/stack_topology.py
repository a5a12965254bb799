"""Whole-stack topologies: one candidate per interspace, its surface's components and genus.

The surface of a stack is made of one piece per component of every interspace (a sphere with
one hole per contour it joins: Euler characteristic ``2 - b``) and the caps of the first and
the last slice. By default (``caps="regions"``, what ``end_caps="smooth"`` and ``"flat"``
build) each material region of an end slice (an outer contour minus its holes, a disc with
holes: ``χ = 2 - contours``) is capped as one piece, so a hole reaching the end of the stack
opens there; with ``caps="contours"`` (SPEC §7 read contour by contour) every end contour gets
its own disc. So, with contour caps,

    χ = Σ_components (2 − b) + (contours of the first slice) + (contours of the last slice),

the number of connected pieces ``k`` of the surface follows from which contours the
components join, and the total genus is ``G = k − χ / 2`` (for a closed orientable surface,
``χ = Σ (2 − 2 g_i)``).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from ..unionfind import UnionFind

__all__ = ["CAPS", "PRICES", "PIECE_MIN_RADIUS", "CALIBRATION_IN_CONTEXT", "IN_CONTEXT_LISTS", "StackTopology", "InContext", "in_context_or_none",
           "end_regions", "k_best_topologies", "surface_summary", "best_priced", "piece_counts", "piece_levels",
           "significant_contours", "significant_pieces"]

CAPS = ("regions", "contours")


def end_regions(stack, caps: str = "regions"):
    """The capped groups of the first and the last slice (``surface_summary``'s
    ``end_regions``): each material region's contours (``caps="regions"``), or None
    (``"contours"``: every end contour alone)."""
    from ..errors import OutOfRangeError

    if caps not in CAPS:
        raise OutOfRangeError(f"unknown caps {caps!r}; allowed: {', '.join(map(repr, CAPS))}")
    if caps == "contours" or not stack.slices:
        return None

    return stack.slices[0].regions(), stack.slices[-1].regions()


def surface_summary(slice_sizes: Sequence[int], components_per_interspace: Sequence,
                    end_regions: Sequence | None = None) -> tuple[int, int, int]:
    """(connected pieces, Euler characteristic, total genus) of a whole-stack topology.

    Parameters
    ----------
    slice_sizes : sequence of int
        Contours of each slice, lowest first.
    components_per_interspace : sequence of iterables of (lower contours, upper contours)
        For interspace ``i``, its components (SPEC §5): lower indices in slice ``i``, upper in
        slice ``i + 1``.
    end_regions : (first, last), optional
        With flat end caps: for the first and the last slice, the contours of each capped
        region (an outer contour with its holes, a disc with holes: χ = 1 − holes). Default:
        every end contour capped alone (SPEC §7).

    Examples
    --------
    Two slices of one contour each, joined: a closed tube capped at both ends, a sphere.

    >>> surface_summary([1, 1], [[((0,), (0,))]])
    (1, 2, 0)
    """
    chi = sum(2 - len(lower) - len(upper) for comps in components_per_interspace for lower, upper in comps)
    if slice_sizes and end_regions is None:
        chi += slice_sizes[0] + (slice_sizes[-1] if len(slice_sizes) > 1 else 0)
    elif slice_sizes:
        ends = [end_regions[0]] + ([end_regions[1]] if len(slice_sizes) > 1 else [])
        chi += sum(2 - len(region) for regions in ends for region in regions)
    pieces = _contour_pieces(slice_sizes, components_per_interspace, end_regions)[0].count()
    genus = pieces - chi // 2
    return pieces, chi, genus


def _contour_pieces(slice_sizes: Sequence[int], components_per_interspace: Sequence, end_regions=None):
    """The contours of every slice joined into the surface's pieces: ``(union-find over all
    contours, offsets)``, contour ``j`` of slice ``k`` being node ``offsets[k] + j``. The
    components join their contours; with ``end_regions``, the caps join those of a region."""
    offset = [0]
    for n in slice_sizes:
        offset.append(offset[-1] + n)
    uf = UnionFind(offset[-1])
    for i, comps in enumerate(components_per_interspace):
        for lower, upper in comps:
            nodes = [offset[i] + j for j in lower] + [offset[i + 1] + j for j in upper]
            for x in nodes[1:]:
                uf.union(nodes[0], x)
    if slice_sizes and end_regions is not None:
        ends = [(0, end_regions[0])] + ([(len(slice_sizes) - 1, end_regions[1])] if len(slice_sizes) > 1 else [])
        for s_idx, regions in ends:
            for region in regions:
                for j in region[1:]:
                    uf.union(offset[s_idx] + region[0], offset[s_idx] + j)
    return uf, offset


def short_handles(slice_sizes: Sequence[int], components_per_interspace: Sequence,
                  end_regions: Sequence | None = None) -> int:
    """Handles of a whole-stack topology whose hole spans one slice only.

    The Reeb graph's cycles that cross the contours of a single slice ``k``: in the graph
    whose nodes are the components just below slice ``k`` (of interspace ``k - 1``, or the
    first slice's capped regions) and just above it (of interspace ``k``, or the last slice's
    regions), and whose edges are slice ``k``'s contours, the cycle rank (edges − nodes +
    connected parts). Such a hole shows on no two consecutive slices: two contours of slice
    ``k`` split just below it and merge just above. The count is at most the genus; the
    other handles are seen on two slices or more. Arguments as :func:`surface_summary`.

    Examples
    --------
    One contour splits into two, which merge again on the next interspace: a handle whose
    hole shows on the middle slice only.

    >>> split = [((0,), (0, 1))]
    >>> merge = [((0, 1), (0,))]
    >>> short_handles([1, 2, 1], [split, merge]), surface_summary([1, 2, 1], [split, merge])[2]
    (1, 1)
    """
    n = len(slice_sizes)
    total = 0
    for k in range(n):
        below = {}  # contour -> group below slice k
        above = {}
        if k == 0:
            if end_regions is not None:
                for r_id, region in enumerate(end_regions[0]):
                    for j in region:
                        below[j] = r_id
        else:
            for c, (lower, upper) in enumerate(components_per_interspace[k - 1]):
                for j in upper:
                    below[j] = c
        if k == n - 1:
            if end_regions is not None:
                for r_id, region in enumerate(end_regions[1]):
                    for j in region:
                        above[j] = r_id
        else:
            for c, (lower, upper) in enumerate(components_per_interspace[k]):
                for j in lower:
                    above[j] = c
        edges = [j for j in range(slice_sizes[k]) if j in below and j in above]
        if not edges:
            continue
        nb = max(below.values()) + 1
        uf = UnionFind(nb + max(above.values()) + 1)
        for j in edges:
            a, b = below[j], nb + above[j]
            if uf.find(a) == uf.find(b):
                total += 1
            else:
                uf.union(a, b)
    return total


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
    short_handles : int
        Of the genus, the handles whose hole spans one slice only (:func:`short_handles`).
    """

    choices: tuple
    cost: float
    components: int
    euler_characteristic: int
    genus: int
    short_handles: int = 0

    @classmethod
    def of(cls, slice_sizes, choices, regions=None) -> "StackTopology":
        comps = [c.components for c in choices]
        k, chi, g = surface_summary(slice_sizes, comps, regions)
        return cls(tuple(choices), float(sum(c.cost or 0.0 for c in choices)), k, chi, g,
                   short_handles(slice_sizes, comps, regions))


def k_best_topologies(slice_sizes, rankings, k: int, regions=None) -> list[StackTopology]:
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
        out.append(StackTopology.of(slice_sizes, [lists[i][j] for i, j in enumerate(idx)], regions))
        for i in range(len(idx)):
            if idx[i] + 1 < len(lists[i]):
                nxt = idx[:i] + (idx[i] + 1,) + idx[i + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    heapq.heappush(heap, (cost(nxt), nxt))
    return out


# ---------------------------------------------------------------------------------------------
# Constrained choice: an exact dynamic programme over slices.

def _transition(labels: tuple, comps, n_upper: int):
    """Connectivity after an interspace: (upper labels, pieces closed, components added)."""
    r = max(labels) + 1 if labels else 0
    uf = UnionFind(r + n_upper)
    for lower, upper in comps:
        nodes = [labels[j] for j in lower] + [r + j for j in upper]
        for x in nodes[1:]:
            uf.union(nodes[0], x)
    up_roots = {uf.find(r + j) for j in range(n_upper)}
    closed = len({uf.find(c) for c in range(r)} - up_roots)
    relabel: dict[int, int] = {}
    new = tuple(relabel.setdefault(uf.find(r + j), len(relabel)) for j in range(n_upper))
    return new, closed, len(comps)


@dataclass(frozen=True)
class ConstrainedChoice:
    """The best whole-stack topology under constraints.

    Attributes
    ----------
    topology : StackTopology
    exact : bool
        True: no topology meeting the constraints costs less (proved by the bound below).
    candidates_considered : tuple of int
        How many ranked candidates of each interspace the proof needed.
    """

    topology: StackTopology
    exact: bool
    candidates_considered: tuple
    #: with ``best_priced(..., in_context=True)``: an :class:`InContext` per interspace
    in_context: tuple | None = None


#: The calibration of the confidence in context (:attr:`InContext.confidence`), the logistic
#: coefficients of :func:`toposlice.topology.ranking.confidence_from_margin` fitted on the
#: margins in context of the cross-validation's meshes
#: (``benchmarks/topology_accuracy.py --cross-validate --fixed-weights``, "in context").
CALIBRATION_IN_CONTEXT = (0.101400804832592, 2.3838801789563933, 0.19935227672747963)
#: How many candidates of each interspace the ranking in context starts from (the lists the
#: cross-validation calibrated its confidence on).
IN_CONTEXT_LISTS = 20


@dataclass(frozen=True)
class InContext:
    """One interspace's candidates ranked *in context*: by the least priced whole-stack cost of
    a topology that takes the candidate there (the max-marginal of :func:`best_priced`'s
    programme), so that the first is the whole-stack choice's and the margin says how much the
    whole stack would pay for another.

    Attributes
    ----------
    index : int
        The interspace.
    candidates : tuple of Candidate
        The listed candidates in that order (ties: the whole-stack choice's first, then the
        interspace's own order); each keeps its own ``rank`` and ``cost``.
    stack_costs : tuple of float
        ``stack_costs[j]``: the least priced whole-stack cost of a topology over the ranked
        lists (each interspace's ``start`` best, longer where :func:`best_priced`'s proof grew
        them) through ``candidates[j]``, ascending. The first is the optimum (proved when
        ``ConstrainedChoice.exact``); a later one could be undercut by a topology through
        candidates beyond the lists.
    margin : float
        ``stack_costs[1] - stack_costs[0]`` (inf when one candidate is listed), over the lists
        as the cross-validation measures it (lists of 20).
    confidence : float
        The calibrated probability that ``candidates[0]`` is the true one
        (:data:`CALIBRATION_IN_CONTEXT`, fitted on those margins).
    """

    index: int
    candidates: tuple
    stack_costs: tuple
    margin: float
    confidence: float

    @property
    def best(self):
        return self.candidates[0] if self.candidates else None


def best_constrained(stack, *, components: int | None = None, genus: int | None = None,
                     singularities=None, objective: str = "overlap", weights: dict | None = None,
                     caps: str = "regions", start: int = 20, limit: int = 2_000,
                     time_limit: float | None = None) -> ConstrainedChoice:
    """The cheapest whole-stack topology whose surface has ``components`` connected pieces and
    total ``genus`` (either may be None), optionally with fixed singular points per interspace.

    Exact: a dynamic programme over slices whose state is the connectivity of the current
    slice's contours through the surface below (with the pieces closed so far and the
    components so far), run on the best candidates of each interspace (ranked lists). The
    result is certified by a bound on every topology that uses candidates beyond the lists:
    the same programme also lets each incomplete interspace take a *wildcard* that costs as
    much as its last listed candidate (no unlisted candidate costs less), joins all of its
    upper contours and closes nothing (no real candidate leaves fewer pieces), after which the
    genus is not checked and the component count only from above. When the cheapest such
    relaxed topology could beat the solution, the lists of the interspaces whose wildcards it
    uses grow (up to ``limit`` candidates) and the programme runs again.

    ``time_limit`` is each interspace's ranking budget (see
    :func:`toposlice.topology.ranking.rank_interspace`); the programme itself stops after
    :data:`PROGRAMME_TIME_LIMIT` seconds.

    Raises
    ------
    InfeasibleConstraintError
        When no topology meets the constraints (named in the message).
    TooLargeError
        When proving the optimum would need more than ``limit`` candidates of an interspace,
        or more than :data:`PROGRAMME_TIME_LIMIT` seconds.
    """
    from ..errors import InfeasibleConstraintError, TooLargeError

    deadline = time.monotonic() + PROGRAMME_TIME_LIMIT

    its = stack.interspaces
    sizes = [len(s) for s in stack.slices]
    if not its:
        raise InfeasibleConstraintError("a stack with fewer than two slices has no interspace to choose")
    s_fixed = [None] * len(its)
    from ..errors import ArgumentError

    def _s_ok(v):
        return v is None or (isinstance(v, int) and not isinstance(v, bool) and v >= 0)

    if singularities is not None and not isinstance(singularities, (dict, list, tuple)):
        raise ArgumentError(f"singularities must be a list (one per interspace) or a dict {{interspace: s}}, "
                            f"got {type(singularities).__name__}")
    if isinstance(singularities, dict) and not all(isinstance(i, int) and 0 <= i < len(its) and _s_ok(v)
                                                   for i, v in singularities.items()):
        raise ArgumentError(f"singularities: keys must be interspace indices 0..{len(its) - 1} and values "
                            "non-negative integers")
    if isinstance(singularities, (list, tuple)) and not all(_s_ok(v) for v in singularities):
        raise ArgumentError("singularities: every value must be a non-negative integer or None")
    if singularities is not None:
        if isinstance(singularities, dict):
            for i, s in singularities.items():
                s_fixed[i] = s
        else:
            if len(singularities) != len(its):
                raise InfeasibleConstraintError(f"singularities lists {len(singularities)} values for {len(its)} interspaces")
            s_fixed = list(singularities)
    regions = end_regions(stack, caps)
    const = sum(len(it.lower) + len(it.upper) for it in its) - sizes[0] - sizes[-1]
    if regions is not None:  # a region of c contours is one disc with c - 1 holes: χ = 2 - c
        const += 2 * (sizes[0] + sizes[-1]) - 2 * (len(regions[0]) + len(regions[1]))
    if genus is not None and genus < 0:
        raise InfeasibleConstraintError(f"genus must be >= 0, got {genus}")
    if components is not None and components < 1:
        raise InfeasibleConstraintError(f"components must be >= 1, got {components}")
    if components is not None and components > sum(sizes):
        raise InfeasibleConstraintError(
            f"no topology of this stack has {components} components: it has {sum(sizes)} contours in all")
    if genus is not None:
        # G = k - S + const / 2 with k <= all contours and S >= one component per interspace
        g_max = sum(sizes) - len(its) + const // 2
        if genus > g_max:
            raise InfeasibleConstraintError(f"no topology of this stack has genus {genus}: at most {g_max} is possible")
    if components is None and genus is None:  # nothing couples the interspaces
        choice = []
        for it, s in zip(its, s_fixed):
            r = it.ranked(1, singularities=s, objective=objective, weights=weights, time_limit=time_limit)
            if r.best is None:
                raise InfeasibleConstraintError(f"interspace {it.index} has no candidate with {s} singular points")
            choice.append(r.best)
        return ConstrainedChoice(topology=StackTopology.of(sizes, choice, regions), exact=True,
                                 candidates_considered=(1,) * len(its))
    totals = [it.count(singularities=s) if s is not None else sum(it.census().values()) for it, s in zip(its, s_fixed)]
    ks = [min(start, t) for t in totals]
    rankings = [None] * len(its)
    while True:
        for i, it in enumerate(its):
            if rankings[i] is None or len(rankings[i]) < ks[i]:
                rankings[i] = it.ranked(ks[i], singularities=s_fixed[i], objective=objective, weights=weights,
                                        time_limit=time_limit)
                if time.monotonic() > deadline:
                    raise TooLargeError(f"the best topology under the constraints was not found within "
                                        f"{PROGRAMME_TIME_LIMIT:g} s (while ranking interspace {i}); relax the "
                                        "constraints or drop small islands (--min-area)")
        lists = [[(c.cost, c.components) for c in r.candidates] for r in rankings]
        wild = {i: lists[i][-1][0] for i in range(len(its)) if len(rankings[i]) < totals[i]}
        best, relaxed = _dp(sizes, lists, const, components, genus, wild=wild, regions=regions, deadline=deadline)
        u = best[0] if best else float("inf")
        need = set()
        if relaxed is not None and relaxed[0] < u - 1e-9:
            need = {i for i, j in enumerate(relaxed[1]) if j < 0}
        if not need:
            break
        for i in sorted(need):
            if ks[i] >= limit:
                raise TooLargeError(
                    f"proving the best topology under the constraints needs more than {limit} candidates of "
                    f"interspace {i}; raise limit= or relax the constraints")
            ks[i] = min(limit, ks[i] * 4, totals[i])
    if best is None:
        what = " and ".join(x for x in (f"{components} component(s)" if components is not None else "",
                                         f"genus {genus}" if genus is not None else "") if x) or "the constraints"
        raise InfeasibleConstraintError(f"no topology of this stack has {what} (with the given singular points)")
    cost, idx = best
    choice = [rankings[i].candidates[j] for i, j in enumerate(idx)]
    topo = StackTopology.of(sizes, choice, regions)
    return ConstrainedChoice(topology=topo, exact=all(r.exhaustive for r in rankings),
                             candidates_considered=tuple(len(r) for r in rankings))


#: What the whole-stack choice (:func:`best_priced`) adds to the sum of the interspace costs:
#:
#: - ``handle``: each handle whose hole spans two slices or more;
#: - ``short_handle``: each handle whose hole spans one slice only (its loop crosses the
#:   contours of one slice: they split in the interspace just below and merge in the one just
#:   above, or close on an end cap). Such a hole is the mark of a wrong join: on the shared
#:   meshes every false handle of the per-interspace choice is short, and 2 of their 126 true
#:   ones are; a hole seen on two slices is evidence of its own;
#: - ``component``: each significant piece beyond the first;
#: - ``speck``: each piece beyond the first whose outer contours are all below
#:   :data:`PIECE_MIN_RADIUS` (a tip of a thin feature cut off by a plane, a planning system's
#:   stray contour): weaker evidence than a piece of the object. A cavity (a piece bounded by
#:   holes only) costs nothing.
#:
#: Fitted by the cross-validation of ``benchmarks/topology_accuracy.py --cross-validate`` (on
#: the shared meshes, 2.0 to 3.0 for a short handle score alike; the fit takes the middle of
#: such a run of prices, ``topology_cv.fit_prices``).
PRICES = {"handle": 0.0, "short_handle": 3.0, "component": 2.0, "speck": 1.0}


def _check_prices(prices) -> dict:
    from ..errors import ArgumentError

    out = dict(PRICES)
    if prices is None:
        return out
    if not isinstance(prices, dict):
        raise ArgumentError(f"prices must be a dict with keys {sorted(PRICES)}, got {type(prices).__name__}")
    for k, v in prices.items():
        if k not in PRICES:
            raise ArgumentError(f"unknown price {k!r}; allowed: {', '.join(map(repr, PRICES))}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ArgumentError(f"price {k!r} must be a finite number >= 0, got {v!r}")
        out[k] = float(v)
    return out


#: A piece of the surface pays the component price only when one of its contours is an outer
#: boundary of material (odd depth) with an equivalent radius of at least this fraction of the
#: median spacing. A piece whose outer contours are all smaller (a tip of a thin feature that a
#: plane cuts off, a planning system's stray contour, the noise of a speckled label map) is
#: weaker evidence of a piece: it pays ``PRICES["speck"]`` instead; a cavity (a piece bounded by
#: holes only, a vessel's cross-sections that start and end inside a lung) is not a piece of
#: the object and pays nothing. The fraction is fitted with the prices in the cross-validation
#: (``benchmarks/topology_cv.RADIUS_GRID``; with the speck price every fold chose 0.5). A join
#: that the prices ask for and that the surface cannot resolve is excluded when the surface is
#: built (``reconstruct`` chooses the whole stack again without it).
PIECE_MIN_RADIUS = 0.5

#: Seconds within which :func:`best_priced` grows the ranked lists to prove its choice (past
#: them the choice on the shorter lists stands, reported as not exact). On a speckled
#: prostate label the programme took 0.15 s on lists of 20 and 25 s on lists of 80.
GROW_SECONDS = 5.0


def significant_contours(stack, min_radius: float | None = None) -> list:
    """Per slice, whether each contour makes its piece count for the component price: an
    outer boundary of material (odd depth) with an equivalent radius of at least
    ``min_radius`` (default :data:`PIECE_MIN_RADIUS`) times the median spacing."""
    import numpy as np

    z = stack.z
    h = float(np.median(np.diff(z))) if len(z) > 1 else 1.0
    r_min = (PIECE_MIN_RADIUS if min_radius is None else min_radius) * h
    return [[bool(d % 2 == 1 and np.sqrt(abs(a) / np.pi) >= r_min) for a, d in zip(s.areas(), s.depths())]
            for s in stack.slices]


def piece_levels(stack, min_radius: float | None = None) -> list:
    """Per slice, what each contour makes of its piece for the prices: 2 significant (see
    :func:`significant_contours`), 1 a speck (an outer boundary of material below the radius),
    0 a hole (a piece bounded by holes only is a cavity). A piece is what its most telling
    contour is."""
    sig = significant_contours(stack, min_radius)
    return [[2 if g else (1 if d % 2 == 1 else 0) for g, d in zip(flags, s.depths())]
            for flags, s in zip(sig, stack.slices)]


def piece_counts(stack, components_per_interspace, min_radius: float | None = None) -> tuple[int, int]:
    """(significant pieces, specks) of the surface of a whole-stack topology (components per
    interspace, as :func:`surface_summary` takes them; end regions capped as
    ``caps="regions"``): what :func:`best_priced` prices, counted directly."""
    sizes = [len(s) for s in stack.slices]
    uf, offset = _contour_pieces(sizes, components_per_interspace, end_regions(stack))
    level: dict = {}
    for k, lv in enumerate(piece_levels(stack, min_radius)):
        for j, x in enumerate(lv):
            root = uf.find(offset[k] + j)
            level[root] = max(level.get(root, 0), x)
    values = list(level.values())
    return values.count(2), values.count(1)


def significant_pieces(stack, choices) -> int:
    """How many connected pieces of the surface of ``choices`` (one candidate per interspace)
    count for the component price (the others are specks or cavities, see
    :data:`PIECE_MIN_RADIUS`); end regions capped as ``caps="regions"``."""
    return piece_counts(stack, [c.components for c in choices])[0]


def best_priced(stack, *, prices: dict | None = None, singularities: dict | None = None, objective: str = "overlap",
                weights: dict | None = None, caps: str = "regions", time_limit: float | None = None,
                start: int = 20, limit: int = 320, rankings=None, exclude: dict | None = None,
                in_context: bool = False) -> ConstrainedChoice:
    """The whole-stack topology of least *priced* cost: the sum of its interspaces' costs plus
    ``prices["short_handle"]`` per handle whose hole spans one slice only (:func:`short_handles`),
    ``prices["handle"]`` per other handle, ``prices["component"]`` per significant piece and
    ``prices["speck"]`` per speck beyond the first piece (defaults :data:`PRICES`; cavities are
    free).

    Exact over every candidate of every interspace, with a certificate: a dynamic programme over
    slices (its state, the connectivity of the current slice's contours through the surface
    below; the prices are paid as the pieces close and the components open, and for the pieces
    still open at the top) runs on each interspace's ranked list. Any topology that uses a
    candidate beyond the list of interspace ``i`` costs at least the other interspaces' best
    plus ``i``'s last listed cost (prices are never negative), so once that bound is no better
    than the solution, no unlisted candidate can improve it; until then the lists grow (to
    ``limit``). ``exact`` says whether the proof closed (it is False only when a list reached
    ``limit``, a ranking was not exhaustive, or growing the lists would take the programme past
    :data:`GROW_SECONDS`).

    Parameters
    ----------
    singularities : dict, optional
        ``{interspace: s}`` fixed numbers of singular points.
    rankings : sequence of Ranking, optional
        Precomputed ranked lists (their length is the start; they grow as needed).
    exclude : dict, optional
        ``{interspace: set of components}``: candidates (by their ``components``) that the
        topology may not use there (e.g. one whose surface could not be built without
        crossings); the search stays exact over the others.
    in_context : bool, optional
        Also rank every interspace's listed candidates by the least priced whole-stack cost
        through them (:class:`InContext`, in ``ConstrainedChoice.in_context``): one backward
        pass of the programme more (None if that would take more than :data:`GROW_SECONDS`).

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    >>> st = ContourStack.from_slices([(0.0, [sq(0, 4)]), (2.0, [sq(0, 4)]), (4.0, [sq(0, 4)])])
    >>> c = best_priced(st)
    >>> c.exact, c.topology.components, c.topology.genus
    (True, 1, 0)
    """
    from ..errors import TooLargeError, ToposliceError
    from ..parallel import in_parallel

    p = _check_prices(prices)
    alpha_min = min(p["handle"], p["short_handle"])  # what any handle pays at least (for the bound below)
    its = stack.interspaces
    sizes = [len(s) for s in stack.slices]
    s_fixed = dict(singularities or {})
    regions = end_regions(stack, caps)
    const = sum(len(it.lower) + len(it.upper) for it in its) - sizes[0] - sizes[-1]
    if regions is not None:  # a region of c contours is one disc with c - 1 holes: χ = 2 - c
        const += 2 * (sizes[0] + sizes[-1]) - 2 * (len(regions[0]) + len(regions[1]))
    # k - G = Σ components - const / 2 (χ = 2 Σ components - const) and k >= 1, so the genus
    # price is at least α_min G >= α_min (c0 - Σ components)
    c0 = const / 2 + 1
    levels = piece_levels(stack)
    banned = {int(i): {tuple(c) for c in cs} for i, cs in (exclude or {}).items()}
    totals = [None] * len(its)
    ranked = list(rankings) if rankings is not None else [None] * len(its)
    ks = [len(r.candidates) if r is not None else start for r in ranked]
    t_start = time.perf_counter()
    choice = None
    while True:
        todo = [i for i in range(len(its)) if ranked[i] is None or len(ranked[i].candidates) < ks[i]
                and (totals[i] is None or len(ranked[i].candidates) < totals[i])]
        # (the core releases the interpreter while it ranks: the lists grow on every core)
        for i, r in zip(todo, in_parallel([lambda i=i: its[i].ranked(ks[i], singularities=s_fixed.get(i), objective=objective,
                                                                     weights=weights, time_limit=time_limit)
                                           for i in todo])):
            ranked[i] = r
        # a list shorter than asked holds every candidate
        complete = [len(r.candidates) < max(ks[i], 1) or (totals[i] is not None and len(r.candidates) >= totals[i])
                    for i, r in enumerate(ranked)]
        for i, r in enumerate(ranked):
            if not r.candidates:
                from ..errors import InfeasibleConstraintError

                raise InfeasibleConstraintError(f"interspace {i} has no candidate with {s_fixed.get(i)} singular points")
        # the excluded candidates are left out of the programme; the bounds below still use the
        # last listed cost (every unlisted candidate costs at least that)
        allowed = [[j for j, c in enumerate(r.candidates) if c.components not in banned.get(i, ())]
                   for i, r in enumerate(ranked)]
        for i, a in enumerate(allowed):
            if not a and complete[i]:
                from ..errors import InfeasibleConstraintError

                raise InfeasibleConstraintError(f"interspace {i}: every candidate is excluded")
        if any(not a for a in allowed):  # a list made only of excluded candidates: grow it
            grow = [i for i, a in enumerate(allowed) if not a and ks[i] < limit]
            if not grow:
                from ..errors import InfeasibleConstraintError

                raise InfeasibleConstraintError("no candidate is left where the excluded ones were listed")
            for i in grow:
                ks[i] = min(limit, ks[i] * 4)
            continue
        lists = [[(r.candidates[j].cost, r.candidates[j].components) for j in a] for r, a in zip(ranked, allowed)]
        last = [r.candidates[-1].cost for r in ranked]
        # the first programme runs to its end; a programme on grown lists only within what is left
        # of GROW_SECONDS (its states can grow as the product of the lists' lengths), else the
        # choice on the shorter lists stands, not proved
        seconds = None if choice is None else max(0.0, GROW_SECONDS - (time.perf_counter() - t_start))
        try:
            cost, idx, prefix = _Programme(sizes, lists, regions, levels).run(p, seconds=seconds)
        except TooLargeError:
            exact = False
            break
        choice = [ranked[i].candidates[allowed[i][j]] for i, j in enumerate(idx)]
        considered = tuple(len(r.candidates) for r in ranked)
        # a topology using an unlisted candidate of interspace i first pays what every path pays
        # before i, then at least i's last listed cost, then at least the best of each later one,
        # less what the top gives back (`refund` below)
        suffix = [0.0] * (len(its) + 1)
        for i in range(len(its) - 1, -1, -1):
            suffix[i] = suffix[i + 1] + lists[i][0][0]
        # the same with the prices charged per component (see c0 above): for each interspace the
        # least cost + β·components (resp. - α·components) over its list, and for an unlisted
        # candidate its last listed cost with 1 component (resp. with every contour its own)
        def least(i, f, unlisted):
            v = min(c + f(len(comps)) for c, comps in lists[i])
            return v if complete[i] else min(v, last[i] + unlisted)

        n_contours = [len(it.lower) + len(it.upper) for it in its]
        ma = [least(i, lambda n: -alpha_min * n, -alpha_min * n_contours[i]) for i in range(len(its))]
        sum_a = sum(ma)

        # (the programme charges a piece as it closes and gives the first piece's price back at
        # the top: its prefix is already less what the top gives back for the pieces closed in it)
        def bound(i):
            b0 = prefix[i] + last[i] + suffix[i + 1]
            ba = sum_a - ma[i] + last[i] - alpha_min * n_contours[i] + alpha_min * c0
            return max(b0, ba)

        # what the choice was made on (the lists may grow below; a programme past the time
        # leaves this choice standing)
        made_on = (lists, allowed, list(ranked), idx)
        need = [i for i in range(len(its)) if not complete[i] and bound(i) < cost - 1e-9]
        if not need:
            exact = all(r.exhaustive for r in ranked)
            break
        # a list that is not exact (the budget ran out) cannot certify by growing
        grow = [i for i in need if ks[i] < limit and ranked[i].exhaustive]
        if not grow or time.perf_counter() - t_start > GROW_SECONDS:
            exact = False
            break
        for i in grow:
            if totals[i] is None:
                it = its[i]
                s = s_fixed.get(i)
                try:
                    totals[i] = it.count(singularities=s) if s is not None else sum(it.census().values())
                except ToposliceError:  # beyond exact counting: grow to the limit
                    totals[i] = limit
            ks[i] = min(limit, ks[i] * 4, totals[i])
    ranked_in_context = None
    if in_context:
        try:
            ranked_in_context = _in_context(sizes, regions, levels, p, *made_on)
        except TooLargeError:  # (as long as a programme may take; None then)
            ranked_in_context = None
    return ConstrainedChoice(topology=StackTopology.of(sizes, choice, regions), exact=exact,
                             candidates_considered=considered, in_context=ranked_in_context)


def in_context_or_none(stack, rankings, *, time_limit: float | None = None, limit: int = 320) -> list:
    """Every interspace's :class:`InContext` on ``rankings`` (one per interspace, the default
    objective's), where it is calibrated and computable: no gap (which the automatic choice
    splits), every ranking non-empty, the programme within its limits; else None for each."""
    from ..errors import ToposliceError

    none = [None] * len(rankings)
    if not rankings or stack.gaps() or any(not r.candidates for r in rankings):
        return none
    try:
        res = best_priced(stack, rankings=rankings, time_limit=time_limit, limit=limit, in_context=True)
    except ToposliceError:
        return none
    return list(res.in_context) if res.in_context is not None else none


def _in_context(sizes, regions, levels, prices, lists, allowed, ranked, path) -> tuple:
    """:class:`InContext` of every interspace: the programme's max-marginals over ``lists``
    (``allowed[i][j]``: the candidate of ``ranked[i]`` behind ``lists[i][j]``; ``path``: the
    programme's choice, first among ties), within :data:`GROW_SECONDS`."""
    from .ranking import confidence_from_margin

    mm = _Programme(sizes, lists, regions, levels).marginals(prices, seconds=GROW_SECONDS)
    out = []
    for i, row in enumerate(mm):
        # costs within rounding of the optimum are the optimum (two sums of the same terms in
        # another order), so that ties go to the whole-stack choice
        least = min(row)
        row = [least if v <= least + 1e-9 else v for v in row]
        order = sorted(range(len(row)), key=lambda j: (row[j], j != path[i], j))
        costs = tuple(float(row[j]) for j in order)
        margin = costs[1] - costs[0] if len(costs) > 1 else math.inf
        out.append(InContext(index=i, candidates=tuple(ranked[i].candidates[allowed[i][j]] for j in order),
                             stack_costs=costs, margin=float(margin),
                             confidence=confidence_from_margin(margin, CALIBRATION_IN_CONTEXT)))
    return tuple(out)


def _start_labels(sizes, regions) -> list:
    """The connectivity label of each contour of the first slice: its own, or its end region's
    (the region's cap joins its contours), numbered in order."""
    start = list(range(sizes[0]))
    if regions is not None:
        for r_id, region in enumerate(regions[0]):
            for j in region:
                start[j] = r_id
        relabel: dict = {}
        start = [relabel.setdefault(x, len(relabel)) for x in start]
    return start


def _last_group(sizes, regions):
    if regions is None:
        return None
    last = [0] * sizes[-1]
    for r_id, region in enumerate(regions[1]):
        for j in region:
            last[j] = r_id
    return last


class _Programme:
    """The priced programme over fixed lists (see :func:`best_priced`; the programme is the
    core's, ``toposlice_core::priced``), its inputs converted once, so that it can run under
    many prices. ``lists[i]``: ``(cost, components)`` of interspace ``i``'s listed candidates.
    ``levels[k][j]``: what contour ``j`` of slice ``k`` makes of its piece
    (:func:`piece_levels`; every contour significant when None)."""

    def __init__(self, sizes, lists, regions, levels=None):
        self.sizes = list(sizes)
        self.lists = [[(float(c), comps) for c, comps in lst] for lst in lists]
        self.start, self.last = _start_labels(sizes, regions), _last_group(sizes, regions)
        lv = levels or [None] * len(sizes)
        self.levels = [None if x is None else [int(b) for b in x] for x in lv]

    def run(self, prices: dict, seconds: float | None = None):
        """``(priced cost, candidate indices, prefix)`` under ``prices`` (as :data:`PRICES`),
        within ``seconds`` if given (else :class:`toposlice.errors.TooLargeError`):
        ``prefix[i]`` is the least, over the paths over interspaces ``0 .. i-1``, of their
        priced cost less the price of the first piece closed on them (which the top gives
        back): every topology costs at least ``prefix[i]`` plus its candidates' costs from
        interspace ``i`` on.
        Ties go to the smallest candidate indices, in lexicographic order."""
        from .. import _core

        cost, path, prefix = _core.priced_programme(self.sizes, self.lists, float(prices["handle"]),
                                                    float(prices["short_handle"]), float(prices["component"]),
                                                    float(prices["speck"]), self.start, self.last, self.levels,
                                                    seconds)
        return cost, tuple(path), prefix

    def marginals(self, prices: dict, seconds: float | None = None) -> list:
        """Per interspace and listed candidate, the least priced cost of a topology over the
        lists that takes that candidate there (the max-marginals of :meth:`run`; each
        interspace's least is the optimum, at the candidate :meth:`run` chooses or one tied
        with it)."""
        from .. import _core

        return _core.priced_marginals(self.sizes, self.lists, float(prices["handle"]), float(prices["short_handle"]),
                                      float(prices["component"]), float(prices["speck"]), self.start, self.last,
                                      self.levels, seconds)


def _priced_dp(sizes, lists, prices: dict, regions, levels=None):
    """:class:`_Programme` run once: ``(priced cost, candidate indices, prefix)``."""
    return _Programme(sizes, lists, regions, levels).run(prices)


#: States of one layer of the programme.
MAX_STATES = 2_000_000
#: Seconds the constrained programme (rankings and dynamic programme) may run.
PROGRAMME_TIME_LIMIT = 45.0


def _dp(sizes, lists, const, components, genus, *, wild: dict | None = None, regions=None, deadline=None):
    """Cheapest (cost, candidate indices) meeting the constraints over ranked lists.

    ``lists[i]``: (cost, components) of interspace ``i``'s listed candidates, best first (or
    Rankings). The state keeps only what the constraints need: the connectivity labels of
    the current slice, pieces closed (when ``components`` is given), and pieces closed minus
    components (when ``genus`` is given). ``wild`` maps interspaces to the cost of a wildcard
    transition (see :func:`best_constrained`). Returns ``(best, relaxed)``: the best path
    meeting the constraints (None if none), and the best path that uses at least one wildcard
    (index -1 there) and meets the relaxed constraints (None without ``wild``). With
    ``regions`` (see :func:`end_regions`), the contours of one end region start (first
    slice) or end (last slice) in one piece; ``const`` must count those caps.
    """
    lists = [[(c.cost, c.components) for c in r.candidates] if hasattr(r, "candidates") else r for r in lists]
    wild = wild or {}
    track_closed = components is not None
    track_genus = genus is not None
    FREE = None  # the genus term after a wildcard
    start = _start_labels(sizes, regions)
    last_group = _last_group(sizes, regions)
    layer = {(tuple(start), 0, 0, False): (0.0, ())}  # labels, closed, genus term, relaxed
    cache: dict = {}

    def put(nxt, key, val, path):
        old = nxt.get(key)
        if old is None or val < old[0] - 1e-12 or (abs(val - old[0]) <= 1e-12 and path < old[1]):
            nxt[key] = (val, path)

    for i, lst in enumerate(lists):
        n_up = sizes[i + 1]
        nxt: dict = {}
        if deadline is not None and (time.monotonic() > deadline or len(layer) > MAX_STATES):
            from ..errors import TooLargeError

            raise TooLargeError(f"the best topology under the constraints was not found within "
                                f"{PROGRAMME_TIME_LIMIT:g} s and {MAX_STATES} states (at interspace {i}, "
                                f"{len(layer)} states); relax the constraints or drop small islands (--min-area)")
        for (labels, closed, d, rel), (cost, path) in layer.items():
            for j, (c, comps) in enumerate(lst):
                key_t = (labels, j)
                t = cache.get(key_t)
                if t is None:
                    t = cache[key_t] = _transition(labels, comps, n_up)
                new, dclosed, dcomp = t
                c2 = closed + dclosed
                if track_closed and c2 > components:
                    continue
                d2 = 0 if not track_genus else (FREE if d is FREE else d + dclosed - dcomp)
                put(nxt, (new, c2 if track_closed else 0, d2, rel), cost + c, path + (j,))
            if i in wild:
                put(nxt, ((0,) * n_up, closed, FREE if track_genus else 0, True), cost + wild[i], path + (-1,))
        layer = nxt
        cache.clear()
    best = relaxed = None
    for (labels, closed, d, rel), (cost, path) in layer.items():
        if last_group is None:
            open_pieces = max(labels) + 1 if labels else 0
        else:  # the last slice's caps join the pieces of each region's contours
            open_pieces = _merged_count(labels, last_group)
        if rel:
            if components is not None and closed + open_pieces > components:
                continue
            if relaxed is None or cost < relaxed[0] - 1e-12:
                relaxed = (cost, path)
            continue
        if components is not None and closed + open_pieces != components:
            continue
        if genus is not None:
            # G = k - chi/2, chi = 2 ncomp - const, k = closed + open: G = d + open + const/2
            if d + open_pieces + const // 2 != genus:
                continue
        if best is None or cost < best[0] - 1e-12:
            best = (cost, path)
    return best, relaxed


def _merged_count(labels, groups) -> int:
    """Distinct pieces once the contours of each group (end region) are joined."""
    uf = UnionFind(labels)
    first: dict = {}
    for lab, g in zip(labels, groups):
        if g in first:
            uf.union(first[g], lab)
        else:
            first[g] = lab
    return uf.count(labels)
