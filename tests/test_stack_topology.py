"""Whole-stack topologies: components and genus of the surface, k best."""

import numpy as np
import pytest

from toposlice.evaluation import slice_mesh
from toposlice.topology.stack_topology import surface_summary

from test_groundtruth import implicit_mesh, spheres, torus


def test_surface_summary_simple_cases():
    assert surface_summary([1], []) == (1, 1, 0) or surface_summary([1], [])[0] == 1
    assert surface_summary([1, 1], [[((0,), (0,))]]) == (1, 2, 0)
    # two separate tubes
    assert surface_summary([2, 2], [[((0,), (0,)), ((1,), (1,))]]) == (2, 4, 0)
    # a ring cut upright: 1 - 2 - 1 contours, joined and split again: genus 1
    assert surface_summary([1, 2, 1], [[((0,), (0, 1))], [((0, 1), (0,))]]) == (1, 0, 1)


def truth_summary(ms):
    return surface_summary([len(c) for c in ms.contours], [t.components for t in ms.truths])


def test_true_topologies_of_analytic_shapes():
    v, f = implicit_mesh(torus)
    assert truth_summary(slice_mesh(v, f, axis=0, planes=8)) == (1, 0, 1)
    # cut flat, every slice is a ring (outer contour and hole); SPEC §7 caps the first and the
    # last slice contour by contour, so the stack's surface is two nested spheres, not a torus
    assert truth_summary(slice_mesh(v, f, axis=2, planes=5)) == (2, 4, 0)
    v, f = implicit_mesh(spheres)
    k, chi, g = truth_summary(slice_mesh(v, f, axis=0, planes=12))
    assert (k, g) == (2, 0)


def test_best_topology_of_a_torus_stack():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=0, planes=8)
    best = ms.stack().topologies(3)
    assert len(best) == 3
    assert best[0].cost <= best[1].cost <= best[2].cost
    assert (best[0].components, best[0].genus) == (1, 1)
    truth = [t.components for t in ms.truths]
    assert [frozenset(c.components) for c in best[0].choices] == truth


def torus_stack():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=0, planes=8)
    return ms, ms.stack()


def test_constrained_choice_is_exact_on_a_torus():
    from toposlice.topology.stack_topology import _dp, k_best_topologies

    ms, st = torus_stack()
    free = st.best_topology()
    one = st.best_topology(components=1, genus=1)
    assert (one.topology.components, one.topology.genus) == (1, 1) and one.exact
    assert [frozenset(c.components) for c in one.topology.choices] == [t.components for t in ms.truths]
    assert one.topology.cost >= free.topology.cost - 1e-9
    zero = st.best_topology(genus=0, components=1)
    assert zero.topology.genus == 0 and zero.topology.cost > one.topology.cost
    # brute force over every candidate of every interspace (small here): same optimum
    full = [it.ranked(10**6) for it in st.interspaces]
    sizes = [len(s) for s in st.slices]
    const = sum(len(it.lower) + len(it.upper) for it in st.interspaces) - sizes[0] - sizes[-1]
    for g in (0, 1, 2):
        (cost, _), _ = _dp(sizes, full, const, 1, g)
        assert st.best_topology(components=1, genus=g).topology.cost == pytest.approx(cost)
    assert k_best_topologies(sizes, full, 1)[0].cost == pytest.approx(free.topology.cost)


def test_impossible_constraints_are_clear_errors():
    from toposlice.errors import InfeasibleConstraintError

    _, st = torus_stack()
    with pytest.raises(InfeasibleConstraintError, match="genus 99"):
        st.best_topology(genus=99)
    with pytest.raises(InfeasibleConstraintError, match="components must be >= 1"):
        st.best_topology(components=0)
    with pytest.raises(InfeasibleConstraintError, match="has 12 contours in all"):
        st.best_topology(components=20)
    # within the quick bounds, proved impossible by the programme over every candidate
    with pytest.raises(InfeasibleConstraintError, match="no topology of this stack has 1 component.* and genus 5"):
        st.best_topology(components=1, genus=5)


def test_cli_enumerate_with_constraints(tmp_path, capsys):
    import json

    from toposlice.cli import main

    ms, st = torus_stack()
    p = tmp_path / "torus.json"
    st.save(p)
    assert main(["enumerate", str(p), "--components", "1", "--genus", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["topology"]["genus"] == 1 and doc["topology"]["components"] == 1
    assert len(doc["interspaces"]) == len(ms.truths)
    assert main(["enumerate", str(p), "--genus", "99"]) == 2


def read_off(path):
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    assert lines[0].strip() == "OFF"
    nv, nf = (int(x) for x in lines[1].split()[:2])
    v = np.array([[float(x) for x in ln.split()[:3]] for ln in lines[2:2 + nv]])
    f = np.array([[int(x) for x in ln.split()[1:4]] for ln in lines[2 + nv:2 + nv + nf]])
    return v, f


def test_fertility_genus_4_one_component():
    from conftest import shared_file

    v, f = read_off(shared_file("meshes", "fertility.off"))
    ms = slice_mesh(v, f, axis=0, planes=20)
    st = ms.stack()
    res = st.best_topology(components=1, genus=4)
    assert (res.topology.components, res.topology.genus) == (1, 4) and res.exact
    hits = sum(frozenset(c.components) == t.components for c, t in zip(res.topology.choices, ms.truths))
    assert hits >= len(ms.truths) - 1
    # the per-interspace optimum already has the true genus here (the continuation term); it
    # is then the constrained optimum too
    free = st.best_topology().topology
    assert free.cost <= res.topology.cost + 1e-9
    if (free.components, free.genus) == (1, 4):
        assert abs(free.cost - res.topology.cost) < 1e-9
    # without that term the free optimum has another genus, and the constraint changes the answer
    w = {"continuation": 0.0}
    old = st.best_topology(components=1, genus=4, weights=w)
    assert (old.topology.components, old.topology.genus) == (1, 4) and old.exact
    assert st.best_topology(weights=w).topology.genus != 4


@pytest.mark.parametrize("components,genus", [(1, None), (None, 1), (2, None), (None, 0), (1, 0), (2, 1)])
@pytest.mark.parametrize("start", [1, 3, 20])
def test_constrained_choice_matches_the_programme_over_every_candidate(components, genus, start):
    """The certificate (wildcard relaxation) must make the listed optimum the true one, even
    when the lists start with a single candidate each."""
    from toposlice.errors import InfeasibleConstraintError
    from toposlice.topology.stack_topology import _dp, best_constrained

    _, st = torus_stack()
    full = [it.ranked(10**6) for it in st.interspaces]
    sizes = [len(s) for s in st.slices]
    const = sum(len(it.lower) + len(it.upper) for it in st.interspaces) - sizes[0] - sizes[-1]
    truth, relaxed = _dp(sizes, full, const, components, genus)
    assert relaxed is None  # no wildcards without incomplete lists
    if truth is None:
        with pytest.raises(InfeasibleConstraintError):
            best_constrained(st, components=components, genus=genus, start=start)
        return
    res = best_constrained(st, components=components, genus=genus, start=start)
    assert res.exact and res.topology.cost == pytest.approx(truth[0])
    if components is not None:
        assert res.topology.components == components
    if genus is not None:
        assert res.topology.genus == genus
