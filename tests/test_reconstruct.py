"""Reconstruction (issue 5, first version): closed manifold surfaces, volumes, genus."""

import numpy as np
import pytest

import toposlice
from conftest import shared_file
from toposlice.errors import OutOfRangeError
from toposlice.evaluation import slice_mesh
from toposlice.mesh.reconstruct import reconstruct
from toposlice.stack import ContourStack
from test_groundtruth import implicit_mesh, spheres, torus, y_tube


def sphere_stack(planes=20, points=64):
    zs = np.linspace(-0.95, 0.95, planes)
    t = np.linspace(0, 2 * np.pi, points, endpoint=False)
    return ContourStack.from_slices([(z, [np.sqrt(1 - z * z) * np.c_[np.cos(t), np.sin(t)]]) for z in zs])


def test_sphere_volume_and_area_within_2_percent():
    r = reconstruct(sphere_stack())
    assert r.report.ok and r.report.components == 1 and r.report.genus == 0
    assert r.volume == pytest.approx(4 / 3 * np.pi, rel=0.02)
    assert r.area == pytest.approx(4 * np.pi, rel=0.02)


@pytest.mark.parametrize("shape, axis, planes, components, genus", [
    (torus, 0, 8, 1, 1), (y_tube, 2, 10, 1, 0), (spheres, 0, 12, 2, 0),
])
def test_analytic_shapes_with_the_true_topology(shape, axis, planes, components, genus):
    v, f = implicit_mesh(shape)
    ms = slice_mesh(v, f, axis=axis, planes=planes)
    st = ms.stack()
    r = reconstruct(st, components=components, genus=genus)
    assert r.report.ok, r.report
    assert (r.report.components, r.report.genus) == (components, genus)


def test_heart_is_closed_and_close_to_the_planning_volume():
    st = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    r = reconstruct(st)
    assert r.report.ok and r.report.components == 1
    assert r.volume / 1000 == pytest.approx(437.46, rel=0.03)


def test_open_ends_and_options():
    r = reconstruct(sphere_stack(), end_caps="none", smoothing="none")
    assert not r.report.closed and r.report.boundary_edges == 2 * 64
    with pytest.raises(OutOfRangeError, match="allowed: 'smooth', 'flat', 'none'"):
        reconstruct(sphere_stack(), end_caps="dome")


def test_lt_lung_closed_manifold_and_volume():
    st = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Lt Lung")
    r = reconstruct(st)
    assert r.report.ok  # closed, oriented, vertex-manifold, with every join bridged
    assert r.volume / 1000 == pytest.approx(2008.95, rel=0.03)


def test_fertility_with_its_true_genus():
    from test_stack_topology import read_off

    v, f = read_off(shared_file("meshes", "fertility.off"))
    ms = slice_mesh(v, f, axis=0, planes=30)
    r = reconstruct(ms.stack(), components=1, genus=4)
    assert r.report.ok and (r.report.components, r.report.genus) == (1, 4)
    from toposlice.mesh import mesh_volume

    assert r.volume == pytest.approx(mesh_volume(v, f), rel=0.03)


def test_mesh_files_read_back(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    from toposlice.io.mesh_files import write_mesh

    r = reconstruct(sphere_stack(), smoothing="none")
    for ext in (".stl", ".obj", ".ply"):
        p = tmp_path / f"s{ext}"
        write_mesh(p, r.vertices, r.faces)
        m = trimesh.load(p, force="mesh", process=ext == ".stl")
        assert m.is_watertight and abs(m.volume - r.volume) < 1e-4 * abs(r.volume)


def test_topology_file_round_trip_and_errors(tmp_path):
    from toposlice.errors import FormatError
    from toposlice.topology.topology_file import load_topology, save_topology
    from toposlice.demo import sample_stacks

    st = sample_stacks()["branch"]
    r = reconstruct(st)
    p = tmp_path / "t.json"
    save_topology(p, r.choices)
    again = load_topology(p, st)
    assert [c.components for c in again] == [c.components for c in r.choices]
    r2 = reconstruct(st, p)
    assert np.array_equal(r2.faces, r.faces)
    doc = p.read_text().replace("[[0], [0, 1]]", "[[0], [0]]", 1)
    p.write_text(doc)
    with pytest.raises(FormatError, match="interspace 6: contour 1 of the upper slice is in no component"):
        load_topology(p, st)


def test_smoothing_keeps_contours_and_topology():
    st = sphere_stack()
    raw = reconstruct(st, smoothing="none")
    smooth = reconstruct(st)  # interpolating by default
    assert smooth.report.ok and smooth.report.genus == 0
    n = sum(len(c) for s in st for c in s.contours)
    assert np.array_equal(smooth.vertices[:n], raw.vertices[:n])  # every input point stays
    assert smooth.volume == pytest.approx(4 / 3 * np.pi, rel=0.02)
    with pytest.raises(OutOfRangeError, match="allowed: 'interpolating', 'loop', 'none'"):
        reconstruct(st, smoothing="butterfly")


def test_cli_reconstruct_and_demo(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "toposlice", "demo", "--output", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("closed manifold") == 3 and "genus 1" in r.stdout
    mesh, topo = tmp_path / "b.ply", tmp_path / "b-topology.json"
    r = subprocess.run([sys.executable, "-m", "toposlice", "reconstruct", str(out / "branch.json"), "-o", str(mesh),
                        "--save-topology", str(topo)], capture_output=True, text=True)
    assert r.returncode == 0 and "closed, oriented, manifold" in r.stdout and mesh.exists() and topo.exists()
    import json

    doc = json.loads(topo.read_text())
    placed = [p for e in doc["interspaces"] for p in e.get("singular_points", [])]
    assert placed and all(len(p["position"]) == 3 and p["kind"] in ("e0", "e1_si", "e1_pc") for p in placed)
    r = subprocess.run([sys.executable, "-m", "toposlice", "reconstruct", str(out / "branch.json"), "-o", str(mesh),
                        "--topology", str(out / "branch.json")], capture_output=True, text=True)
    assert r.returncode == 2 and "format" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_flat_end_caps_keep_a_ring_a_ring():
    pytest.importorskip("mapbox_earcut")
    v, f = implicit_mesh(torus)
    st = slice_mesh(v, f, axis=2, planes=5).stack()  # every slice a ring
    # smooth end caps dome each material region: the ring stays a ring
    r = reconstruct(st)
    assert r.report.ok and (r.report.components, r.report.genus) == (1, 1)
    # SPEC §7 contour by contour (joins="bridge"): a dome over each contour, two nested spheres
    r = reconstruct(st, joins="bridge")
    assert r.report.ok and (r.report.components, r.report.genus) == (2, 0)
    r = reconstruct(st, end_caps="flat")
    assert r.report.ok and (r.report.components, r.report.genus) == (1, 1)
    r = reconstruct(sphere_stack(), end_caps="flat", smoothing="none")
    assert r.report.ok and r.volume == pytest.approx(4 / 3 * np.pi, rel=0.02)


def test_voxel_mask_volume(tmp_path):
    pytest.importorskip("nibabel")
    from toposlice.mesh.voxelize import write_mask

    r = reconstruct(sphere_stack(planes=30), smoothing="none")
    m, origin = r.mask(0.05)
    assert m.sum() * 0.05**3 == pytest.approx(r.volume, rel=0.03)
    p = tmp_path / "m.nii.gz"
    write_mask(p, m, origin, 0.05)
    back = toposlice.load(p)  # the mask reads back as a label volume
    assert len(back) > 20
    # a ring cut flat keeps its hole empty
    from toposlice.mesh.voxelize import voxel_mask

    v2, f2 = implicit_mesh(torus)
    mm, o = voxel_mask(v2, f2, 0.05)
    centre = np.round((np.array([0.0, 0.0, 0.0]) - o) / 0.05).astype(int)
    assert not mm[tuple(centre)] and mm.sum() > 0


def test_no_self_intersections_on_the_samples_and_the_heart():
    from toposlice.demo import sample_stacks

    for name, st in sample_stacks().items():
        r = reconstruct(st)
        assert r.report.ok and r.report.self_intersections == 0, name
    st = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    assert reconstruct(st).report.self_intersections == 0


def test_singular_points_are_placed_as_spec_section_7_says_and_bridge_mode_builds_there():
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    circ = lambda cx, r: np.c_[cx + r * np.cos(t), r * np.sin(t)]
    # two branches join going up (e1_si on the lower side), a small island vanishes (e0)
    raw = [(0.0, [circ(-2.0, 1.5), circ(2.0, 1.5), circ(8.0, 0.8)]), (2.0, [circ(0.0, 3.2)])]
    st = ContourStack.from_slices(raw)
    # the topology of the comment, chosen explicitly (this test is about where its points go)
    want = frozenset({((0, 1), (0,)), ((2,), ())})
    choice = next(c for c in st.interspaces[0].ranked(50).candidates if frozenset(c.components) == want)
    r = reconstruct(st, [choice], joins="bridge", smoothing="none")
    places = r.singular_points
    kinds = sorted(p.kind for p in places)
    assert kinds == ["e0", "e1_si"]
    e1 = next(p for p in places if p.kind == "e1_si")
    # the midpoint of the closest points of the two branches, a quarter spacing up
    assert np.allclose(e1.position, [0.0, 0.0, 0.5], atol=1e-9)
    e0 = next(p for p in places if p.kind == "e0")
    assert e0.contours == (2,) and np.allclose(e0.position, [8.0, 0.0, 1.0], atol=1e-9)  # the centroid, half up
    # bridge mode: the cone's apex is the e0 point, the saddle's vertices straddle the e1 point
    d0 = np.linalg.norm(r.vertices - e0.position, axis=1).min()
    assert d0 < 1e-9
    near = r.vertices[np.isclose(r.vertices[:, 2], e1.position[2])]
    edge = 2 * np.pi * 1.5 / 40
    assert np.linalg.norm(near[:, :2] - e1.position[:2], axis=1).min() < edge
    # the default mode makes the same topology and reports the same places
    r2 = reconstruct(st, [choice])
    assert [(p.kind, p.contours) for p in r2.singular_points] == [(p.kind, p.contours) for p in places]
