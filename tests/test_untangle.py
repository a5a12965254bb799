"""Crossing-free reconstructions (issue 5): the repair's alternatives, the untangling by edge
flips and vertex moves, the e1_pc corridors of the morph, and the core helpers they use."""

import numpy as np
import pytest

import toposlice
from conftest import shared_file
from toposlice import _core
from toposlice.geometry.predicates import inside_region, nearest_on_polygon
from toposlice.mesh.check import check_mesh, graph_labels, self_intersections
from toposlice.mesh.morph import morph_part
from toposlice.mesh.reconstruct import reconstruct
from toposlice.stack import ContourStack
from toposlice.topology.candidates import _wrap


def diamond(cx, cy, r):
    return np.array([[cx - r, cy], [cx, cy - r], [cx + r, cy], [cx, cy + r]], dtype=float)


def circle(cx, cy, r, n=48):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[cx + r * np.cos(t), cy + r * np.sin(t)]


def test_nearest_on_polygon_matches_brute_force():
    rng = np.random.default_rng(3)
    poly = circle(0, 0, 5, 17) + rng.normal(0, 0.3, (17, 2))
    pts = rng.uniform(-8, 8, (200, 2))
    q, d = nearest_on_polygon(pts, poly)
    # brute force: dense samples of every edge
    a, b = poly, np.roll(poly, -1, axis=0)
    s = np.linspace(0, 1, 2001)
    dense = (a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
    ref = np.sqrt(((pts[:, None, :] - dense[None]) ** 2).sum(-1)).min(1)
    assert np.allclose(d, ref, atol=5e-3)
    assert np.allclose(np.linalg.norm(q - pts, axis=1), d)


def test_inside_region_is_even_odd():
    outer, hole = circle(0, 0, 4), circle(1, 0, 1)
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [3.9, 0.0], [4.5, 0.0], [-3.0, 0.0]])
    assert inside_region(pts, [outer, hole]).tolist() == [True, False, True, False, True]


def test_graph_labels_match_a_breadth_first_search():
    rng = np.random.default_rng(0)
    n = 60
    a, b = rng.integers(0, n, 40), rng.integers(0, n, 40)
    lab = graph_labels(n, a, b)
    adj = {i: set() for i in range(n)}
    for x, y in zip(a.tolist(), b.tolist()):
        adj[x].add(y)
        adj[y].add(x)
    for start in range(n):
        seen, todo = {start}, [start]
        while todo:
            for y in adj[todo.pop()]:
                if y not in seen:
                    seen.add(y)
                    todo.append(y)
        assert lab[start] == min(seen)
    with pytest.raises(toposlice.ToposliceError, match="out of range"):
        graph_labels(3, [0], [5])


def _closed_tube(lower, upper, z0, z1):
    """The minimal-area band between two contours, closed by fans to their centroids."""
    v = np.vstack([np.c_[lower, np.full(len(lower), z0)], np.c_[upper, np.full(len(upper), z1)]])
    _, band = _core.tile3(v[:len(lower)], v[len(lower):])
    f = [np.asarray(band)]
    for ids, c, z, up in ((np.arange(len(lower)), lower.mean(0), z0, False),
                          (len(lower) + np.arange(len(upper)), upper.mean(0), z1, True)):
        k = len(v)
        v = np.vstack([v, [[c[0], c[1], z]]])
        nxt = np.roll(ids, -1)
        f.append(np.c_[ids, nxt, np.full(len(ids), k)] if up else np.c_[nxt, ids, np.full(len(ids), k)])
    return v, np.vstack(f).astype(np.int64), len(lower) + len(upper)


def test_flips_untangle_a_slanted_tube_of_small_contours():
    # a 2 mm diamond and a 0.26 mm one 4 mm aside, 3 mm apart (Lt Lung, a vessel): the
    # minimal-area band folds; flips and moves of the two cap centres take it apart
    lower = np.array([[87.55, -280.69], [86.47, -279.62], [85.03, -280.69], [86.47, -281.76]])[::-1]
    upper = np.array([[82.35, -278.54], [82.18, -278.5], [82.09, -278.54], [82.18, -278.58]])[::-1]
    v, f, n_fixed = _closed_tube(lower, upper, -101.44, -98.44)
    before = check_mesh(v, f)
    assert before.ok and before.genus == 0
    n_before = len(self_intersections(v, f))
    edges = np.vstack([np.c_[np.arange(4), np.roll(np.arange(4), -1)], 4 + np.c_[np.arange(4), np.roll(np.arange(4), -1)]])
    movable = np.arange(len(v)) >= n_fixed
    v2, f2, left = _core.untangle_by_flips(v, f, edges, movable, 32)
    assert left == len(self_intersections(v2, f2, limit=10**6)) <= n_before
    after = check_mesh(v2, f2)
    assert after.ok and after.genus == 0 and after.components == 1
    assert np.array_equal(v2[:n_fixed], v[:n_fixed])  # the contour points never move
    und = {tuple(sorted(e)) for t in f2.tolist() for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert all(tuple(sorted(e)) in und for e in edges.tolist())  # the contour edges stay


def test_slanted_vessel_reconstructs_without_crossings():
    big, small = diamond(86.47, -280.69, 1.07), diamond(82.22, -278.54, 0.13)
    st = ContourStack.from_slices([(-101.44, [big]), (-98.44, [small]), (-95.44, [diamond(84.33, -274.24, 1.07)])])
    for joins in ("morph", "bridge"):
        r = reconstruct(st, joins=joins)
        assert r.report.ok and r.report.genus == 0
        assert r.report.self_intersections == 0, joins
        used = np.zeros(len(r.vertices), dtype=bool)
        used[r.faces.ravel()] = True
        assert used.all()  # no vertex left behind by a rebuilt part


def test_a_hole_opening_to_its_outer_contour_is_built_by_a_corridor():
    # lower: a disc; upper: the disc with a small hole near its rim. The hole joining its outer
    # contour (e1_pc) is a pair of pants, which the plain morph closes as a pit instead
    lower, outer, hole = circle(0, 0, 10), circle(0, 0, 10), circle(6.5, 0, 1.5, 24)
    openings = [("upper", 1, 0, 0.75, True)]
    res = morph_part([lower], [outer, hole[::-1]], 0.0, 4.0, openings=openings)
    assert res is not None
    v, f, lb, ub = res
    assert len(lb) == 1 and len(ub) == 2
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    chi = len(np.unique(f)) - len(np.unique(e, axis=0)) + len(f)
    assert chi == -1  # a sphere with three holes
    # the whole reconstruction with that candidate: the hole runs from the top cap (a dome over
    # the ring region) down into the side, a handle: one closed surface of genus 1
    st = ContourStack.from_slices([(0.0, [lower]), (4.0, [outer, hole])])
    it = st.interspaces[0]
    cand = _wrap(None, _core.candidate_from_components(it.lower_tree, it.upper_tree, [([0], [0, 1])])[2:])
    assert any(p.kind == "e1_pc" for p in cand.singular_points)
    r = reconstruct(st, [cand])
    assert r.report.ok and (r.report.components, r.report.genus) == (1, 1)
    assert r.report.self_intersections == 0


@pytest.mark.parametrize("mesh, axis, planes", [("fertility.off", 0, 10), ("3holes.off", 2, 20), ("3holes.off", 2, 30)])
def test_cuts_that_crossed_before_the_untangling_now_do_not(mesh, axis, planes):
    from test_stack_topology import read_off
    from toposlice.evaluation import slice_mesh

    v, f = read_off(shared_file("meshes", mesh))
    ms = slice_mesh(v, f, axis=axis, planes=planes)
    st = ms.stack()
    choices = [_wrap(None, _core.candidate_from_components(it.lower_tree, it.upper_tree,
                                                          [(list(a), list(b)) for a, b in t.components])[2:])
               for it, t in zip(st.interspaces, ms.truths)]
    r = reconstruct(st, choices)
    truth = check_mesh(v, f)
    assert r.report.ok and (r.report.components, r.report.genus) == (truth.components, truth.genus)
    assert r.report.self_intersections == 0


def test_lt_lung_has_no_crossing_faces():
    st = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Lt Lung")
    r = reconstruct(st)
    assert r.report.ok
    assert r.report.self_intersections == 0
    assert len(self_intersections(r.vertices, r.faces, limit=10)) == 0


def _inside_region_numpy(pts, contours):
    """The even-odd test by numpy broadcasting (what the core's inside_region computes,
    operation for operation)."""
    q = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    odd = np.zeros(len(q), dtype=bool)
    for c in contours:
        a = np.asarray(c, dtype=np.float64)
        b = np.roll(a, -1, axis=0)
        x, y = q[:, 0:1], q[:, 1:2]
        straddle = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (b[None, :, 1] - a[None, :, 1])
        odd ^= (straddle & (x < xc)).sum(axis=1) % 2 == 1
    return odd


def test_inside_region_equals_the_numpy_even_odd_test():
    # jagged polygons, points on vertices' heights and on edges, a grid of points; and no contour
    rng = np.random.default_rng(7)
    for trial in range(30):
        polys = []
        for _ in range(1 + trial % 3):
            n = int(rng.integers(3, 40))
            t = np.sort(rng.uniform(0, 2 * np.pi, n))
            r = rng.uniform(0.5, 3.0, n)
            polys.append(np.c_[rng.uniform(-2, 2) + r * np.cos(t), rng.uniform(-2, 2) + r * np.sin(t)].round(1))
        pts = np.r_[rng.uniform(-6, 6, (200, 2)).round(1), np.vstack(polys)]
        assert np.array_equal(inside_region(pts, polys), _inside_region_numpy(pts, polys)), trial
    assert inside_region(np.zeros((3, 2)), []).tolist() == [False] * 3
