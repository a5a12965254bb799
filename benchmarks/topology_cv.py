"""Cross-validation of the automatic topology (issue 13): the data, the fitting, the scores.

Used by ``topology_accuracy.py --cross-validate``. For every shared mesh, axis and plane count
the cut is sliced (SPEC §8 ground truth). For fitting, each interspace in the model keeps a
*pool* of candidates (the union of its top 20 under several weightings, and the true one) with
the overlap objective's terms (``toposlice.topology.ranking.cost_terms``): a weighting's cost
of a candidate is then one dot product, so a coordinate search over the weights scores the
training meshes in milliseconds. The held-out mesh is always scored by the exact ranking with
the fitted weights, never from a pool.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np

from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh
from toposlice.topology.ranking import TERMS, cost_terms

#: Plane counts of the protocol (issue 13).
PLANES = (10, 12, 15, 20, 25, 30)
#: The meshes as the protocol names them: the aorta's surface and its level set are one shape.
GROUPS = {"3holes.off": "3holes", "fertility.off": "fertility", "libigl-arm.obj": "arm",
          "libigl-armadillo.obj": "armadillo", "vmtk-aorta-final-levelset.mha": "aorta",
          "vmtk-aorta-surface.stl": "aorta"}
#: cover_radius values the search tries (the cover term depends on it non-linearly).
COVER_RADII = (0.5, 1.0, 2.0)
#: cover_reach values (in slice spacings) the fits try: each pool's terms are kept for every
#: (cover_radius, cover_reach) pair. Reaches of 1.5 and 2.0 were fitted in session 18: at
#: them the real lungs come apart (NSCLC Lung-Right in 2 to 4 significant pieces, a handle
#: in the breast Lt Lung; ``benchmarks/whole_stack_real.py``), so the fits keep to 1.0 or less.
COVER_REACHES = (0.0, 0.5, 1.0)
#: Weightings whose top 20 make up each pool: fixed here, never the shipped defaults (which
#: are fitted on every mesh, the held-out one included).
_ONES = {"singular_point": 1.0, "overlap": 1.0, "cover": 1.0, "buried": 1.0, "join": 1.0, "vanish": 1.0,
         "distance": 1.0, "cover_radius": 1.0, "cover_reach": 0.0, "continuation": 1.0, "drift": 1.0, "area_change": 1.0}
POOL_WEIGHTS = (
    _ONES,
    dict(_ONES, continuation=0.0, drift=0.0),
    dict(_ONES, drift=0.0),
    dict(_ONES, area_change=0.0),
    dict(_ONES, area_change=3.0),
    dict(_ONES, continuation=4.0, vanish=0.3),
    dict(_ONES, singular_point=0.3, buried=4.0),
    dict(_ONES, singular_point=2.0, cover=0.5),
    dict(_ONES, overlap=2.0, cover=0.3, distance=3.0),
    dict(_ONES, vanish=3.0, join=0.2, buried=10.0),
    dict(_ONES, cover_reach=1.0, cover=2.0),
    dict(_ONES, cover_reach=1.5, cover=2.0, join=0.2),
)
POOL_K = 20


@dataclasses.dataclass
class Item:
    """One interspace in the model, with its pool."""

    mesh: str
    cut: int
    index: int
    interspace: object
    truth: frozenset
    keys: list          # components of each pool candidate (frozensets)
    terms: dict         # (cover_radius, cover_reach) -> (P, len(TERMS)) array
    truth_at: int       # index of the truth in the pool


@dataclasses.dataclass
class Cut:
    mesh: str
    axis: int
    planes: int
    stack: object
    items: list         # Item per interspace (None where outside the model)
    truth_cg: tuple | None  # true (components, genus) when every interspace is in the model


def collect(meshes: dict, planes=PLANES, log=None) -> list:
    """Every cut of every mesh, with pools."""
    from toposlice.topology.stack_topology import end_regions, surface_summary

    cuts = []
    for name, (v, f) in meshes.items():
        group = GROUPS.get(name, name)
        for axis in range(3):
            for n in planes:
                t0 = time.perf_counter()
                ms = slice_mesh(v, f, axis=axis, planes=n)
                try:
                    st = ms.stack()
                except ToposliceError:
                    continue
                items = []
                for t, it in zip(ms.truths, st.interspaces):
                    items.append(_item(group, len(cuts), it, t) if t.in_model else None)
                truth_cg = None
                if all(x is not None for x in items):
                    k, _, g = surface_summary([len(s) for s in st.slices], [x.truth for x in items], end_regions(st))
                    truth_cg = (k, g)
                cuts.append(Cut(group, axis, n, st, items, truth_cg))
                if log:
                    log(f"{name} axis {axis} {n} planes: {len(items)} interspaces, {time.perf_counter() - t0:.1f} s")
    return cuts


def _item(group, cut, it, truth) -> Item:
    keys, seen = [], set()
    for w in POOL_WEIGHTS:
        r = it.ranked(POOL_K, weights=w)
        for c in r.candidates:
            key = frozenset(c.components)
            if key not in seen:
                seen.add(key)
                keys.append(key)
    if truth.components not in seen:
        keys.append(truth.components)
    comps = [sorted(k) for k in keys]
    terms = {(kappa, rho): cost_terms(it, comps, cover_radius=kappa, cover_reach=rho)
             for kappa in COVER_RADII for rho in COVER_REACHES}
    return Item(group, cut, it.index, it, truth.components, keys, terms, keys.index(truth.components))


def weight_vector(w: dict) -> np.ndarray:
    return np.array([float(w.get(n, 0.0)) for n in TERMS])


def terms_key(w: dict) -> tuple:
    """Which of a pool's term tables a weighting reads: its (cover_radius, cover_reach)."""
    return (w.get("cover_radius", 1.0), w.get("cover_reach", 0.0))


def pool_ranks(items, weights: dict) -> np.ndarray:
    """The truth's rank (0-based) in each item's pool under ``weights`` (ties count against it)."""
    return _Stacked(items, terms_key(weights)).ranks(weight_vector(weights))


#: Largest weight the search may give (a term beyond it would act as a hard rule).
MAX_WEIGHT = 20.0


def fit_weights(items, start: dict, *, rounds: int = 6, log=None) -> dict:
    """A coordinate search on the training pools: maximise top-1 hits, then top-5 hits."""
    def score(w):
        r = pool_ranks(items, w)
        return (int(np.sum(r == 0)), int(np.sum(r < 5)))

    def trials(n, cur):
        if n == "cover_radius":
            return [k for k in COVER_RADII if k != cur]
        if n == "cover_reach":
            return [k for k in COVER_REACHES if k != cur]
        trial = sorted(({round(cur * f, 4) for f in (0.0, 0.25, 0.5, 0.7, 0.85, 1.2, 1.4, 2.0, 4.0)} | {0.1, 0.3, 1.0})
                       - {cur})
        return [t for t in trial if t <= MAX_WEIGHT]

    return coordinate_search(start, list(TERMS) + ["cover_radius", "cover_reach"], trials, score, rounds,
                             (lambda s: log(f"  round: top-1 {s[0]}/{len(items)}, top-5 {s[1]}/{len(items)}")) if log else None)


def coordinate_search(start: dict, names, trials, score, rounds: int, log=None) -> dict:
    """From ``start``, for each name in turn, each value of ``trials(name, current)``; a move
    is kept when ``score`` (a tuple, larger is better) improves; ``rounds`` passes at most,
    stopping at a pass without a move."""
    best = dict(start)
    best_s = score(best)
    for _ in range(rounds):
        improved = False
        for n in names:
            for val in trials(n, best.get(n, 1.0 if n == "cover_radius" else 0.0)):
                w = dict(best, **{n: val})
                s = score(w)
                if s > best_s:
                    best, best_s, improved = w, s, True
        if log:
            log(best_s)
        if not improved:
            break
    return best


#: The continuation, drift and area change weights a fold with the other weights fixed chooses
#: from, and the cover term's reach and weight.
CONTINUATION_GRID = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0)
DRIFT_GRID = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
AREA_GRID = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)
REACH_GRID = COVER_REACHES
COVER_GRID = (1.0, 1.5, 2.0, 2.5, 3.0)


class _Stacked:
    """Every pool of ``items`` in one table (for scoring many weightings at once)."""

    def __init__(self, items, key):
        self.terms = np.concatenate([x.terms[key] for x in items])
        sizes = np.array([len(x.terms[key]) for x in items])
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.truth = self.starts + np.array([x.truth_at for x in items])
        self.item = np.repeat(np.arange(len(items)), sizes)

    def ranks(self, wv) -> np.ndarray:
        """The truth's rank (0-based) in each pool under the weight vector ``wv`` (ties count
        against it)."""
        c = self.terms @ wv
        ct = c[self.truth][self.item]
        less = np.add.reduceat((c < ct - 1e-9).astype(np.int64), self.starts)
        tied = np.add.reduceat((np.abs(c - ct) <= 1e-9).astype(np.int64), self.starts)
        return less + tied - 1


def fit_continuation(items, fixed: dict) -> dict:
    """``fixed`` with the continuation, drift and area change weights (of
    :data:`CONTINUATION_GRID`, :data:`DRIFT_GRID` and :data:`AREA_GRID`, every triple), then with
    those the cover term's reach and weight (of :data:`REACH_GRID` and :data:`COVER_GRID`), that
    rank the truth first most often on the training pools (then within the top 5). Ties go to
    the smaller weights (continuation first, then the drift), and to the smaller reach, then the
    smaller cover weight: the reach is a step from the model fitted without it."""
    tables = {}

    def fit(base, grid, keys):
        best, best_s = None, None
        for values in grid:
            w = dict(base, **dict(zip(keys, values)))
            key = terms_key(w)
            if key not in tables:
                tables[key] = _Stacked(items, key)
            r = tables[key].ranks(weight_vector(w))
            s = (int(np.sum(r == 0)), int(np.sum(r < 5)))
            if best_s is None or s > best_s:
                best, best_s = w, s
        return best

    first = fit(fixed, itertools.product(CONTINUATION_GRID, DRIFT_GRID, AREA_GRID), ("continuation", "drift", "area_change"))
    return fit(first, itertools.product(REACH_GRID, COVER_GRID), ("cover_reach", "cover"))


def exact_scores(items, weights: dict):
    """Top-1, top-5 hits and (margin, hit) of each item, ranked exactly with ``weights``."""
    rows = []
    for x in items:
        r = x.interspace.ranked(5, weights=weights)
        hits = [frozenset(c.components) == x.truth for c in r.candidates]
        costs = [c.cost for c in r.candidates]
        margin = costs[1] - costs[0] if len(costs) > 1 else math.inf
        rows.append((bool(hits and hits[0]), any(hits), margin, r))
    return rows


def stack_order(marginals) -> list:
    """Indices of an interspace's listed candidates by their whole-stack cost (the priced
    programme's max-marginal), ties in list order (the local ranking)."""
    return sorted(range(len(marginals)), key=lambda j: (marginals[j], j))


def stack_scores(cut, lists, prices: dict) -> list:
    """Per item of ``cut`` in the model: (top-1 hit, top-5 hit, margin) of the ranking *in
    context*, each interspace's listed candidates ordered by the least priced whole-stack cost
    of a topology through them (``lists``: every interspace's ``(cost, components)`` list)."""
    from toposlice.topology.stack_topology import _Programme, end_regions, piece_levels

    st = cut.stack
    mm = _Programme([len(s) for s in st.slices], lists, end_regions(st),
                    piece_levels(st, prices["piece_radius"])).marginals(prices)
    rows = []
    for x in cut.items:
        if x is None:
            continue
        order = stack_order(mm[x.index])
        hits = [frozenset(lists[x.index][j][1]) == x.truth for j in order[:5]]
        margin = mm[x.index][order[1]] - mm[x.index][order[0]] if len(order) > 1 else math.inf
        rows.append((bool(hits and hits[0]), any(hits), margin))
    return rows


#: The weights the fit for the ranking in context moves (the join weight stays: near 0 it
#: leaves the exact search's bound almost nothing to prune with, see RESULTS.md).
IN_CONTEXT_TERMS = ("cover", "singular_point", "distance", "vanish", "buried", "continuation", "drift", "area_change")
IN_CONTEXT_FACTORS = (0.5, 0.7, 0.85, 1.2, 1.4, 2.0)


def in_context_hits(cuts, train, weights: dict, prices: dict) -> tuple[int, int]:
    """Top-1 and top-5 hits of the ranking in context on the pools of the cuts ``train``
    whose interspaces all have pools (the lists: each pool's 20 best under ``weights``)."""
    h1 = h5 = 0
    for ci in train:
        if cuts[ci].truth_cg is None:
            continue
        for a, b, _ in stack_scores(cuts[ci], pool_rankings(cuts[ci].items, weights), prices):
            h1 += a
            h5 += b
    return h1, h5


def fit_in_context(cuts, train, start: dict, prices: dict, rounds: int = 2, log=None) -> dict:
    """A coordinate search over :data:`IN_CONTEXT_TERMS` (each multiplied by the factors of
    :data:`IN_CONTEXT_FACTORS`, at most :data:`MAX_WEIGHT`) for the most top-1 hits in context
    on the training cuts (then top-5), with ``prices`` fixed."""
    def trials(n, cur):
        return [v for v in (round(cur * f, 4) for f in IN_CONTEXT_FACTORS) if v != cur and v <= MAX_WEIGHT]

    return coordinate_search(start, IN_CONTEXT_TERMS, trials, lambda w: in_context_hits(cuts, train, w, prices), rounds,
                             (lambda s: log(f"  in-context round: top-1 {s[0]}, top-5 {s[1]}")) if log else None)


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def calibration_features(margin: np.ndarray) -> np.ndarray:
    """What the confidence is a logistic function of: the margin (capped) and its log."""
    from toposlice.topology.ranking import MARGIN_CAP

    m = np.minimum(np.asarray(margin, dtype=np.float64), MARGIN_CAP)
    return np.stack([np.ones_like(m), m, np.log(m + 1e-3)], axis=1)


def fit_logistic(X: np.ndarray, y: np.ndarray, ridge: float = 1e-3, iters: int = 100) -> np.ndarray:
    """Logistic regression by Newton's method (ridge on everything but the intercept)."""
    b = np.zeros(X.shape[1])
    reg = np.eye(X.shape[1]) * ridge
    reg[0, 0] = 0.0
    for _ in range(iters):
        p = sigmoid(X @ b)
        g = X.T @ (p - y) + reg @ b
        H = (X * (p * (1 - p))[:, None]).T @ X + reg + 1e-9 * np.eye(X.shape[1])
        step = np.linalg.solve(H, g)
        b -= step
        if np.max(np.abs(step)) < 1e-10:
            break
    return b


def pool_rankings(items, weights: dict, k: int = POOL_K):
    """Per item, its pool's candidates in order of cost under ``weights``: [(cost, components)]."""
    wv = weight_vector(weights)
    key = terms_key(weights)
    out = []
    for x in items:
        c = x.terms[key] @ wv
        order = np.lexsort((np.arange(len(c)), c))[:k]
        out.append([(float(c[j]), tuple(sorted(x.keys[j]))) for j in order])
    return out


#: The grids of the prices (``stack_topology.PRICES``). A handle seen on two slices or more
#: costs little or nothing on every mesh, a speck far less than a piece: their grids are short.
PRICE_GRID = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0)
HANDLE_GRID = (0.0, 0.25, 0.5)
SPECK_GRID = (0.0, 0.25, 0.5, 1.0)


def price_grid():
    """Every grid point of the prices, in order (smaller prices first)."""
    return [{"handle": a, "short_handle": s, "component": b, "speck": g}
            for a in HANDLE_GRID for s in PRICE_GRID for b in PRICE_GRID for g in SPECK_GRID]


#: Per (cut, piece radius, the lists' weights): the hit of each grid point (filled once; the
#: folds of a fixed-weight run share the lists, so each cut is scored once).
_HITS: dict = {}


def cut_hits(cuts, ci, lists, radius, tag) -> np.ndarray:
    """Whether the priced choice of cut ``ci`` has the true (components, genus), for every
    point of :func:`price_grid` (cached under ``tag``, which names the lists). The core's
    programme (what ``best_priced`` runs), its inputs converted once per cut."""
    key = (ci, radius, tag)
    if key not in _HITS:
        from toposlice.topology.stack_topology import _Programme, end_regions, piece_levels, surface_summary

        st = cuts[ci].stack
        sizes = [len(s) for s in st.slices]
        regions = end_regions(st)
        programme = _Programme(sizes, lists, regions, piece_levels(st, radius))
        seen: dict = {}
        out = []
        for p in price_grid():
            _, path, _ = programme.run(p)
            if path not in seen:
                k, _, g = surface_summary(sizes, [lists[i][j][1] for i, j in enumerate(path)], regions)
                seen[path] = (k, g) == cuts[ci].truth_cg
            out.append(seen[path])
        _HITS[key] = np.array(out)
    return _HITS[key]


def fit_prices(cuts, train, lists_of, radius, tag):
    """The grid point with the most true (components, genus) on ``train``: ``(prices, hits)``.
    Ties go to the point listed first (the smaller prices), but for the short-handle price:
    of the tied points with the first one's other prices, the middle short-handle price (the
    upper middle of an even run), away from both edges of the plateau. (A handle whose hole
    shows on one slice only has the least evidence; the edge of the plateau is the price at
    which the training meshes just keep every such true handle. Ties to the largest
    short-handle price were run once, see RESULTS.md: held out, worse on every figure.)"""
    total = sum(cut_hits(cuts, ci, lists_of(ci), radius, tag).astype(int)
                for ci in train if cuts[ci].truth_cg is not None)
    grid = price_grid()
    k = int(np.argmax(total))
    return middle_short_handle(grid, total, k), int(total[k])


def middle_short_handle(grid, total, k) -> dict:
    """Of the grid points that score ``total[k]`` and share point ``k``'s prices but the
    short-handle one, the one whose short-handle price is the (upper) middle of theirs.

    >>> g = [{"handle": 0, "short_handle": s, "component": 1, "speck": 0} for s in (1, 2, 3, 5)]
    >>> middle_short_handle(g, [4, 5, 5, 4], 1)["short_handle"]
    3
    """
    others = {n: v for n, v in grid[k].items() if n != "short_handle"}
    tied = sorted(p["short_handle"] for p, t in zip(grid, total)
                  if t == total[k] and all(p[n] == v for n, v in others.items()))
    return dict(grid[k], short_handle=tied[len(tied) // 2])


def refit_prices(cuts, train, lists_of, start: dict, tag, rounds: int = 2) -> dict:
    """A coordinate search over the prices from ``start`` (each over its grid, the piece
    radius fixed) for the most true (components, genus) on ``train``: the prices again after
    the weights moved (a fraction of :func:`fit_prices`' full grid)."""
    from toposlice.topology.stack_topology import _Programme, end_regions, piece_levels, surface_summary

    radius = start["piece_radius"]
    progs = {}
    for ci in train:
        if cuts[ci].truth_cg is not None:
            st = cuts[ci].stack
            sizes = [len(s) for s in st.slices]
            lists = lists_of(ci)
            progs[ci] = (_Programme(sizes, lists, end_regions(st), piece_levels(st, radius)), sizes, lists)

    def hits(p):
        n = 0
        for ci, (prog, sizes, lists) in progs.items():
            _, path, _ = prog.run(p)
            k, _, g = surface_summary(sizes, [lists[i][j][1] for i, j in enumerate(path)], end_regions(cuts[ci].stack))
            n += (k, g) == cuts[ci].truth_cg
        return n

    grids = {"handle": HANDLE_GRID, "short_handle": PRICE_GRID, "component": PRICE_GRID, "speck": SPECK_GRID}
    best = {k: start[k] for k in grids}
    best_h = hits(best)
    for _ in range(rounds):
        improved = False
        for name, grid in grids.items():
            for v in grid:
                if v == best[name]:
                    continue
                p = dict(best, **{name: v})
                h = hits(p)
                if h > best_h:
                    best, best_h, improved = p, h, True
        if not improved:
            break
    return dict(best, piece_radius=radius)


#: The piece radii (fractions of the spacing, ``stack_topology.PIECE_MIN_RADIUS``) tried
#: with the prices; ties go to the larger radius. Below the radius a piece pays the speck
#: price. Smaller radii (0.0625, 0.03125, 0) were tried with the component price alone: on the
#: speckled prostate phantom (``benchmarks/hostile.py``) pricing every speck as a piece joins
#: noise to noise (label 7: 28 crossing pairs, against none at 0.125).
RADIUS_GRID = (0.5, 0.25, 0.125)


def fit_pieces_and_prices(cuts, train, lists_of, tag=None) -> tuple[float, dict]:
    """The piece radius and the prices with the most true (components, genus) on ``train``
    (cut indices); ``lists_of(ci)`` gives a cut's pool rankings, ``tag`` names them (cuts
    scored under the same tag are scored once)."""
    best = None
    tag = tag if tag is not None else object()
    for radius in RADIUS_GRID:
        prices, hits = fit_prices(cuts, train, lists_of, radius, tag)
        if best is None or hits > best[2]:
            best = (radius, prices, hits)
    return best[0], best[1]


def probability(margin, beta) -> np.ndarray:
    """The confidence for margins under calibration ``beta`` (the shipped formula,
    ``toposlice.topology.ranking.confidence_from_margin``)."""
    from toposlice.topology.ranking import confidence_from_margin

    return np.array([confidence_from_margin(m, tuple(beta)) for m in np.atleast_1d(margin)])
