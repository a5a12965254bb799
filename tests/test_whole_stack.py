"""The whole-stack choice (priced optimum), the objective's terms and the confidence (issue 13)."""

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import toposlice
from toposlice.cli import main
from toposlice.demo import sample_stacks
from toposlice.stack import ContourStack
from toposlice.topology.ranking import CALIBRATION, TERMS, confidence_from_margin, cost_terms
from toposlice.topology.stack_topology import (CALIBRATION_IN_CONTEXT, PRICES, StackTopology, best_priced, end_regions,
                                               piece_counts, significant_pieces)

from conftest import circle, shared_file



@st.composite
def small_stacks(draw):
    """3 or 4 slices of 1-3 disjoint circles each, jittered: few candidates per interspace.
    Some circles are specks (radius 0.15 or 0.2 against the spacing of 2, below
    ``PIECE_MIN_RADIUS``)."""
    n_slices = draw(st.integers(3, 4))
    slices = []
    radius = st.sampled_from([0.15, 0.2]) | st.floats(1.5, 3.5)
    for k in range(n_slices):
        m = draw(st.integers(1, 3))
        cs = [circle(10 * j + draw(st.floats(-2, 2)), draw(st.floats(-2, 2)), draw(radius)) for j in range(m)]
        slices.append((2.0 * k, cs))
    return ContourStack.from_slices(slices)


def priced_cost(t, prices, stack=None) -> float:
    """A topology's cost with the prices, from its own counts (:class:`StackTopology`) and,
    with ``stack``, its pieces counted directly (significant ones and specks; the first piece
    free); without, every piece counts as significant."""
    p = dict(PRICES, **prices)
    if stack is None:
        sig, specks = t.components, 0
    else:
        sig, specks = piece_counts(stack, [c.components for c in t.choices])
    first = p["component"] if sig else (p["speck"] if specks else 0.0)
    return (t.cost + p["handle"] * (t.genus - t.short_handles) + p["short_handle"] * t.short_handles
            + p["component"] * sig + p["speck"] * specks - first)


def brute_priced(stack, prices):
    """The least priced cost over every combination of every candidate (a brute-force oracle)."""
    its = stack.interspaces
    lists = [list(it.ranked(10_000).candidates) for it in its]
    sizes = [len(s) for s in stack.slices]
    regions = end_regions(stack)
    best = math.inf
    for combo in itertools.product(*lists):
        t = StackTopology.of(sizes, list(combo), regions)
        best = min(best, priced_cost(t, prices, stack))
    return best


@settings(max_examples=25, deadline=None)
@given(small_stacks(), st.sampled_from([(0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.5, 0.5), (3.0, 3.0, 3.0, 1.0),
                                        (0.0, 0.0, 5.0, 0.0), (0.0, 3.0, 2.0, 0.25), (1.0, 0.0, 1.0, 2.0),
                                        (0.25, 8.0, 0.0, 0.0), (0.0, 0.0, 0.0, 3.0)]))
def test_best_priced_equals_the_brute_force_optimum(stack, ab):
    prices = {"handle": ab[0], "short_handle": ab[1], "component": ab[2], "speck": ab[3]}
    n = 1
    for it in stack.interspaces:
        n *= sum(it.census().values())
    if n > 20_000:
        return
    got = best_priced(stack, prices=prices, start=2)  # short lists: the certificate must grow them
    assert got.exact
    t = got.topology
    assert priced_cost(t, prices, stack) == pytest.approx(brute_priced(stack, prices), abs=1e-9)


@settings(max_examples=20, deadline=None)
@given(small_stacks(), st.sampled_from([(0.0, 3.0, 2.0, 1.0), (1.0, 1.0, 0.5, 0.5), (0.0, 0.0, 5.0, 0.0)]))
def test_the_ranking_in_context_is_the_brute_force_best_through_each_candidate(stack, ab):
    """With every candidate listed, each interspace's candidates in context cost what the
    cheapest priced topology through them costs (every combination tried), in ascending order;
    the first is the whole-stack choice's cost."""
    prices = {"handle": ab[0], "short_handle": ab[1], "component": ab[2], "speck": ab[3]}
    its = stack.interspaces
    lists = [list(it.ranked(10_000).candidates) for it in its]
    if math.prod(len(x) for x in lists) > 5_000:
        return
    sizes, regions = [len(s) for s in stack.slices], end_regions(stack)
    through: dict = {}
    for combo in itertools.product(*lists):
        cost = priced_cost(StackTopology.of(sizes, list(combo), regions), prices, stack)
        for i, c in enumerate(combo):
            key = (i, c.components)
            through[key] = min(through.get(key, math.inf), cost)
    got = best_priced(stack, prices=prices, start=10_000, in_context=True)
    best = priced_cost(got.topology, prices, stack)
    assert len(got.in_context) == len(its)
    for ctx in got.in_context:
        assert len(ctx.candidates) == len(lists[ctx.index])
        for c, cost in zip(ctx.candidates, ctx.stack_costs):
            assert cost == pytest.approx(through[(ctx.index, c.components)], abs=1e-9)
        assert list(ctx.stack_costs) == sorted(ctx.stack_costs)
        assert ctx.stack_costs[0] == pytest.approx(best, abs=1e-9)
        assert through[(ctx.index, got.topology.choices[ctx.index].components)] == pytest.approx(best, abs=1e-9)
        assert ctx.best.components == got.topology.choices[ctx.index].components
        if len(ctx.candidates) > 1:
            assert ctx.margin == pytest.approx(ctx.stack_costs[1] - ctx.stack_costs[0])
            assert 0.0 < ctx.confidence < 1.0
        else:
            assert ctx.margin == math.inf and ctx.confidence == 1.0


def test_the_ranking_in_context_starts_with_the_automatic_choice():
    stack = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    ctx = stack.ranked_in_context()
    auto = best_priced(stack).topology
    optimum = priced_cost(auto, {}, stack)
    assert [c.index for c in ctx] == list(range(len(stack.interspaces)))
    for c, pick in zip(ctx, auto.choices):
        assert c.stack_costs[0] == pytest.approx(optimum, abs=1e-9)
        assert c.best.components == pick.components  # (ties go to the whole-stack choice)


def test_the_certificate_allows_for_the_first_piece_given_back():
    """Found by the property test above: the programme charges a piece as it closes and gives
    the first piece's price back at the top, so the bound on an unlisted candidate must allow for
    that refund (else a shorter list is wrongly certified)."""
    stack = ContourStack.from_slices([(0.0, [circle(0, 0, 0.15), circle(10, 0, 2.0)]), (2.0, [circle(0, 0, 0.15)]),
                                      (4.0, [circle(0, 1.5, 0.15), circle(9, 0, 0.15)])])
    prices = {"handle": 3.0, "short_handle": 3.0, "component": 3.0, "speck": 1.0}
    got = best_priced(stack, prices=prices, start=2)
    assert got.exact
    assert priced_cost(got.topology, prices, stack) == pytest.approx(brute_priced(stack, prices), abs=1e-9)


@settings(max_examples=20, deadline=None)
@given(small_stacks(), st.integers(0, 2))
def test_excluded_candidates_are_avoided_exactly(stack, pick):
    """``exclude`` takes a candidate out of one interspace: the result is the brute-force
    optimum over the others, still with its certificate."""
    prices = dict(PRICES)
    n = 1
    for it in stack.interspaces:
        n *= sum(it.census().values())
    if n > 20_000:
        return
    first = best_priced(stack, prices=prices)
    i = pick % len(stack.interspaces)
    banned = first.topology.choices[i].components
    if sum(stack.interspaces[i].census().values()) < 2:
        return
    got = best_priced(stack, prices=prices, start=2, exclude={i: {banned}})
    assert got.exact and got.topology.choices[i].components != banned
    its = stack.interspaces
    lists = [[c for c in it.ranked(10_000).candidates if k != i or c.components != banned] for k, it in enumerate(its)]
    sizes = [len(s) for s in stack.slices]
    regions = end_regions(stack)
    want = min(priced_cost(t, prices, stack)
               for t in (StackTopology.of(sizes, list(combo), regions) for combo in itertools.product(*lists)))
    assert priced_cost(got.topology, prices, stack) == pytest.approx(want, abs=1e-9)


def test_excluding_every_candidate_is_an_error():
    stack = ContourStack.from_slices([(0.0, [circle(0, 0, 2)]), (2.0, [circle(0, 0, 2)])])
    only = [c.components for c in stack.interspaces[0].ranked(100).candidates]
    with pytest.raises(toposlice.InfeasibleConstraintError, match="excluded"):
        best_priced(stack, exclude={0: set(only)})


def test_prices_are_checked():
    stack = sample_stacks()["ring"]
    with pytest.raises(toposlice.ArgumentError, match="unknown price"):
        best_priced(stack, prices={"holes": 1})
    with pytest.raises(toposlice.ArgumentError, match=">= 0"):
        best_priced(stack, prices={"handle": -1})
    assert set(PRICES) == {"handle", "short_handle", "component", "speck"}


def _split_merge(gap_slices: int):
    """One circle that splits into two, which stay apart for ``gap_slices`` slices and merge
    again: a handle whose hole shows on that many slices."""
    one, two = [circle(0, 0, 6)], [circle(-4, 0, 2.5), circle(4, 0, 2.5)]
    planes = [one] + [two] * gap_slices + [one]
    return ContourStack.from_slices([(3.0 * k, cs) for k, cs in enumerate(planes)])


@pytest.mark.parametrize("gap", [1, 2, 3])
def test_a_handle_is_short_when_its_hole_shows_on_one_slice(gap):
    """The oracle :func:`short_handles` (a cycle through one slice's contours) against the
    programme's own count, on a handle whose hole shows on 1, 2 or 3 slices."""
    from toposlice.topology.stack_topology import short_handles, surface_summary

    stack = _split_merge(gap)
    sizes = [len(s) for s in stack.slices]
    split, merge = [((0,), (0, 1))], [((0, 1), (0,))]
    keep = [((0,), (0,)), ((1,), (1,))]
    comps = [split] + [keep] * (gap - 1) + [merge]
    assert surface_summary(sizes, comps)[2] == 1
    assert short_handles(sizes, comps) == (1 if gap == 1 else 0)
    # the handle's price is the one of its kind: priced dear, the whole-stack choice has no
    # handle of that kind (it may take handles of the other, free, kind instead)
    kind = "short_handle" if gap == 1 else "handle"
    free = best_priced(stack, prices={"handle": 0.0, "short_handle": 0.0, "component": 0.0}).topology
    assert (free.genus, free.short_handles) == (1, 1 if gap == 1 else 0)
    other = "handle" if kind == "short_handle" else "short_handle"
    kept = best_priced(stack, prices={kind: 0.0, other: 100.0, "component": 0.0}).topology
    assert kept.genus == 1
    dropped = best_priced(stack, prices={kind: 100.0, other: 0.0, "component": 0.0}).topology
    assert (dropped.short_handles if kind == "short_handle" else dropped.genus - dropped.short_handles) == 0


def test_local_and_auto_topologies():
    stack = sample_stacks()["ring"]
    local = toposlice.reconstruct(stack, "local")
    assert [c.components for c in local.choices] == [it.ranked(1).best.components for it in stack.interspaces]
    auto = toposlice.reconstruct(stack)
    want = best_priced(stack).topology
    assert [c.components for c in auto.choices] == [c.components for c in want.choices]
    assert (auto.report.components, auto.report.genus) == (want.components, want.genus)


def test_the_whole_stack_choice_makes_each_nsclc_lung_one_piece():
    """A lung is one piece: the prices make one where the per-interspace choice has several
    (specks far smaller than the spacing and cavities do not count), with no more handles."""
    path = shared_file("rtstruct", "mirp-nsclc-lung1-001-rs.dcm")
    for name in ("Lung-Left", "Lung-Right"):
        stack = toposlice.load(path, structure=name)
        local = best_priced(stack, prices={"handle": 0.0, "short_handle": 0.0, "component": 0.0, "speck": 0.0}).topology
        auto = best_priced(stack).topology
        assert sum(piece_counts(stack, [c.components for c in local.choices])) > 1
        assert significant_pieces(stack, auto.choices) == 1
        assert auto.genus <= local.genus
        assert auto.components < local.components


def test_a_whole_stack_choice_that_cannot_be_built_cleanly_is_chosen_again(monkeypatch):
    """NSCLC Lung-Right ranked without the drift term and with the cover by area (as before
    issue 13's drift and cover reach): the cheapest priced topology joins a 1.2 mm² speck
    beside the lung in one interspace, and that join's surface crosses itself. The
    reconstruction excludes it, chooses the whole stack again (exactly, without it) and builds
    a surface with no crossing, and says so. (With the default weights the speck stays apart
    from the start.)"""
    from toposlice.stack import Interspace

    ranked = Interspace.ranked
    before = {"drift": 0.0, "cover_reach": 0.0, "cover": 1.0}

    def without_drift(self, k=20, *, weights=None, **kw):
        return ranked(self, k, weights=before if weights is None else weights, **kw)

    monkeypatch.setattr(Interspace, "ranked", without_drift)
    path = shared_file("rtstruct", "mirp-nsclc-lung1-001-rs.dcm")
    stack = toposlice.load(path, structure="Lung-Right")
    first = best_priced(stack).topology
    r = toposlice.reconstruct(stack)
    assert r.report.ok and r.report.self_intersections == 0
    notes = [w for w in r.warnings if "crossed itself" in w]
    assert len(notes) == 1
    import re

    excluded = [int(x) for x in re.search(r"interspace\(s\) ([\d, ]+);", notes[0]).group(1).split(",")]
    assert all(r.choices[i].components != first.choices[i].components for i in excluded)
    # still the priced optimum's kind of answer: one lung, no more handles than it had
    assert significant_pieces(stack, r.choices) == 1
    assert r.report.genus <= first.genus


@settings(max_examples=30, deadline=None)
@given(small_stacks())
def test_cost_terms_reproduce_the_costs(stack):
    w = dict(zip(TERMS, np.random.default_rng(0).uniform(0.1, 3.0, len(TERMS))))
    for kappa, rho in ((0.5, 0.0), (2.0, 0.0), (1.0, 1.5)):
        for it in stack.interspaces:
            r = it.ranked(8, weights=dict(w, cover_radius=kappa, cover_reach=rho))
            t = cost_terms(it, r.candidates, cover_radius=kappa, cover_reach=rho)
            assert t.shape == (len(r.candidates), len(TERMS))
            assert np.allclose(t @ [w[n] for n in TERMS], [c.cost for c in r.candidates], rtol=1e-9, atol=1e-9)


def test_cost_terms_refuse_what_is_not_a_candidate():
    stack = sample_stacks()["ring"]
    it = stack.interspaces[0]
    with pytest.raises(toposlice.ToposliceError):
        cost_terms(it, [[((0,), (7,))]])
    with pytest.raises(toposlice.OutOfRangeError):
        cost_terms(it, [it.ranked(1).best], cover_radius=-1)
    with pytest.raises(toposlice.OutOfRangeError, match="cover_reach"):
        cost_terms(it, [it.ranked(1).best], cover_reach=float("nan"))
    with pytest.raises(toposlice.OutOfRangeError, match="cover_reach"):
        it.ranked(1, weights={"cover_reach": -1.0})
    assert cost_terms(it, []).shape == (0, len(TERMS))


def test_confidence_is_monotone_and_only_for_the_defaults():
    ms = np.linspace(0, 60, 200)
    ps = [confidence_from_margin(m) for m in ms]
    assert all(0.0 < p < 1.0 for p in ps) and all(b >= a - 1e-12 for a, b in zip(ps, ps[1:]))
    assert ps[0] < 0.9 < ps[-1]
    # certainty is for an interspace without a second candidate only: a large finite margin
    # (where the logistic rounds to 1.0) stays below it
    assert confidence_from_margin(math.inf) == 1.0
    assert confidence_from_margin(14.5, CALIBRATION_IN_CONTEXT) < 1.0
    assert confidence_from_margin(1e6) < 1.0
    assert len(CALIBRATION) == 3
    stack = sample_stacks()["ring"]
    it = next(it for it in stack.interspaces if sum(it.census().values()) > 1)
    r = it.ranked(2)
    assert r.margin == pytest.approx(r.candidates[1].cost - r.candidates[0].cost)
    assert r.confidence == pytest.approx(confidence_from_margin(r.margin))
    assert it.ranked(1).margin is None and it.ranked(1).confidence is None
    assert it.ranked(2, weights={"cover": 2.0}).confidence is None
    assert it.ranked(2, objective="paper").confidence is None
    assert it.ranked(2, singularities=it.ranked(1).best.singularities).confidence is None


def test_enumerate_json_has_confidence_and_the_whole_stack_choice(capsys):
    path = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    assert main(["enumerate", str(path), "--structure", "Heart", "--top", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["topology"]["mode"] == "auto" and doc["topology"]["components"] == 1
    for row in doc["interspaces"]:
        c = row["confidence"]
        assert 0.0 < c["probability"] <= 1.0
        assert row["chosen"]["components"] and "rank" in row["chosen"]
        ctx = row["in_context"]  # the candidates by their whole-stack cost: the choice first
        assert ctx["ranks"][0] == row["chosen"]["rank"] or ctx["stack_costs"][0] >= ctx["stack_costs"][1] - 1e-9
        assert ctx["stack_costs"] == sorted(ctx["stack_costs"]) and 0.0 < ctx["probability"] <= 1.0
    assert main(["enumerate", str(path), "--structure", "Heart", "--top", "2", "--json", "--topology", "local"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["topology"]["mode"] == "local" and "chosen" not in doc["interspaces"][0]


def test_info_prints_the_confidence(capsys):
    stack = sample_stacks()["ring"]
    import tempfile, os  # noqa: E401

    with tempfile.TemporaryDirectory() as d:
        p = os.path.join(d, "ring.json")
        stack.save(p)
        assert main(["info", p]) == 0
        out = capsys.readouterr().out
        assert "Confidence" in out and "In context" in out
        assert main(["info", p, "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
    assert all(0.0 < r["confidence"]["probability"] <= 1.0 for r in doc["interspaces"])
    # the automatic choice's confidence in the whole stack, as ranked_in_context gives it
    want = [c.confidence for c in stack.ranked_in_context()]
    assert [r["in_context"]["probability"] for r in doc["interspaces"]] == pytest.approx(want)


def test_reconstruct_cli_takes_local_and_auto(tmp_path, capsys):
    p = tmp_path / "ring.json"
    sample_stacks()["ring"].save(p)
    for mode in ("local", "auto"):
        out = tmp_path / f"{mode}.stl"
        assert main(["reconstruct", str(p), "--topology", mode, "-o", str(out)]) == 0
        assert out.exists()
    assert main(["reconstruct", str(p), "--topology", "nonsense", "-o", str(tmp_path / "x.stl")]) == 2
    assert "local" in capsys.readouterr().err


def test_the_programme_gives_way_to_its_time_limit(monkeypatch):
    """The priced programme stops at its time limit with a TooLargeError; ``best_priced`` then
    keeps the choice it has on shorter lists, reported as not exact (``GROW_SECONDS``)."""
    import toposlice.topology.stack_topology as stt
    from toposlice.errors import TooLargeError

    # a split just below a slice and a merge just above it: a short handle, which the price
    # makes the proof look past each interspace's best
    stack = ContourStack.from_slices([(0.0, [circle(0, 0, 5)]), (2.0, [circle(-2.6, 0, 2.4), circle(2.6, 0, 2.4)]),
                                      (4.0, [circle(0, 0, 5)])])
    sizes = [len(s) for s in stack.slices]
    lists = [[(c.cost, c.components) for c in it.ranked(20).candidates] for it in stack.interspaces]
    prog = stt._Programme(sizes, lists, end_regions(stack))
    cost, path, _ = prog.run(PRICES)
    assert prog.run(PRICES, seconds=60) == (cost, path, prog.run(PRICES)[2])
    with pytest.raises(TooLargeError, match="ran out of time"):
        prog.run(PRICES, seconds=0)
    full = best_priced(stack, start=1)
    monkeypatch.setattr(stt, "GROW_SECONDS", 0.0)
    cut = best_priced(stack, start=1)
    assert full.exact and full.candidates_considered > (1, 1)  # the proof needed longer lists
    assert not cut.exact and cut.candidates_considered == (1, 1)  # which the budget did not allow
    assert cut.topology.choices == tuple(it.ranked(1).best for it in stack.interspaces)


@settings(max_examples=30, deadline=None)
@given(small_stacks(), st.floats(-50, 50), st.floats(0.1, 10))
def test_continuation_scores_are_probabilities_that_ignore_the_frame(stack, shift, scale):
    """Every score lies in [0, 1], the end slices' outer sides have none, and moving or scaling
    the whole stack (the spacing with it) changes nothing."""
    moved = ContourStack.from_slices([(s.z * scale, [(np.asarray(c) + shift) * scale for c in s.contours])
                                      for s in stack.slices])
    its, mits = stack.interspaces, moved.interspaces
    for k, (it, mit) in enumerate(zip(its, mits)):
        lo, up = it.continuation()
        assert lo.shape == (len(it.lower),) and up.shape == (len(it.upper),)
        assert np.all((lo >= 0) & (lo <= 1)) and np.all((up >= 0) & (up <= 1))
        if k == 0:
            assert not lo.any()
        if k == len(its) - 1:
            assert not up.any()
        mlo, mup = mit.continuation()
        assert np.allclose(lo, mlo, atol=1e-6) and np.allclose(up, mup, atol=1e-6)
