"""Mesh checks on the shared meshes and on broken ones."""

import numpy as np
import pytest

from toposlice.mesh import check_mesh, mesh_area, mesh_volume
from test_groundtruth import implicit_mesh, spheres, torus
from test_stack_topology import read_off


def test_shared_meshes_genus():
    from conftest import shared_file

    for name, g in (("fertility.off", 4), ("3holes.off", 3)):
        v, f = read_off(shared_file("meshes", name))
        r = check_mesh(v, f)
        assert r.ok and r.components == 1 and r.genus == g, (name, r)


def test_marching_cubes_shapes():
    v, f = implicit_mesh(torus)
    r = check_mesh(v, f)
    assert r.closed and r.components == 1 and r.genus == 1
    v, f = implicit_mesh(spheres)
    r = check_mesh(v, f)
    assert r.components == 2 and r.genus == 0
    vol = abs(mesh_volume(v, f))
    assert vol == pytest.approx(4 / 3 * np.pi * (0.5**3 + 0.6**3), rel=0.03)
    assert mesh_area(v, f) == pytest.approx(4 * np.pi * (0.5**2 + 0.6**2), rel=0.03)


def test_broken_meshes_are_reported():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert check_mesh(v, f).ok and mesh_volume(v, f) == pytest.approx(1 / 6)
    open_ = check_mesh(v, f[:3])
    assert not open_.closed and open_.boundary_edges == 3 and open_.genus is None
    flipped = f.copy()
    flipped[0] = flipped[0][::-1]
    assert not check_mesh(v, flipped).oriented
    # two tetrahedra sharing one vertex: closed and oriented but not vertex-manifold
    v2 = np.vstack([v, [[-1, 0, 0], [0, -1, 0], [0, 0, -1]]])
    f2 = np.vstack([f, np.array([[0, 5, 4], [0, 4, 6], [4, 5, 6], [0, 6, 5]])])
    r = check_mesh(v2, f2)
    assert r.closed and not r.vertex_manifold and not r.ok
    with pytest.raises(ValueError):
        check_mesh(v, [[0, 1, 9]])


def test_self_intersections_limited_to_active_faces_are_the_full_ones_that_touch_them():
    from toposlice.mesh.check import self_intersections

    rng = np.random.default_rng(3)
    # a soup of random triangles in a box: many crossings
    v = rng.random((600, 3))
    f = rng.integers(0, 600, size=(400, 3))
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    full = set(self_intersections(v, f, limit=10**6))
    assert full  # the soup crosses itself
    for frac in (0.0, 0.05, 0.3, 1.0):
        act = rng.random(len(f)) < frac
        sub = set(self_intersections(v, f, limit=10**6, active=act))
        assert sub == {p for p in full if act[p[0]] or act[p[1]]}


def test_tolerances_are_one_object_mirrored_by_the_core():
    from toposlice import _core
    from toposlice.geometry.predicates import MIN_TOL, REL_TOL, TOLERANCES, TOUCH_SEPARATION

    for name, value in _core.TOLERANCES.items():
        assert getattr(TOLERANCES, name) == value, name
    assert (REL_TOL, MIN_TOL, TOUCH_SEPARATION) == (TOLERANCES.rel, TOLERANCES.min_abs, TOLERANCES.touch_separation)


def _written_degenerate_reference(vertices, faces, active=None):
    """The numpy version the core's ``written_degenerate`` replaced."""
    f = np.asarray(faces, dtype=np.int64)
    idx = np.arange(len(f)) if active is None else np.flatnonzero(active)
    if len(idx) == 0:
        return idx
    q = np.asarray(vertices, dtype=np.float64)[f[idx]].astype(np.float32).astype(np.float64)
    same = (q[:, 0] == q[:, 1]).all(1) | (q[:, 1] == q[:, 2]).all(1) | (q[:, 0] == q[:, 2]).all(1)
    flat = (np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]) == 0).all(1)
    return idx[same | flat]


def test_written_degenerate_equals_the_numpy_reference():
    from toposlice.mesh.check import written_degenerate

    rng = np.random.default_rng(5)
    for trial in range(30):
        n = int(rng.integers(6, 40))
        v = rng.normal(size=(n, 3)) * 100
        # corners that float32 merges, corners in line, a repeated corner
        v[1] = v[0] + 1e-6
        v[2] = 0.5 * (v[3] + v[4])
        f = rng.integers(0, n, size=(int(rng.integers(1, 60)), 3))
        f[0] = [0, 1, 5]
        f[-1] = [2, 3, 4]
        active = rng.random(len(f)) < 0.6 if trial % 2 else None
        got = written_degenerate(v, f, active=active)
        assert got.tolist() == _written_degenerate_reference(v, f, active).tolist()
    assert written_degenerate(np.zeros((0, 3)), np.zeros((0, 3), np.int64)).tolist() == []


# the numpy versions the core's boundary_loops and euler_characteristic replaced
def _boundary_loops_reference(faces: np.ndarray) -> list[list[int]] | None:
    """Boundary loops of an oriented mesh with boundary, each in the faces' edge direction."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    n = np.int64(faces.max()) + 1
    fwd = e[:, 0] * n + e[:, 1]
    rev = e[:, 1] * n + e[:, 0]
    srt = np.sort(fwd)
    pos = np.searchsorted(srt, rev)
    has_twin = (pos < len(srt)) & (srt[np.minimum(pos, len(srt) - 1)] == rev)
    bnd = e[~has_twin]
    if len(bnd) == 0:
        return []
    if len(np.unique(bnd[:, 0])) != len(bnd):
        return None  # a vertex on the boundary twice: not a simple boundary
    nxt = dict(zip(bnd[:, 0].tolist(), bnd[:, 1].tolist()))
    loops, seen = [], set()
    for s in nxt:
        if s in seen:
            continue
        loop, v = [], s
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt.get(v)
            if v is None:
                return None
        if v != s:
            return None
        loops.append(loop)
    return loops


def _euler_reference(faces: np.ndarray) -> tuple[int, int]:
    """``(V - E + F, V)`` over the vertices the faces use."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    ne = len(np.unique(e[:, 0].astype(np.int64) * (faces.max() + 1) + e[:, 1]))
    nv = len(np.unique(faces))
    return nv - ne + len(faces), nv


def test_boundary_loops_and_euler_equal_the_numpy_references():
    from toposlice.mesh.check import boundary_loops, euler_characteristic
    from toposlice.mesh.morph import marching_cubes

    rng = np.random.default_rng(11)
    x = np.linspace(-1.5, 1.5, 18)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    cases = []
    for trial in range(12):
        phi = 1 - np.sqrt((X - rng.normal() * 0.2) ** 2 + Y ** 2 + Z ** 2) + 0.3 * rng.normal(size=X.shape)
        v, f = marching_cubes(phi, x, x, x)
        if len(f) == 0:
            continue
        cases.append(f)
        cases.append(f[rng.random(len(f)) < 0.9])  # holes cut in: open boundaries, some not simple
    cases.append(np.array([[0, 1, 2], [0, 2, 3]]))
    assert any(_boundary_loops_reference(f) is None for f in cases if len(f))
    assert any(_boundary_loops_reference(f) for f in cases if len(f))
    for f in cases:
        if len(f) == 0:
            continue
        assert boundary_loops(f) == _boundary_loops_reference(f)
        assert tuple(euler_characteristic(f)) == tuple(int(x) for x in _euler_reference(f))


def test_cavities_are_the_components_that_face_inward():
    v, f = implicit_mesh(spheres)
    assert check_mesh(v, f).cavities == 0
    # a ball with a hollow inside: the inner sphere's faces turned inward
    inner = 0.5 * v + 0.05
    vv = np.vstack([3 * v, inner])
    ff = np.vstack([f, f[:, ::-1] + len(v)])
    r = check_mesh(vv, ff)
    assert r.ok and (r.components, r.cavities, r.pieces) == (4, 2, 2)
    assert check_mesh(v, f[:, ::-1]).cavities == 2  # inside out
    assert check_mesh(v, f[:-1]).cavities == 0  # open: not counted


def test_a_hollow_ball_from_slices_has_one_cavity():
    import toposlice
    from toposlice.stack import ContourStack

    def circle(r, n=48):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.c_[r * np.cos(t), r * np.sin(t)]

    zs = np.arange(-9.0, 10.0, 1.5)
    slices = []
    for z in zs:
        r = np.sqrt(max(100 - z * z, 0.0))
        if r < 1:
            continue
        cs = [circle(r)]
        ri = np.sqrt(max(25 - z * z, 0.0))
        if ri > 1.5:
            cs.append(circle(ri))
        slices.append((float(z), cs))
    r = toposlice.reconstruct(ContourStack.from_slices(slices))
    rep = r.report
    assert rep.ok and rep.genus == 0
    assert (rep.components, rep.cavities, rep.pieces) == (2, 1, 1), rep
    assert r.volume == pytest.approx(4 / 3 * np.pi * (1000 - 125), rel=0.05)


def test_block_checks_equal_the_checks_one_by_one():
    """``_core.block_checks`` (the checks of a block in ``_finish``) gives what the separate
    calls give: the used ids and faces, whether two used vertices share a float32 position,
    and else the written crossings and degenerate faces; on random soups (crossing faces,
    flat ones, a built vertex on another's position, unused points) and a closed mesh."""
    from toposlice import _core
    from toposlice.mesh.check import coincident_vertices, used_ids, written_crossings, written_degenerate

    v0, f0 = implicit_mesh(torus)
    cases = [(np.asarray(v0, dtype=np.float64), np.zeros((0, 3)), np.asarray(f0, dtype=np.int64))]
    for seed in range(16):
        r = np.random.default_rng(seed)
        base = r.normal(size=(int(r.integers(20, 80)), 3))
        own = r.normal(size=(int(r.integers(1, 30)), 3))
        n = len(base) + len(own)
        faces = r.integers(0, n, size=(int(r.integers(5, 60)), 3))
        faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
        faces = np.vstack([faces, [[0, 1, len(base)]]])  # (the first built vertex is used)
        if seed % 3 == 0:  # the first built vertex on a base point's float32 position
            own[0] = base[0] + 1e-12
        elif seed % 3 == 1:  # a flat face: the first built vertex halfway between two points
            base[0], base[1], own[0] = (0.0, 0.0, 0.0), (2.0, 2.0, 2.0), (1.0, 1.0, 1.0)
        cases.append((base, own, faces))
    seen = {"coincident": 0, "pairs": 0, "flat": 0}
    for base, own, faces in cases:
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        ids, fc, vc, coincident, pairs, flat = _core.block_checks(np.ascontiguousarray(base), np.ascontiguousarray(own), faces,
                                                                  100000)
        want_ids, want_fc = used_ids(faces, len(base) + len(own))
        assert np.array_equal(ids, want_ids) and np.array_equal(fc, want_fc)
        assert np.array_equal(vc, np.vstack([base, own])[want_ids])
        assert coincident == bool(coincident_vertices(vc))
        if coincident:
            seen["coincident"] += 1
            assert pairs == [] and len(flat) == 0
            continue
        assert [tuple(p) for p in pairs] == [tuple(p) for p in written_crossings(vc, fc, limit=100000)]
        assert np.array_equal(flat, written_degenerate(vc, fc))
        seen["pairs"] += bool(pairs)
        seen["flat"] += bool(len(flat))
    assert all(seen.values()), seen
