"""Mesh files and objects (issue 14 item 4): STL (binary), OBJ, PLY and VTP with vertex
normals, read back by other libraries; the report's checks hold of what each file holds;
``to_trimesh`` and ``to_pyvista``."""

from __future__ import annotations

import numpy as np
import pytest

import toposlice
from toposlice.cli import main
from toposlice.io.mesh_files import MESH_FORMATS, vertex_normals, write_mesh
from toposlice.mesh.check import check_mesh
from conftest import circle


@pytest.fixture(scope="module")
def recon():
    """A torus-like ring and a ball: two components, genus 1 in all."""
    zs = np.linspace(-0.9, 0.9, 9)
    slices = []
    for z in zs:
        r = np.sqrt(1 - z * z)
        ring = [circle(0, 0, 2 + r, 40), circle(0, 0, 2 - r, 40)[::-1]]
        slices.append((z * 1.0, ring + [circle(8, 0, r, 20)]))
    return toposlice.reconstruct(toposlice.ContourStack.from_slices(slices))


def read_back(path):
    """(vertices, faces, vertex normals or None) of a file, read by trimesh (STL, OBJ, PLY) or
    by pyvista (VTP), not by toposlice."""
    if str(path).endswith(".vtp"):
        pv = pytest.importorskip("pyvista")
        m = pv.read(path)
        f = m.faces.reshape(-1, 4)
        assert (f[:, 0] == 3).all()
        n = m.point_data["Normals"] if "Normals" in m.point_data else None
        return np.asarray(m.points, dtype=np.float64), f[:, 1:], n
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(path, process=False, force="mesh")
    n = None
    if str(path).endswith((".obj", ".ply")):
        n = np.asarray(m.vertex_normals)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces), n


@pytest.mark.parametrize("ext", MESH_FORMATS)
def test_every_format_reads_back_with_the_reports_checks(recon, tmp_path, ext):
    r = recon
    path = tmp_path / f"m{ext}"
    write_mesh(path, r.vertices, r.faces)
    v, f, n = read_back(str(path))
    rep = check_mesh(v, f)
    assert rep.ok and rep.components == r.report.components == 2 and rep.genus == r.report.genus == 1
    assert rep.self_intersections == r.report.self_intersections == 0
    assert len(f) == len(r.faces)
    # the coordinates are the float32 ones the report checked
    # (OBJ's decimals read back as the same float32)
    assert np.array_equal(v.astype(np.float32)[f], r.vertices.astype(np.float32)[r.faces])
    if ext == ".stl":
        raw = path.read_bytes()
        assert len(raw) == 84 + 50 * len(r.faces) and not raw.startswith(b"solid")  # binary
    else:
        assert n is not None and len(n) == len(v)
        ours = vertex_normals(r.vertices, r.faces)
        if ext != ".stl" and len(v) == len(r.vertices):
            dots = np.einsum("ij,ij->i", np.asarray(n, dtype=np.float64), ours)
            assert np.all(dots > 0.999)
    from toposlice.mesh.check import mesh_volume

    assert mesh_volume(v, f) == pytest.approx(r.volume, rel=1e-5)


def test_vertex_normals_point_outward(recon):
    r = recon
    n = r.vertex_normals()
    assert n.shape == r.vertices.shape and np.allclose(np.linalg.norm(n, axis=1), 1)
    ball = r.vertices[:, 0] > 5  # the ball around (8, 0, 0): normals away from its centre
    out = r.vertices[ball] - [8.0, 0.0, 0.0]
    assert np.mean(np.einsum("ij,ij->i", n[ball], out) > 0) > 0.99


def test_to_trimesh_and_to_pyvista(recon):
    r = recon
    trimesh = pytest.importorskip("trimesh")
    t = r.to_trimesh()
    assert isinstance(t, trimesh.Trimesh) and len(t.faces) == len(r.faces) and len(t.vertices) == len(r.vertices)
    assert t.volume == pytest.approx(r.volume, rel=1e-9)
    comp = r.face_components()
    assert comp.shape == (len(r.faces),) and set(comp.tolist()) == {0, 1} and comp[0] == 0
    pv = pytest.importorskip("pyvista")
    m = r.to_pyvista()
    assert isinstance(m, pv.PolyData) and m.n_cells == len(r.faces) and m.n_points == len(r.vertices)
    assert np.array_equal(m.cell_data["component"], comp)
    assert m.volume == pytest.approx(r.volume, rel=1e-6)


def test_writer_errors(recon, tmp_path, capsys):
    with pytest.raises(toposlice.FormatError, match="unknown mesh format"):
        write_mesh(tmp_path / "m.off", recon.vertices, recon.faces)
    st = tmp_path / "s.json"
    toposlice.ContourStack.from_slices([(0.0, [circle(0, 0, 1)]), (1.0, [circle(0, 0, 1)])]).save(st)
    assert main(["reconstruct", str(st), "-o", str(tmp_path / "m.off")]) == 2
    assert "must end in .stl, .obj, .ply, .vtp" in capsys.readouterr().err
    assert main(["reconstruct", str(st), "-o", str(tmp_path / "m.vtp")]) == 0
    v, f, n = read_back(str(tmp_path / "m.vtp"))
    assert check_mesh(v, f).ok
