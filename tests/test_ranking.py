"""Ranking: exact k best (against scoring every candidate), API, objectives, CLI."""

import json
import math
import random

import numpy as np
import pytest

from toposlice.cli import main
from toposlice.errors import InfeasibleSingularitiesError, OutOfRangeError
from toposlice.stack import ContourStack
from toposlice.topology.ranking import rank_interspace


def circle(cx, cy, r, n=20):
    return [[cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)] for k in range(n)]


def random_slice(rng, cells=4, jitter=2.0):
    cs = []
    for c in range(cells):
        if rng.random() < 0.25:
            continue
        cx, cy = (c % 3) * 10 + jitter * (rng.random() - 0.5), (c // 3) * 10 + jitter * (rng.random() - 0.5)
        r = 3 + rng.random()
        cs.append(circle(cx, cy, r))
        if rng.random() < 0.3:
            cs.append(circle(cx, cy, r * 0.5))
            if rng.random() < 0.3:
                cs.append(circle(cx, cy, r * 0.2))
    return cs


def random_interspace(seed):
    rng = random.Random(seed)
    st = ContourStack.from_slices([(0.0, random_slice(rng)), (2.0, random_slice(rng))])
    return st.interspace(0)


@pytest.mark.parametrize("seed", range(30))
def test_top_k_is_exact_against_brute_force(seed):
    it = random_interspace(seed)
    total = sum(it.census().values())
    if total > 100_000:
        pytest.skip("too many candidates to score them all")
    for objective in ("overlap", "paper"):
        for s in (None, it.minimum_singularities()):
            k = 8
            fast = it.ranked(k, singularities=s, objective=objective)
            brute = rank_interspace(it.lower, it.upper, k=k, singularities=s, objective=objective, _brute=True)
            assert fast.exhaustive
            assert [c.components for c in fast] == [c.components for c in brute], (seed, objective, s)
            assert [c.cost for c in fast] == pytest.approx([c.cost for c in brute], abs=1e-9)


def test_ranking_result_object():
    it = random_interspace(3)
    r = it.ranked(5)
    assert len(r) == min(5, sum(it.census().values()))
    assert [c.rank for c in r] == list(range(len(r)))
    costs = [c.cost for c in r]
    assert costs == sorted(costs)
    assert r.best is r[0] and r.objective == "overlap" and r.singularities is None
    again = it.ranked(5)
    assert [c.components for c in again] == [c.components for c in r]  # deterministic
    assert r.best.to_dict()["rank"] == 0
    assert len(it.ranked(0)) == 0


def test_fixed_singularities_and_errors():
    it = random_interspace(7)
    s = it.minimum_singularities()
    assert all(c.singularities == s for c in it.ranked(10, singularities=s))
    with pytest.raises(InfeasibleSingularitiesError):
        it.ranked(3, singularities=s + 1)
    with pytest.raises(OutOfRangeError, match="unknown objective 'best'; allowed: 'overlap', 'paper'"):
        it.ranked(3, objective="best")
    with pytest.raises(OutOfRangeError, match="k must be"):
        it.ranked(-1)
    with pytest.raises(OutOfRangeError, match="unknown weight"):
        it.ranked(3, weights={"foo": 1.0})


def test_the_objective_prefers_the_overlapping_match():
    sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]  # noqa: E731
    st = ContourStack.from_slices([(0.0, [sq(0, 4), sq(10, 4)]), (2.0, [sq(9, 5), sq(1, 3)])])
    for objective in ("overlap", "paper"):
        best = st.interspace(0).ranked(1, objective=objective).best
        assert best.components == (((0,), (1,)), ((1,), (0,)))


def test_cli_enumerate(capsys, tmp_path):
    rng = random.Random(11)
    st = ContourStack.from_slices([(0.0, random_slice(rng, 6)), (2.0, random_slice(rng, 6)), (4.0, random_slice(rng, 6))])
    p = tmp_path / "s.json"
    st.save(p)
    assert main(["enumerate", str(p), "--top", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["interspaces"]) == 2
    for entry, it in zip(doc["interspaces"], st.interspaces):
        assert entry["count"] == it.count(singularities=entry["singularities"])
        assert [c["rank"] for c in entry["candidates"]] == list(range(len(entry["candidates"])))
        for c in entry["candidates"]:
            lo = sorted(j for a, _ in c["components"] for j in a)
            assert lo == list(range(entry["lower_contours"]))
    assert main(["enumerate", str(p), "--interspace", "1", "--top", "2", "--objective", "paper"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("interspace 1") and "#1" in out
    assert main(["enumerate", str(p), "--interspace", "5"]) == 2


def test_node_limit_is_reported_not_hidden():
    rng = random.Random(5)
    st = ContourStack.from_slices([(0.0, random_slice(rng, 9)), (2.0, random_slice(rng, 9))])
    it = st.interspace(0)
    full = it.ranked(10)
    assert full.exhaustive and full.left_out == 0 and full.total == sum(it.census().values())
    cut = rank_interspace(it.lower, it.upper, k=10, node_limit=3)
    assert not cut.exhaustive and 0 < cut.left_out <= cut.total


@pytest.mark.parametrize("family", ["random", "clustered", "mixed", "nested", "jittered", "holes"])
def test_top_20_is_exact_on_the_layout_families(family):
    """The benchmark's layout families (``benchmarks/ranking_families.py``), 6 against 6 at
    s = 4 (the most members a part can have, where the search's bounds over growing parts do
    the most): the exact top 20 equals the brute-force one."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from ranking_families import layout
    finally:
        sys.path.pop(0)
    it = layout(family, 6, 6, 5)
    fast = it.ranked(20, singularities=4)
    brute = rank_interspace(it.lower, it.upper, k=20, singularities=4, _brute=True)
    assert fast.exhaustive
    assert [c.cost for c in fast] == pytest.approx([c.cost for c in brute], abs=1e-9)
    assert [c.components for c in fast] == [c.components for c in brute]


def test_the_worst_known_layout_is_flagged_when_the_budget_runs_out():
    """The worst layout known (``holes``: outer contours with holes at random, 12 against 12;
    benchmarks/RESULTS.md): with a budget too short for the exact search, the ranking says it is
    not exact, and its best is still a valid candidate (every contour in one component)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from ranking_families import layout
    finally:
        sys.path.pop(0)
    it = layout("holes", 12, 12, 3017)
    r = it.ranked(20, time_limit=0.005)
    assert r.exhaustive or r.method in ("clusters", "partial")
    lo = sorted(j for a, _ in r.best.components for j in a)
    up = sorted(j for _, b in r.best.components for j in b)
    assert lo == list(range(len(it.lower))) and up == list(range(len(it.upper)))
    # a fixed s: flagged, and topped up from the enumeration to 20 valid candidates at that s
    fixed = it.ranked(20, singularities=4, time_limit=0.005)
    assert not fixed.exhaustive and len(fixed.candidates) == 20
    assert all(c.singularities == 4 for c in fixed.candidates)
    assert [c.cost for c in fixed.candidates] == sorted(c.cost for c in fixed.candidates)


def test_the_stated_worst_case_is_ranked_exactly():
    """The worst layout known, stated in benchmarks/RESULTS.md (``holes`` seed 29: 12 against 12
    contours with holes, s = 6, 186,278,400 candidates): with no time limit the search ends
    exhaustive, with 20 valid candidates at s = 6 in cost order; the check of s and the skipped
    listing (a quick count) take their short paths."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from ranking_families import layout
    finally:
        sys.path.pop(0)
    it = layout("holes", 12, 12, 29017)
    assert it.minimum_singularities() == 6
    assert it.count(singularities=6) == 186_278_400
    r = it.ranked(20, singularities=6, time_limit=float("inf"))
    assert r.exhaustive and len(r.candidates) == 20
    assert all(c.singularities == 6 for c in r.candidates)
    assert [c.cost for c in r.candidates] == sorted(c.cost for c in r.candidates)
    for c in r.candidates:
        assert sorted(j for a, _ in c.components for j in a) == list(range(len(it.lower)))
        assert sorted(j for _, b in c.components for j in b) == list(range(len(it.upper)))


def _three_slices(shift):
    """A thin limb that moves ``shift`` a slice beside a body that stays put, on three slices."""
    body = circle(0, 0, 6)
    return ContourStack.from_slices([(0.0, [body, circle(10, 0, 1)]), (1.0, [body, circle(10 + shift, 0, 1)]),
                                     (2.0, [body, circle(10 + 2 * shift, 0, 1)])])


def test_continuation_scores_follow_each_contour_from_the_slice_beyond():
    st = _three_slices(1.5)
    lo, up = st.interspace(1).continuation()
    assert lo.shape == (2,) and up.shape == (2,)
    assert lo.tolist() == [1.0, 1.0]  # both carried on from slice 0 land on slice 2
    assert up.tolist() == [0.0, 0.0]  # no slice above the top one
    lo0, up0 = st.interspace(0).continuation()
    assert lo0.tolist() == [0.0, 0.0] and up0.tolist() == [1.0, 1.0]
    # the limb drifts off the next slice's: its score falls as exp(-d / r)
    far = ContourStack.from_slices([(0.0, [circle(10, 0, 1)]), (1.0, [circle(11, 0, 1)]), (2.0, [circle(20, 0, 1)])])
    (s,), _ = far.interspace(1).continuation()
    assert 0.0 < s < math.exp(-5)


def test_a_contour_that_would_go_on_costs_more_to_end():
    """The limb that vanishes pays the continuation weight times its score, and nothing else changes."""
    st = _three_slices(1.5)
    it = st.interspace(1)
    comps = (((0,), (0,)), ((1,), ()), ((), (1,)))  # the limb ends, and a new one starts
    cands = {w: {c.components: c.cost for c in it.ranked(50, weights={"continuation": w})} for w in (0.0, 2.0)}
    lo, up = it.continuation()
    # each vanishing contour's score, scaled as the cover term is (min(1, r / (cover_radius h)))
    scale = [min(1.0, math.sqrt(a / math.pi) / it.spacing) for a in (it.lower.areas()[1], it.upper.areas()[1])]
    assert math.isclose(cands[2.0][comps] - cands[0.0][comps], 2.0 * (scale[0] * lo[1] + scale[1] * up[1]))
    assert cands[2.0][(((0,), (0,)), ((1,), (1,)))] == cands[0.0][(((0,), (0,)), ((1,), (1,)))]


def test_continuation_scores_of_the_wrong_shape_are_refused():
    it = _three_slices(1.5).interspace(1)
    with pytest.raises(OutOfRangeError, match="continuation"):
        rank_interspace(it.lower, it.upper, continuation=([0.5], [0.5, 0.5]))
    with pytest.raises(OutOfRangeError, match=r"\[0, 1\]"):
        rank_interspace(it.lower, it.upper, continuation=([0.5, 2.0], [0.5, 0.5]))


@pytest.mark.parametrize("seed", range(12))
def test_top_k_is_exact_with_continuation_scores(seed):
    rng = random.Random(seed)
    it = random_interspace(seed)
    if sum(it.census().values()) > 100_000:
        pytest.skip("too many candidates to score them all")
    cont = ([rng.random() for _ in it.lower.contours], [rng.random() for _ in it.upper.contours])
    m, n = len(it.lower.contours), len(it.upper.contours)
    drift = (np.array([[rng.random() for _ in range(n)] for _ in range(m)]).reshape(m, n),
             np.array([[rng.random() for _ in range(m)] for _ in range(n)]).reshape(n, m))
    for d in (None, drift):
        exact = rank_interspace(it.lower, it.upper, k=10, continuation=cont, drift=d)
        brute = rank_interspace(it.lower, it.upper, k=10, continuation=cont, drift=d, _brute=True)
        assert [c.components for c in exact] == [c.components for c in brute]
        assert all(math.isclose(a.cost, b.cost, abs_tol=1e-9) for a, b in zip(exact, brute))


def test_drift_scores_follow_each_contour_from_the_slice_beyond():
    """A contour that goes straight on has no drift toward the contour it lands on and a
    drift near 1 toward one far beside it; with no slice beyond, or toward a hole, none."""
    sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    st = ContourStack.from_slices([(0.0, [sq(0, 2)]), (1.0, [sq(0, 2)]), (2.0, [sq(0, 2), sq(20, 2)])])
    lo, up = st.interspace(1).drift()
    assert lo.shape == (1, 2) and up.shape == (2, 1)
    assert lo[0, 0] == 0.0 and lo[0, 1] > 0.999
    assert np.all(up == 0.0)  # nothing above the top slice
    lo0, up0 = st.interspace(0).drift()
    assert np.all(lo0 == 0.0)  # nothing below the bottom slice
    assert up0[0, 0] == 0.0  # the square comes down straight from the slice above
    assert st.interspace(1).drift() is st.interspace(1).drift()
    assert not lo.flags.writeable


def test_drifts_of_the_wrong_shape_are_refused():
    it = _three_slices(1.5).interspace(1)
    m, n = len(it.lower.contours), len(it.upper.contours)
    with pytest.raises(OutOfRangeError, match="drift must be two arrays"):
        rank_interspace(it.lower, it.upper, drift=(np.zeros((m, n)), np.zeros((m, n + 1))))
    with pytest.raises(OutOfRangeError, match=r"\[0, 1\]"):
        rank_interspace(it.lower, it.upper, drift=(np.full((m, n), 2.0), np.zeros((n, m))))


def test_a_matched_part_pays_its_drift():
    """The drift term: a candidate's cost grows by the weight times its members' least drifts."""
    sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
    st = ContourStack.from_slices([(0.0, [sq(0, 2)]), (1.0, [sq(0, 2)]), (2.0, [sq(3, 2)])])
    it = st.interspace(1)
    d = float(it.drift()[0][0, 0])
    assert 0.0 < d < 1.0  # heading straight up, the square above is beside it
    c0 = it.ranked(1, weights={"drift": 0.0}, singularities=0).best.cost
    c1 = it.ranked(1, weights={"drift": 2.0}, singularities=0).best.cost
    assert math.isclose(c1 - c0, 2.0 * d, rel_tol=1e-9)
    # scaled as the cover term: min(1, r / (cover_radius h)), r the square's equivalent radius
    f = min(1.0, math.sqrt(4.0 / math.pi) / 2.0)
    c0 = it.ranked(1, weights={"drift": 0.0, "cover_radius": 2.0}, singularities=0).best.cost
    c1 = it.ranked(1, weights={"drift": 2.0, "cover_radius": 2.0}, singularities=0).best.cost
    assert math.isclose(c1 - c0, 2.0 * f * d, rel_tol=1e-9)
    from toposlice.topology.ranking import TERMS, cost_terms
    t = cost_terms(it, [it.ranked(1, singularities=0).best])
    assert math.isclose(t[0][TERMS.index("drift")], d, rel_tol=1e-9)


def test_a_stack_keeps_its_interspaces_until_its_slices_change():
    """An interspace caches what it computes once (its continuation scores): the stack hands
    out the same interspace each time, and new ones once its slices are replaced."""
    st = _three_slices(1.5)
    it = st.interspace(1)
    assert st.interspace(1) is it and st.interspaces[1] is it
    assert st.interspace(1).continuation() is it.continuation()
    st.slices = st.slices[:2] + (ContourStack.from_slices([(5.0, [circle(0, 0, 6)])]).slices[0],)
    fresh = st.interspace(1)
    assert fresh is not it and fresh.upper.z == 5.0
    assert fresh.continuation()[0].shape == (2,)


def test_an_exact_ranking_serves_every_shorter_one():
    """An interspace keeps its exact rankings: ``ranked(k)`` after ``ranked(k')`` with k <= k'
    is the first k of it (the same candidates a fresh search gives), for the same arguments only."""
    st = _three_slices(1.5)
    it = st.interspace(1)
    long = it.ranked(6)
    short = it.ranked(3)
    assert short.exhaustive and short.candidates == long.candidates[:3]
    fresh = ContourStack.from_slices([(s.z, list(s.contours)) for s in st.slices]).interspace(1).ranked(3)
    assert [c.components for c in fresh] == [c.components for c in short]
    assert [c.cost for c in fresh] == [c.cost for c in short]
    other = it.ranked(3, weights={"drift": 0.0, "continuation": 0.0})
    assert other.candidates is not short.candidates and other.custom_weights
    assert it.ranked(8).candidates[:6] == long.candidates


def test_the_kept_rankings_do_not_excuse_bad_arguments():
    it = _three_slices(1.5).interspace(1)
    it.ranked(6)
    for kw in (dict(k=-1), dict(k=True), dict(k=2, time_limit=-1.0)):
        with pytest.raises(OutOfRangeError):
            it.ranked(**kw)


def test_the_cover_within_a_reach_counts_a_contour_beside_its_partner():
    # a limb cut at a coarse spacing: its two contours do not overlap (1 apart), but each lies
    # within 1.5 spacings (6) of the other
    from toposlice.topology.ranking import TERMS, cost_terms

    def circle(cx, r, n=48):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.c_[cx + r * np.cos(t), r * np.sin(t)]

    it = ContourStack.from_slices([(0.0, [circle(0.0, 2.0)]), (4.0, [circle(5.0, 2.0)])]).interspace(0)
    cover = TERMS.index("cover")
    matched = [[((0,), (0,))]]
    by_area = cost_terms(it, matched, cover_reach=0.0)[0, cover]
    near = cost_terms(it, matched, cover_reach=0.25)[0, cover]
    within = cost_terms(it, matched, cover_reach=1.5)[0, cover]
    # by area: each contour wholly uncovered, times min(1, r / h) = 0.5
    assert by_area == pytest.approx(1.0, rel=1e-2)
    # a reach of 1 (a quarter spacing) covers the strip of each within 1 of the other: a little
    assert 0.6 < near < 1.0
    assert within == 0.0
    # and the ranking with the reach matches them rather than closing both
    best = it.ranked(1, weights={"cover_reach": 1.5, "cover": 2.0}).best
    assert sorted(best.components) == [((0,), (0,))]
