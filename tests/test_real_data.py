"""Real inputs from ../shared/data (skipped with a reason where the data is absent)."""

import json

import numpy as np
import pytest

import toposlice
from conftest import shared_file
from toposlice import io
from toposlice.cli import main
from toposlice.errors import FormatError

BREAST = ("rtstruct", "dicompyler-breast-rtss.dcm")


def test_breast_lt_lung_has_80_slices_with_holes_nested():
    st = toposlice.load(shared_file(*BREAST), structure="Lt Lung")
    assert len(st) == 80 and len(st.interspaces) == 79
    assert max(len(s) for s in st) == 7
    assert max(s.max_depth for s in st) == 2
    nested = sum(d == 2 for s in st for d in s.depths())
    assert nested > 50  # the lung's many holes are depth-2 contours, not outer contours
    for s in st:
        for j, p in enumerate(s.contour_tree()):
            if p >= 0:  # a hole lies inside its parent and is smaller
                assert s.areas()[j] < s.areas()[p]
    assert st.source["structure"] == "Lt Lung" and st.source["roi_number"] == 6


def test_breast_info_table_for_all_79_interspaces(capsys):
    path = str(shared_file(*BREAST))
    assert main(["info", path, "--structure", "Lt Lung", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["interspaces"]
    assert len(rows) == 79 and len(out["slices"]) == 80
    for r in rows:
        assert r["count"] >= 1 and r["minimum_singularities"] >= abs(r["lower_contours"] - r["upper_contours"])
    # the text table: one line per interspace, as the paper's
    assert main(["info", path, "--structure", "Lt Lung"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len([ln for ln in lines if ln.strip() and ln.split()[0].isdigit() and "-" in ln.split()[1]]) == 79


def test_breast_structures_listed_and_all_load():
    path = shared_file(*BREAST)
    infos = toposlice.list_structures(path)
    assert [i.name for i in infos][:6] == ["BODY", "Areola", "Borders", "Breast", "Heart", "Lt Lung"]
    for i in infos:
        if i.contours == 0:
            with pytest.raises(FormatError, match="has no contours"):
                toposlice.load(path, structure=i.number)
            continue
        st = toposlice.load(path, structure=i.name)
        assert sum(len(s) for s in st) >= i.contours  # keyholes may split
        st.trees()


def test_info_without_structure_lists_them(capsys):
    assert main(["info", str(shared_file(*BREAST))]) == 0
    out = capsys.readouterr().out
    assert "10 structures" in out and "Lt Lung" in out and "Heart" in out


def test_ibsi_rtstruct_agrees_with_its_voxel_mask():
    rs = toposlice.load(shared_file("rtstruct", "ibsi-sts013-ct-rs.dcm"))
    mask = toposlice.load(shared_file("rtstruct", "ibsi-sts013-ct-mask.nii.gz"))
    assert len(rs) == len(mask) == 82
    assert np.allclose(rs.z, mask.z, atol=1e-3)
    assert max(len(s) for s in rs) == 6
    differ = []
    for a, b in zip(rs, mask):
        assert a.material_area() == pytest.approx(b.material_area(), rel=0.03)
        if len(a) != len(b):
            differ.append((a, b))
    # One slice differs: two holes of the RTSTRUCT 0.69 mm apart, less than the 0.98 mm voxel,
    # are one hole in the mask. Check that this is the only difference and that it is that one.
    assert len(differ) <= 1
    for a, b in differ:
        holes_a = [c for c, d in zip(a.contours, a.depths()) if d == 2]
        gaps = [np.min(np.linalg.norm(p[:, None] - q[None], axis=2))
                for i, p in enumerate(holes_a) for q in holes_a[i + 1:]]
        assert len(a) - len(b) == 1 and min(gaps) < 0.98


def test_slicer_vtp_contours():
    path = shared_file("contours", "slicer-eclipse-ent", "EclipseEnt_Structures.seg.vtm")
    infos = io.list_structures(path)
    assert len(infos) == 16
    names = {i.name for i in infos}
    assert {"Optic Chiasm", "Optic Nerve - Rt", "Optic Nerve-Lt", "BRAIN"} <= names
    for i in infos:
        st = toposlice.load(path, structure=i.name)
        assert sum(len(s) for s in st) == i.contours
    optic = toposlice.load(path, structure="optOptic")
    assert max(len(s) for s in optic) == 6  # the nerves and the chiasm branch
    single = toposlice.load(shared_file("contours", "slicer-eclipse-ent", "EclipseEnt_Structures.seg_8.vtp"))
    assert single.source["structure"] == "Optic Chiasm"
