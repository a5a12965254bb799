"""Issue 10: real-world inputs never crash, never hang, never write a wrong mesh (one test per
item, on the real file where there is one)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from conftest import shared_file, square

import toposlice
from toposlice.cli import main
from toposlice.errors import ContourError, FormatError, LimitError, ToposliceError
from toposlice.mesh.check import check_mesh, weld
from toposlice.stack import ContourStack


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def one_line_error(err: str) -> bool:
    lines = [ln for ln in err.splitlines() if not ln.startswith("toposlice: warning:")]
    return len(lines) == 1 and "Traceback" not in err and "internal error" not in err


def ring(cx, cy, r, n=24):
    return [[cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)] for k in range(n)]


def write_stack(path, slices):
    path.write_text(json.dumps({"format": "toposlice-contours", "version": 1, "units": "mm",
                                "slices": [{"z": z, "contours": cs} for z, cs in slices]}))
    return path


# -- 1. a single plane is a closed slab ----------------------------------------------------------
def test_single_plane_rtstruct_needs_a_thickness_then_is_a_closed_slab(tmp_path, capsys):
    f = shared_file("rtstruct", "rtutils-mock-rt.dcm")
    out = tmp_path / "roi.stl"
    code, _, err = cli(capsys, "reconstruct", f, "--structure", "ROI-1", "-o", out)
    assert code == 2 and "single plane" in err and "--thickness" in err and one_line_error(err)
    assert not out.exists()
    code, text, _ = cli(capsys, "reconstruct", f, "--structure", "ROI-1", "-o", out, "--thickness", "3",
                        "--end-caps", "flat", "--smoothing", "none")
    assert code == 0 and out.exists() and "closed, oriented, manifold" in text
    st = toposlice.load(f, structure="ROI-1")
    r = toposlice.reconstruct(st, thickness=3.0, end_caps="flat", smoothing="none")
    assert r.report.ok and r.volume == pytest.approx(3.0 * st.slices[0].material_area(), rel=1e-9)


def test_single_label_slice_takes_the_voxel_size():
    nib = pytest.importorskip("nibabel")
    from toposlice.io.labels import stack_from_volume

    m = np.zeros((8, 8, 3), bool)
    m[2:6, 2:6, 1] = True
    st = stack_from_volume(m, np.diag([1.0, 1.0, 2.5, 1.0]))
    assert len(st) == 1 and st.source["slice_spacing"] == 2.5
    r = toposlice.reconstruct(st, end_caps="flat", smoothing="none")
    assert r.report.ok and r.volume == pytest.approx(2.5 * st.slices[0].material_area())
    del nib


def test_empty_stack_is_refused(tmp_path, capsys):
    p = write_stack(tmp_path / "empty.json", [])
    code, _, err = cli(capsys, "reconstruct", p, "-o", tmp_path / "x.stl")
    assert code == 2 and "empty" in err and one_line_error(err)
    with pytest.raises(ContourError):
        toposlice.reconstruct(toposlice.load(p))


# -- 2. the report is what a file reader sees -----------------------------------------------------
def test_report_merges_vertices_by_float32_position():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert check_mesh(v, f).ok
    # a second copy of a tetrahedron glued at one vertex by an identical position: pinched
    v2 = np.vstack([v, v + [1, 0, 0]])
    f2 = np.vstack([f, f + 4])
    rep = check_mesh(v2, f2)
    assert rep.merged_vertices == 1 and not rep.vertex_manifold and not rep.ok
    # a zero-area face is reported
    vz = np.vstack([v, [[0.5, 0, 0]]])
    fz = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2], [0, 4, 1]])
    assert check_mesh(vz, fz).degenerate_faces == 1


def test_contours_touching_at_a_point_do_not_pinch():
    # two squares sharing a corner, on three slices
    a, b = square(0, 0, 4), [[4, 4], [8, 4], [8, 8], [4, 8]]
    st = ContourStack.from_slices([(z, [a, b]) for z in (0.0, 1.0, 2.0)])
    r = toposlice.reconstruct(st, "local")  # two tubes side by side
    rep = check_mesh(r.vertices, r.faces)
    assert rep.ok and rep.merged_vertices == 0 and rep.components == 2
    r = toposlice.reconstruct(st)  # the whole-stack choice may join them; no pinch either way
    rep = check_mesh(r.vertices, r.faces)
    assert rep.ok and rep.merged_vertices == 0 and rep.components == r.report.components


@pytest.mark.parametrize("name,opts", [("labels/dcmqi-liver-seg.nrrd", {}),
                                       ("rtstruct/ibsi-sts013-ct-rs.dcm", {})])
def test_real_reconstructions_are_watertight_once_written(tmp_path, name, opts):
    st = toposlice.load(shared_file(*name.split("/")), **opts)
    r = toposlice.reconstruct(st, smoothing="none")
    out = tmp_path / "m.stl"
    from toposlice.io.mesh_files import write_mesh

    write_mesh(out, r.vertices, r.faces)
    rec = np.frombuffer(out.read_bytes()[84:], dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    tri = rec["v"].reshape(-1, 3).astype(np.float64)
    rep = check_mesh(*weld(tri, np.arange(len(tri)).reshape(-1, 3))[:2])
    assert r.report.ok and rep.ok and rep.degenerate_faces == 0


# -- 3. no InternalError on real inputs -----------------------------------------------------------
@pytest.mark.parametrize("joins", ["morph", "bridge"])
def test_liver_with_a_touching_hole_reconstructs(joins):
    st = toposlice.load(shared_file("labels", "dcmqi-liver-seg.nrrd"))
    r = toposlice.reconstruct(st, joins=joins)
    assert r.report.ok


# -- 4. budgets: no hang ----------------------------------------------------------------------------
def test_speckled_label_is_ranked_within_the_budget():
    st = toposlice.load(shared_file("labels", "pyradiomics-prostate-phantom-label.nrrd"), label=1)
    it = max(st.interspaces, key=lambda it: len(it.lower) + len(it.upper))
    r = it.ranked(1, time_limit=0.2)
    # exact within the budget since session 9's bounds (114 nodes), else flagged as not exact
    assert r.best is not None and (r.exhaustive and r.method == "exact" or r.method in ("clusters", "partial"))
    # a valid candidate: every contour of both slices in exactly one component
    lo = sorted(j for a, _ in r.best.components for j in a)
    up = sorted(j for _, b in r.best.components for j in b)
    assert lo == list(range(len(it.lower))) and up == list(range(len(it.upper)))


def test_budget_stops_the_search_and_says_so(tmp_path, capsys):
    grid = [ring(10 * (k % 6), 10 * (k // 6), 3.0) for k in range(24)]
    shifted = [ring(10 * (k % 6) + 1, 10 * (k // 6), 3.0) for k in range(24)]
    p = write_stack(tmp_path / "grid.json", [(0.0, grid), (2.0, shifted)])
    code, out, err = cli(capsys, "enumerate", p, "--top", "3", "--search-time", "0.2")
    assert code == 0 and "interspace 0" in out


def test_info_warns_of_huge_counts(capsys):
    f = shared_file("labels", "pyradiomics-prostate-phantom-label.nrrd")
    code, out, _ = cli(capsys, "info", f, "--label", "8")
    assert code == 0 and "--search-time" in out and "--min-area" in out


def test_min_area_drops_small_islands(capsys, tmp_path):
    st = toposlice.load(shared_file("labels", "pyradiomics-prostate-phantom-label.nrrd"), label=8)
    small, n = st.drop_small(1.0)
    assert n > 0 and sum(len(s) for s in small) == sum(len(s) for s in st) - n
    assert all(a >= 1.0 for s in small for a in s.areas())


def test_limits_on_contour_size(tmp_path, capsys):
    p = write_stack(tmp_path / "long.json", [(0.0, [ring(0, 0, 50, 30_000)]), (1.0, [ring(0, 0, 50, 30)])])
    code, _, err = cli(capsys, "reconstruct", p, "-o", tmp_path / "x.stl")
    assert code == 2 and "MAX_CONTOUR_POINTS" in err and one_line_error(err)


# -- 5. invalid contours: every one named; --repair ------------------------------------------------
def test_every_invalid_contour_is_named_and_repair_loads(tmp_path, capsys):
    f = shared_file("rtstruct", "mirp-ibsi1-ct-phantom-rs.dcm")
    with pytest.raises(ContourError) as e:
        toposlice.load(f, structure="GTV-1")
    assert "invalid contours" in str(e.value) and len(e.value.problems) >= 4 and "repair=True" in str(e.value)
    st = toposlice.load(f, structure="GTV-1", repair=True)
    assert st.source["repairs"] and all({"slice", "contour", "area_before", "area_after"} <= set(r)
                                        for r in st.source["repairs"])
    out = tmp_path / "gtv.stl"
    code, text, err = cli(capsys, "reconstruct", f, "--structure", "GTV-1", "--repair", "-o", out)
    assert code == 0 and out.exists() and "repaired slice" in err


def test_touching_pieces_load_with_repair():
    # two "bones" in contact along an edge, cut from one mesh: refused, then merged by --repair
    a, b = square(0, 0, 4), [[4, 0], [8, 0], [8, 4], [4, 4]]
    with pytest.raises(ContourError, match="overlap along an edge"):
        ContourStack.from_slices([(0.0, [a, b])])
    st = ContourStack.from_slices([(0.0, [a, b]), (1.0, [a, b])], repair=True)
    assert [len(s) for s in st.slices] == [1, 1] and st.slices[0].material_area() == pytest.approx(32)


# -- 6. gaps ------------------------------------------------------------------------------------
def test_gap_is_detected_and_split_by_default(tmp_path, capsys):
    sq = ring(0, 0, 10, 32)
    slices = [(z, [sq]) for z in (0, 2, 4, 6, 27, 29, 31)]
    st = ContourStack.from_slices(slices)
    assert st.gaps() == [3]
    split = toposlice.reconstruct(st)
    bridged = toposlice.reconstruct(st, gaps="bridge")
    assert split.report.components == 2 and bridged.report.components == 1
    assert split.volume < bridged.volume and any("gap" in w for w in split.warnings)
    with pytest.raises(ContourError, match="gap"):
        toposlice.reconstruct(st, gaps="error")
    p = write_stack(tmp_path / "gap.json", slices)
    code, _, err = cli(capsys, "reconstruct", p, "-o", tmp_path / "g.stl", "--gaps", "error")
    assert code == 2 and one_line_error(err)
    code, _, err = cli(capsys, "reconstruct", p, "-o", tmp_path / "g.stl")
    assert code == 0 and "gap" in err


# -- 7. user mistakes: exit 2, one line, CLI words ------------------------------------------------
@pytest.mark.parametrize("args", [
    ["info", "{rt}", "--structure", "Heart", "--every", "2"],
    ["info", "{rt}", "--structure", "Heart", "--label", "2"],
    ["info", "{json}", "--label", "1"],
    ["info", "{nrrd}", "--structure", "Heart"],
    ["info", "{nrrd}", "--every", "0"],
    ["enumerate", "{nrrd}", "--top", "1e30"],
    ["enumerate", "{nrrd}", "--top", "1" + "0" * 30],
    ["count", "--lower", "1,,2", "--upper", "3"],
    ["count", "--lower", "1,2,", "--upper", "3"],
    ["count", "--lower", "2000", "--upper", "2000", "--json"],
    ["reconstruct", "{nrrd}", "-o", "{tmp}/x.stl", "--voxel", "0", "--mask", "{tmp}/m.nii.gz"],
    ["reconstruct", "{nrrd}", "-o", "{tmp}/x.stl", "--topology", "{tmp}/missing.json"],
    ["info", "{bigint}"], ["info", "{digits}"], ["info", "{deep}"], ["info", "{vtrue}"],
    ["reconstruct", "{json}", "-o", "{tmp}/x.stl", "--topology", "{badutf8}"],
    ["reconstruct", "{json}", "-o", "{tmp}/x.stl", "--topology", "{floatidx}"],
    ["reconstruct", "{json}", "-o", "{tmp}/x.stl", "--topology", "{stridx}"],
])
def test_user_mistakes_exit_2_with_one_line(tmp_path, capsys, args):
    rt = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    nrrd = shared_file("labels", "dcmqi-liver-seg.nrrd")
    js = write_stack(tmp_path / "s.json", [(0.0, [square(0, 0, 4)]), (1.0, [square(0, 0, 4)])])
    head = '{"format": "toposlice-contours", "version": 1, "slices": [{"z": '
    files = {
        "bigint": head + "1" + "0" * 400 + ', "contours": []}]}',
        "digits": head + "1" * 5000 + ', "contours": []}]}',
        "deep": "[" * 100_000 + "]" * 100_000,
        "vtrue": '{"format": "toposlice-contours", "version": true, "slices": []}',
    }
    subs = {"rt": rt, "nrrd": nrrd, "json": js, "tmp": tmp_path}
    for k, text in files.items():
        (tmp_path / f"{k}.json").write_text(text)
        subs[k] = tmp_path / f"{k}.json"
    topo = {"format": "toposlice-topology", "version": 1, "interspaces": [{"index": 0, "components": [[[0], [0]]]}]}
    (tmp_path / "badutf8.json").write_bytes(b'{"format": "toposlice-topology", "x": "\xff\xfe"}')
    subs["badutf8"] = tmp_path / "badutf8.json"
    for k, bad in (("floatidx", 0.0), ("stridx", "0")):
        t = json.loads(json.dumps(topo))
        t["interspaces"][0]["components"] = [[[bad], [0]]]
        (tmp_path / f"{k}.json").write_text(json.dumps(t))
        subs[k] = tmp_path / f"{k}.json"
    argv = [a.format(**subs) for a in args]
    try:
        code = main(argv)
    except SystemExit as e:  # argparse errors
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert one_line_error(err), err
    assert "label=N" not in err and "force=True" not in err
    assert not (tmp_path / "x.stl").exists()


def test_info_lists_the_labels_of_a_multi_label_volume(capsys):
    code, out, _ = cli(capsys, "info", shared_file("labels", "pyradiomics-prostate-phantom-label.nrrd"))
    assert code == 0 and "4 labels" in out and "2997" in out


# -- 8. partial files ---------------------------------------------------------------------------
def test_failed_command_leaves_nothing(tmp_path, capsys):
    p = write_stack(tmp_path / "one.json", [(0.0, [square(0, 0, 4)])])
    out = tmp_path / "x.stl"
    code, _, _ = cli(capsys, "reconstruct", p, "-o", out)
    assert code == 2 and not out.exists()
    assert not [q for q in os.listdir(tmp_path) if q.startswith(".toposlice-")]
    code, _, err = cli(capsys, "reconstruct", p, "-o", p.with_suffix(".txt"))
    assert code == 2 and ".stl" in err
    code, _, err = cli(capsys, "convert", p, "-o", p)
    assert code == 2 and "input" in err
    code, _, err = cli(capsys, "reconstruct", p, "-o", tmp_path / "no" / "x.stl")
    assert code == 2 and "does not exist" in err


# -- 9. reading outside the input -----------------------------------------------------------------
def test_vtm_blocks_outside_their_folder_are_refused(tmp_path, capsys):
    (tmp_path / "sub").mkdir()
    vtm = tmp_path / "sub" / "x.vtm"
    vtm.write_text('<?xml version="1.0"?><VTKFile type="vtkMultiBlockDataSet" version="1.0">'
                   '<vtkMultiBlockDataSet><DataSet index="0" file="/etc/passwd"/>'
                   '<DataSet index="1" file="../secret.vtp"/></vtkMultiBlockDataSet></VTKFile>')
    (tmp_path / "secret.vtp").write_text("<VTKFile/>")
    with pytest.raises(FormatError, match="outside"):
        toposlice.load(vtm, structure=0)
    code, _, err = cli(capsys, "info", vtm)
    assert code == 2 and "outside" in err and one_line_error(err)


def test_detached_header_naming_a_file_elsewhere_is_refused(tmp_path):
    pytest.importorskip("SimpleITK")
    (tmp_path / "sub").mkdir()
    raw = tmp_path / "data.raw"
    raw.write_bytes(bytes(8))
    mhd = tmp_path / "sub" / "x.mhd"
    mhd.write_text("ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                   "ElementDataFile = ../data.raw\n")
    with pytest.raises(FormatError, match="outside"):
        toposlice.load(mhd)


# -- 12. resource bombs ---------------------------------------------------------------------------
def test_vtp_that_inflates_past_the_limit_is_refused(tmp_path, monkeypatch):
    import base64
    import struct
    import zlib

    from toposlice.io import vtp

    monkeypatch.setattr(vtp, "MAX_INFLATED_BYTES", 1 << 20)
    blob = zlib.compress(bytes(8 << 20), 9)
    head = struct.pack("<4I", 1, 8 << 20, 8 << 20, len(blob))
    data = base64.b64encode(head).decode() + base64.b64encode(blob).decode()
    p = tmp_path / "bomb.vtp"
    p.write_text(f'<?xml version="1.0"?><VTKFile type="PolyData" version="1.0" compressor="vtkZLibDataCompressor">'
                 f'<PolyData><Piece NumberOfPoints="10"><Points><DataArray type="Float32" NumberOfComponents="3" '
                 f'format="binary">{data}</DataArray></Points></Piece></PolyData></VTKFile>')
    with pytest.raises(LimitError, match="inflates"):
        toposlice.load(p)


def test_headers_declaring_huge_sizes_are_refused(tmp_path, capsys):
    p = tmp_path / "huge.csl"
    p.write_text("CSLC\n1 1\n1 1000000000000 1 0 0 1 0\n0 0 0\n")
    code, _, err = cli(capsys, "info", p)
    assert code == 2 and "declares" in err and one_line_error(err)
    nib = pytest.importorskip("nibabel")
    hdr = nib.Nifti1Header()
    hdr.set_data_shape((2000, 2000, 1000))
    hdr.set_data_dtype(np.uint8)
    q = tmp_path / "tiny.nii"
    q.write_bytes(hdr.binaryblock + b"\0" * 4 + bytes(100))
    code, _, err = cli(capsys, "info", q)
    assert code == 2 and one_line_error(err) and ("truncated" in err or "limit" in err)
    with pytest.raises(LimitError):
        toposlice.reconstruct(ContourStack.from_slices([(0.0, [square(0, 0, 50)]), (1.0, [square(0, 0, 50)])])).mask(0.001)


def test_endless_json_stream_is_refused(monkeypatch, tmp_path):
    from toposlice.io import _common

    p = tmp_path / "big.json"
    p.write_text(" " * (3 << 20))
    monkeypatch.setattr("toposlice.limits.MAX_TEXT_BYTES", 1 << 20)
    with pytest.raises(LimitError, match="MAX_TEXT_BYTES"):
        _common.read_text(p)


def test_bad_tolerances_are_refused():
    f = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    for bad in (float("nan"), -1.0):
        with pytest.raises(ToposliceError, match="z_tolerance"):
            toposlice.load(f, structure="Heart", z_tolerance=bad)


# -- 10. common inputs accepted -------------------------------------------------------------------
def test_4d_nifti_with_one_volume_and_rtstruct_without_preamble(tmp_path):
    nib = pytest.importorskip("nibabel")
    m = np.zeros((10, 10, 4, 1), np.uint8)
    m[2:7, 2:7, 1:3, 0] = 1
    p = tmp_path / "m4.nii.gz"
    nib.save(nib.Nifti1Image(m, np.eye(4)), p)
    assert len(toposlice.load(p)) == 2
    raw = shared_file("rtstruct", "dicompyler-breast-rtss.dcm").read_bytes()
    q = tmp_path / "nopreamble.dcm"
    q.write_bytes(raw[132:])  # no 128-byte preamble, no "DICM"
    st = toposlice.load(q, structure="Heart")
    assert len(st) == len(toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart"))


# -- 11. the API raises typed errors ----------------------------------------------------------------
def test_api_errors_are_typed():
    st = ContourStack.from_slices([(0.0, [square(0, 0, 4)]), (1.0, [square(0, 0, 4)]), (2.0, [square(0, 0, 4)])])
    from toposlice.evaluation import slice_mesh

    calls = [lambda: st.interspace(1.5), lambda: st.interspace(0).ranked(k=10**30),
             lambda: st.interspace(0).ranked(weights={"cover": "x"}), lambda: toposlice.reconstruct(st).mask(spacing=0),
             lambda: toposlice.reconstruct(st).mask(spacing=1e-6), lambda: ContourStack.from_slices([(0.0, None)]),
             lambda: st.best_topology(components=1, singularities="x"),
             lambda: slice_mesh(np.zeros((3, 3)), [[0, 1, 5]]), lambda: slice_mesh(np.eye(3), [[0, 1, 2]], planes=0),
             lambda: toposlice.load(shared_file("labels", "dcmqi-liver-seg.nrrd"), foo=1)]
    for call in calls:
        with pytest.raises(ToposliceError):
            call()
