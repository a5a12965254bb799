"""The morph parts (joins, vanishing contours, end domes), the signed distance grid, the
Hermite refinement and the region-capped topology count."""

import itertools

import numpy as np
import pytest

from toposlice import ContourStack, _core
from toposlice.errors import OutOfRangeError
from toposlice.geometry.predicates import _pack
from toposlice.mesh.check import check_mesh, mesh_volume
from toposlice.mesh.check import euler_characteristic as _euler
from toposlice.mesh.morph import morph_part
from toposlice.mesh.reconstruct import reconstruct
from toposlice.topology.stack_topology import _dp, end_regions, surface_summary

TH = np.linspace(0, 2 * np.pi, 48, endpoint=False)


def circle(x, y, r, n=48):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[x + r * np.cos(t), y + r * np.sin(t)]


def test_signed_distance_grid_matches_brute_force():
    outer, hole = circle(0, 0, 3, 40), circle(0.5, 0, 1, 17)[::-1]
    xs = np.sort(np.r_[np.linspace(-4, 4, 23), [0.51, 0.52]])
    ys = np.linspace(-4, 4, 19)
    p, o = _pack([outer, hole])
    g = _core.signed_distance_grid(p, o, xs.tolist(), ys.tolist())
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            d = min(np.min(np.linalg.norm(_seg_closest(c, np.array([x, y])) - [x, y], axis=1)) for c in (outer, hole))
            inside = _inside(outer, x, y) != _inside(hole, x, y)
            assert g[i, j] == pytest.approx(d if inside else -d, abs=1e-9)
    with pytest.raises(OutOfRangeError):
        _core.signed_distance_grid(p, o, [1.0, 0.0], [0.0, 1.0])


def _inside(c, x, y):
    a, b = c, np.roll(c, -1, axis=0)
    cross = (a[:, 1] > y) != (b[:, 1] > y)
    xi = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(cross, b[:, 1] - a[:, 1], 1)
    return bool(np.sum(cross & (x < xi)) % 2)


def _seg_closest(c, q):
    a, b = c, np.roll(c, -1, axis=0)
    ab = b - a
    t = np.clip(((q - a) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
    return a + t[:, None] * ab


@pytest.mark.parametrize("lower,upper,loops", [
    ([circle(-1.2, 0, 1), circle(1.2, 0, 1)], [np.c_[2.3 * np.cos(TH), 1.1 * np.sin(TH)]], 3),  # a join
    ([circle(0, 0, 2)], [circle(-1, 0, 0.8), circle(1, 0, 0.8), circle(0, 1.3, 0.5)], 4),  # a split in three
])
def test_morph_join_is_a_sphere_with_one_hole_per_contour(lower, upper, loops):
    v, f, lb, ub = morph_part(lower, upper, 0.0, 1.0)
    assert len(lb) == len(lower) and len(ub) == len(upper)
    assert _euler(f)[0] == 2 - loops
    # each loop lies next to its own contour, on the first or last level
    for lp, c in zip(lb, lower):
        assert np.abs(v[lp, 2]).max() < 0.2 and np.linalg.norm(v[lp, :2].mean(0) - c.mean(0)) < 0.3
    for lp, c in zip(ub, upper):
        assert np.abs(v[lp, 2] - 1).max() < 0.2 and np.linalg.norm(v[lp, :2].mean(0) - c.mean(0)) < 0.3


def test_morph_refuses_what_it_cannot_build():
    # a hole opening to its outer contour: the morph closes the hole instead (two pieces)
    assert morph_part([circle(0, 0, 2), circle(0, 0, 1)[::-1]], [circle(0, 0, 2)], 0.0, 1.0) is None


def test_dome_is_a_disc_of_the_asked_height():
    v, f, lb, ub = morph_part([circle(0, 0, 1)], None, 0.0, 0.5, dome=True)
    assert _euler(f)[0] == 1 and len(lb) == 1 and ub == []
    assert v[:, 2].max() == pytest.approx(0.5, abs=0.05)
    v, f, lb, _ = morph_part([circle(0, 0, 1)], None, 0.0, -0.5, dome=True)  # downward
    assert v[:, 2].min() == pytest.approx(-0.5, abs=0.05)


def test_branch_reconstruction_passes_through_every_input_point():
    raw = [(0.0, [circle(0, 0, 2)]), (2.0, [circle(0, 0, 2)]), (4.0, [circle(-1.5, 0, 1), circle(1.5, 0, 1)]),
           (6.0, [circle(-1.8, 0, 1), circle(1.8, 0, 1)])]
    st = ContourStack.from_slices(raw)
    for joins in ("morph", "bridge"):
        for smoothing in ("interpolating", "none"):
            r = reconstruct(st, joins=joins, smoothing=smoothing)
            rep = check_mesh(r.vertices, r.faces)
            assert rep.ok and (rep.components, rep.genus) == (1, 0) and rep.self_intersections == 0
            pts = np.vstack([np.c_[c, np.full(len(c), z)] for z, cs in raw for c in cs])
            assert np.allclose(r.vertices[: len(pts)], pts)  # the input points come first, unmoved
    with pytest.raises(OutOfRangeError, match="joins"):
        reconstruct(st, joins="glue")


def test_hermite_refinement_bends_toward_the_true_surface():
    # a sphere cut by 8 planes: the refined mesh lies closer to the sphere than the bands
    zs = np.linspace(-0.85, 0.85, 8)
    st = ContourStack.from_slices([(z, [circle(0, 0, np.sqrt(1 - z * z), 64)]) for z in zs])
    err = {}
    for sm in ("none", "interpolating"):
        r = reconstruct(st, smoothing=sm, end_caps="flat")
        tri = r.vertices[r.faces]
        c = tri.mean(axis=1)
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        m = (c[:, 2] > zs[0]) & (c[:, 2] < zs[-1])  # between the slices, not the caps
        err[sm] = (np.abs(np.linalg.norm(c[m], axis=1) - 1) * area[m]).sum() / area[m].sum()
    assert err["interpolating"] < 0.5 * err["none"]


def ring_stack(n):
    return ContourStack.from_slices([(float(k), [circle(0, 0, 3), circle(0, 0, 1.5)[::-1]]) for k in range(n)])


def test_region_caps_count_a_ring_as_a_torus_and_the_programme_agrees():
    st = ring_stack(3)
    regions = end_regions(st)
    assert regions == ([[0, 1]], [[0, 1]]) and end_regions(st, "contours") is None
    sizes = [len(s) for s in st.slices]
    full = [it.ranked(10**6) for it in st.interspaces]
    seen = {}
    for combo in itertools.product(*[r.candidates for r in full]):
        k, _, g = surface_summary(sizes, [c.components for c in combo], regions)
        cost = sum(c.cost for c in combo)
        seen[(k, g)] = min(seen.get((k, g), np.inf), cost)
    const = sum(len(it.lower) + len(it.upper) for it in st.interspaces) - sizes[0] - sizes[-1]
    const += 2 * (sizes[0] + sizes[-1]) - 2 * (len(regions[0]) + len(regions[1]))
    for (k, g), cost in seen.items():
        (best, _), _ = _dp(sizes, full, const, k, g, regions=regions)
        assert best == pytest.approx(cost)
    free = st.best_topology().topology
    assert (free.components, free.genus) == (1, 1)  # the ring, as a torus
    assert st.best_topology(caps="contours").topology.components == 2  # two nested spheres


def test_marching_tetrahedra_gives_closed_manifolds_of_the_right_genus():
    from toposlice.mesh.morph import marching_tetrahedra

    x = np.linspace(-1.5, 1.5, 24)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    sphere = 1 - np.sqrt(X ** 2 + Y ** 2 + Z ** 2)
    torus = 0.35 - np.sqrt((np.sqrt(X ** 2 + Y ** 2) - 0.9) ** 2 + Z ** 2)
    for phi, genus in ((sphere, 0), (torus, 1)):
        v, f = marching_tetrahedra(phi, x, x, x)
        rep = check_mesh(v, f)
        assert rep.ok and rep.genus == genus and rep.components == 1 and rep.self_intersections == 0
        assert (v.sum(axis=0) ** 2).sum() ** 0.5 / len(v) < 1e-6 + 0.05  # centred
    # the fallback extractor builds the same join topology
    v, f, lb, ub = morph_part([circle(-1.2, 0, 1), circle(1.2, 0, 1)], [np.c_[2.3 * np.cos(TH), 1.1 * np.sin(TH)]],
                              0.0, 1.0, extractor="tetrahedra")
    assert _euler(f)[0] == -1 and len(lb) == 2 and len(ub) == 1


def test_marching_cubes_gives_closed_manifolds_with_fewer_faces():
    from toposlice.mesh.morph import marching_cubes, marching_tetrahedra

    x = np.linspace(-1.5, 1.5, 24)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    sphere = 1 - np.sqrt(X ** 2 + Y ** 2 + Z ** 2)
    torus = 0.35 - np.sqrt((np.sqrt(X ** 2 + Y ** 2) - 0.9) ** 2 + Z ** 2)
    for phi, genus, exact in ((sphere, 0, 4 / 3 * np.pi), (torus, 1, 2 * np.pi ** 2 * 0.9 * 0.35 ** 2)):
        v, f = marching_cubes(phi, x, x, x)
        rep = check_mesh(v, f)
        assert rep.ok and rep.genus == genus and rep.components == 1 and rep.self_intersections == 0
        assert mesh_volume(v, f) == pytest.approx(exact, rel=0.04)
        assert len(f) < len(marching_tetrahedra(phi, x, x, x)[1])
    with pytest.raises(OutOfRangeError, match="allowed: 'auto', 'cubes', 'tetrahedra'"):
        morph_part([circle(0, 0, 1)], [circle(0, 0, 1)], 0.0, 1.0, extractor="lewiner")


SAME_WITHOUT = """
import sys, hashlib
if sys.argv[1] == "blocked":
    sys.modules["skimage"] = None  # import skimage fails, as where it is not installed
import numpy as np
import toposlice
from toposlice.demo import sample_stacks
out = []
for name, st in sample_stacks().items():
    r = toposlice.reconstruct(st)
    out.append(hashlib.sha256(np.ascontiguousarray(r.vertices).tobytes() + r.faces.tobytes()).hexdigest())
print(" ".join(out))
"""


def test_the_mesh_does_not_depend_on_scikit_image_being_installed():
    import subprocess
    import sys

    got = [subprocess.run([sys.executable, "-c", SAME_WITHOUT, how], capture_output=True, text=True, check=True).stdout
           for how in ("blocked", "as is")]
    assert got[0].split() and got[0] == got[1]


def test_core_marching_tetrahedra_equals_the_numpy_reference():
    from oracle import marching_tetrahedra_reference

    from toposlice.mesh.morph import marching_tetrahedra

    rng = np.random.default_rng(7)
    for _ in range(20):
        nx, ny, nz = rng.integers(2, 10, 3)
        xs, ys = np.cumsum(rng.uniform(0.2, 2.0, nx)), np.cumsum(rng.uniform(0.2, 2.0, ny))
        zs = np.sort(rng.uniform(0, 1, nz)) + np.arange(nz)
        phi = rng.normal(size=(nx, ny, nz))
        phi[rng.random(phi.shape) < 0.05] = 0.0  # values on the set are moved outside
        v1, f1 = marching_tetrahedra_reference(phi, xs, ys, zs)
        v2, f2 = marching_tetrahedra(phi, xs, ys, zs)
        np.testing.assert_array_equal(v1, v2)
        np.testing.assert_array_equal(f1, f2)


def test_the_cubic_morph_follows_a_branching_tube_closer_than_the_straight_one():
    # a Y-shaped tube cut coarsely: at the junction interspace, the morph bent by the
    # neighbouring slices (Catmull-Rom slopes) lies closer to the true surface
    from scipy.spatial import cKDTree

    from test_groundtruth import implicit_mesh, y_tube
    from toposlice.evaluation import slice_mesh
    from toposlice.mesh.parts import _neighbours

    v, f = implicit_mesh(y_tube)
    ms = slice_mesh(v, f, axis=2, planes=9)
    st = ms.stack()
    r = reconstruct(st)
    assert r.report.ok and (r.report.components, r.report.genus) == (1, 0)
    rng = np.random.default_rng(0)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    k = rng.choice(len(f), 400_000, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(len(k)))[:, None], rng.random(len(k))[:, None]
    true_pts = cKDTree((1 - r1) * a[k] + r1 * (1 - r2) * b[k] + r1 * r2 * c[k])  # dense samples of the true surface
    i = next(k for k, c in enumerate(r.choices) if any(len(lo) + len(up) > 2 for lo, up in c.components))
    it, cand = st.interspaces[i], r.choices[i]
    lo, up = next((list(a), list(b)) for a, b in cand.components if len(a) + len(b) > 2)
    args = ([it.lower.contours[j] for j in lo], [it.upper.contours[j] for j in up], it.lower.z, it.upper.z)
    nb = _neighbours(st, r.choices, i, lo, up)
    assert nb is not None
    straight, bent = morph_part(*args), morph_part(*args, neighbours=nb)
    assert straight is not None and bent is not None
    d_straight = true_pts.query(straight[0])[0].mean()
    d_bent = true_pts.query(bent[0])[0].mean()
    assert d_bent < 0.9 * d_straight, (d_bent, d_straight)


def _star(rng, cx, cy, r, n, thin=1.0):
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    rr = r * rng.uniform(0.7, 1.0, n)
    return np.c_[cx + rr * np.cos(t), cy + thin * rr * np.sin(t)]


def _morph_cases():
    """Domes, joins and splits with the straight and the Hermite blend: star-shaped contours of
    many sizes, thin ones (their own finer grid lines), holes, downward domes."""
    rng = np.random.default_rng(11)
    for k in range(24):
        n = int(rng.integers(8, 140))
        thin = 0.04 if k % 5 == 0 else 1.0
        a = _star(rng, 0, 0, 3, n, thin)
        if k % 3 == 0:  # a dome, up or down, over one contour or a contour with a hole
            lower = [a] if k % 2 else [a, circle(0, 0, 0.6 * thin, 11)[::-1]]
            yield dict(lower=lower, upper=None, z0=0.0, z1=(1.5 if k % 2 else -2.0), dome=True)
        else:
            b = [_star(rng, -1.5, 0, 1.2, int(rng.integers(6, 60))), _star(rng, 1.6, 0.2, 1.1, int(rng.integers(6, 60)))]
            nb = None
            if k % 3 == 2:
                nb = ([_star(rng, 0.1, 0, 3.2, 50)], 1.3, [b[0] * 0.9, b[1] * 0.9] if k % 2 else [], 0.8)
            lower, upper = ([a], b) if k % 2 else (b, [a])
            yield dict(lower=lower, upper=upper, z0=0.0, z1=float(rng.uniform(0.5, 3.0)), neighbours=nb)


def _assert_same_part(got, want):
    """Two parts (vertices, faces, lower loops, upper loops) equal bit for bit."""
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert [list(x) for x in got[2]] == [list(x) for x in want[2]]
    assert [list(x) for x in got[3]] == [list(x) for x in want[3]]


def test_core_morph_equals_the_numpy_reference_bit_for_bit():
    from oracle import morph_part_reference, onto_contours_reference

    from toposlice.mesh.morph import core_part, onto_contours

    built = 0
    for case in _morph_cases():
        for extractor in ("auto", "tetrahedra"):
            want = morph_part_reference(case["lower"], case["upper"], case["z0"], case["z1"], dome=case.get("dome", False),
                                        neighbours=case.get("neighbours"), extractor=extractor)
            got = morph_part(case["lower"], case["upper"], case["z0"], case["z1"], dome=case.get("dome", False),
                             neighbours=case.get("neighbours"), extractor=extractor)
            assert (want is None) == (got is None)
            if want is None:
                continue
            built += 1
            _assert_same_part(got, want)
            # the loops moved onto their contours: the core's move is the reference's
            loops = [(lp, c) for lps, cs in ((got[2], case["lower"]), (got[3], case["upper"] or [])) for lp, c in zip(lps, cs)]
            np.testing.assert_array_equal(onto_contours(got[0], got[1], loops), onto_contours_reference(got[0], got[1], loops))
            # and in the same call, faces turned over for a void
            both = core_part(case["lower"], case["upper"], case["z0"], case["z1"], dome=case.get("dome", False),
                             neighbours=case.get("neighbours"), extractor=extractor, void=True, onto=True)
            np.testing.assert_array_equal(both[0], onto_contours_reference(want[0], want[1], loops))
            np.testing.assert_array_equal(both[1], want[1][:, ::-1])
    assert built >= 30


def test_core_morph_rejects_bad_arguments_with_typed_errors():
    from toposlice.errors import ArgumentError

    c = circle(0, 0, 1)
    with pytest.raises(OutOfRangeError, match="extractor"):
        morph_part([c], None, 0.0, 1.0, dome=True, extractor="marching")
    with pytest.raises(OutOfRangeError, match="finite"):
        morph_part([c], None, 1.0, float("inf"), dome=True)
    assert morph_part([c], None, 1.0, 1.0, dome=True) is None  # no height to build in
    with pytest.raises(OutOfRangeError, match="blend"):
        _core.morph_part(c, [0, len(c)], [1.0], c, [0, len(c)], [1.0], 0.0, 1.0, blend="cubic")
    with pytest.raises(OutOfRangeError, match="signed area"):
        _core.morph_part(c, [0, len(c)], [], c, [0, len(c)], [1.0], 0.0, 1.0, blend="linear")
    with pytest.raises(OutOfRangeError, match="offsets"):
        _core.morph_part(c, [0, 5], [1.0], c, [0, len(c)], [1.0], 0.0, 1.0, blend="linear")
    with pytest.raises(ArgumentError, match="loop"):
        _core.onto_contours(np.zeros((3, 3)), np.array([[0, 1, 2]]), [[0, 7]], [c])
    # a contour that is not finite, or too thin to have a region, gives no part (no panic)
    assert morph_part([np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]])], None, 0.0, 1.0, dome=True) is None
    assert morph_part([np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])], None, 0.0, 1.0, dome=True) is None


def _variant_cases():
    """The variants the core does not blend itself: contours shifted against each other
    (``align``), branches far apart (``align="parts"``), and a hole or an island that opens
    onto its parent (``openings``)."""
    rng = np.random.default_rng(5)
    for k in range(10):
        a = _star(rng, 0, 0, 2.5, int(rng.integers(12, 90)))
        shifted = _star(rng, 1.5 + 0.2 * k, 0.4, 2.2, int(rng.integers(12, 90)))
        yield dict(lower=[a], upper=[shifted], align=True)
        sep = 2.0 + 0.2 * k
        b = [_star(rng, -sep, 0, 1.0, int(rng.integers(8, 40))), _star(rng, sep, 0.3, 1.1, int(rng.integers(8, 40)))]
        wide = _star(rng, 0, 0, 1.0, int(rng.integers(20, 60))) * [1.5 * sep, 0.8]
        yield dict(lower=b, upper=[wide], align="parts")
        hole = circle(0.3 * (k % 3), 0, 0.8, 13)[::-1]
        yield dict(lower=[circle(0, 0, 3, 40), hole], upper=[circle(0.2, 0, 3, 44)],
                   openings=[("lower", 1, 0, 0.3 + 0.05 * k, True)])


def test_core_extraction_of_the_variants_equals_numpy_extract_bit_for_bit():
    from oracle import numpy_extract

    from toposlice.mesh import morph as mm

    built = 0
    for case in _variant_cases():
        for z1 in (1.7, -1.2):
            for extractor in ("auto", "tetrahedra"):
                kw = dict(align=case.get("align", False), openings=case.get("openings", ()), neighbours=None,
                          resolution=mm.RESOLUTION, max_levels=mm.MAX_LEVELS, max_nodes=mm.MAX_NODES)
                lv = mm.variant_levels(case["lower"], case["upper"], 0.0, z1, **kw)
                got = mm._moved_or_opened(case["lower"], case["upper"], 0.0, z1, extractor=extractor, **kw)
                if lv is None:
                    assert got is None
                    continue
                levels, ts, xs, ys, step, lower, upper = lv
                want = numpy_extract(levels, ts, xs, ys, step, lower + upper, lower, upper, 0.0, z1, extractor, False)
                assert (want is None) == (got is None)
                if want is None:
                    continue
                built += 1
                _assert_same_part(got, want)
                # placed for stitching in the same call: turned over for a void, moved onto the contours
                placed = mm.placed_part(case["lower"], case["upper"], 0.0, z1, void=True, extractor=extractor,
                                        align=case.get("align", False), openings=case.get("openings", ()))
                loops = [(lp, c) for lps, cs in ((want[2], lower), (want[3], upper)) for lp, c in zip(lps, cs)]
                f = want[1][:, ::-1]
                np.testing.assert_array_equal(placed[1], f)
                np.testing.assert_array_equal(placed[0], mm.onto_contours(want[0], f, loops))
    assert built >= 90
    with pytest.raises(OutOfRangeError, match="extractor"):
        _core.extract_part(np.zeros((2, 2, 3)), [0.0, 1.0], [0.0, 1.0], [0.0, 0.5, 1.0], 1e-9, np.zeros((3, 2)), [0, 3], [1.0],
                           np.zeros((3, 2)), [0, 3], [1.0], 0.0, 1.0, extractor="marching")
    from toposlice.errors import ArgumentError

    with pytest.raises(ArgumentError, match="shape"):
        _core.extract_part(np.zeros((2, 2, 2)), [0.0, 1.0], [0.0, 1.0], [0.0, 0.5, 1.0], 1e-9, np.zeros((3, 2)), [0, 3], [1.0],
                           np.zeros((3, 2)), [0, 3], [1.0], 0.0, 1.0)
