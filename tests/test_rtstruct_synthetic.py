"""RTSTRUCT conventions on files written here with pydicom: planes, open contours, keyholes."""

import numpy as np
import pytest

import toposlice
from toposlice.cli import main
from toposlice.errors import ContourError, FormatError

pydicom = pytest.importorskip("pydicom")


def write_rtstruct(path, rois):
    """rois: {name: [(geometric type, (n, 3) points), ...]}"""
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.sequence import Sequence
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.481.3"
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.Modality = "RTSTRUCT"
    ds.SOPClassUID = meta.MediaStorageSOPClassUID
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StructureSetROISequence = Sequence()
    ds.ROIContourSequence = Sequence()
    for number, (name, contours) in enumerate(rois.items(), start=1):
        r = Dataset()
        r.ROINumber = number
        r.ROIName = name
        ds.StructureSetROISequence.append(r)
        rc = Dataset()
        rc.ReferencedROINumber = number
        rc.ContourSequence = Sequence()
        for kind, pts in contours:
            c = Dataset()
            c.ContourGeometricType = kind
            c.NumberOfContourPoints = len(pts)
            c.ContourData = [f"{v:.6f}" for v in np.asarray(pts, float).ravel()]
            rc.ContourSequence.append(c)
        ds.ROIContourSequence.append(rc)
    ds.save_as(str(path), enforce_file_format=True)


def ring(z, x, y, s, reverse=False):
    pts = [[x, y, z], [x + s, y, z], [x + s, y + s, z], [x, y + s, z]]
    return pts[::-1] if reverse else pts


KEYHOLE = [[0, 0], [10, 0], [10, 10], [0, 10], [0, 5], [2, 5], [2, 8], [8, 8], [8, 2], [2, 2], [2, 5], [0, 5]]


def test_planes_keyholes_and_selection(tmp_path):
    p = tmp_path / "rs.dcm"
    kh = [[x, y, 2.0] for x, y in KEYHOLE]
    write_rtstruct(p, {
        "Organ": [("CLOSED_PLANAR", ring(0.0, 0, 0, 10)), ("CLOSED_PLANAR", ring(0.000004, 20, 0, 5)),
                  ("CLOSED_PLANAR", kh), ("CLOSED_PLANAR", ring(4.0, 0, 0, 10, reverse=True))],
        "Other": [("CLOSED_PLANAR", ring(0.0, 0, 0, 1))],
    })
    with pytest.raises(FormatError, match="holds 2 structures.*1 'Organ', 2 'Other'"):
        toposlice.load(p)
    st = toposlice.load(p, structure="organ")  # case-insensitive
    assert list(np.round(st.z, 5)) == [0.0, 2.0, 4.0]
    assert [len(s) for s in st] == [2, 2, 1]  # two contours share the first plane; keyhole split
    assert st.slices[1].contour_tree() == [-1, 0] or st.slices[1].contour_tree() == [1, -1]
    assert toposlice.load(p, structure=2).source["structure"] == "Other"
    with pytest.raises(FormatError, match="no structure named 'Lung'"):
        toposlice.load(p, structure="Lung")
    with pytest.raises(FormatError, match="no structure number 7"):
        toposlice.load(p, structure=7)


def test_open_contours_are_refused(tmp_path):
    p = tmp_path / "rs.dcm"
    write_rtstruct(p, {"Line": [("CLOSED_PLANAR", ring(0, 0, 0, 1)), ("OPEN_PLANAR", ring(1, 0, 0, 1))]})
    with pytest.raises(FormatError, match="OPEN_PLANAR.*item 2.*only CLOSED_PLANAR"):
        toposlice.load(p)


def test_contour_off_the_axial_planes_is_refused(tmp_path):
    """A ROI whose contours are axial but one: that one is named (a ROI drawn on tilted planes
    only is read in their frame, tests/test_planes.py)."""
    p = tmp_path / "rs.dcm"
    write_rtstruct(p, {"Tilted": [("CLOSED_PLANAR", ring(0, 0, 0, 2)), ("CLOSED_PLANAR", ring(0, 0, 1, 2)),
                                  ("CLOSED_PLANAR", [[0, 0, 2], [1, 0, 2.5], [1, 1, 3.0]]),
                                  ("CLOSED_PLANAR", ring(0, 0, 3, 2))]})
    with pytest.raises(ContourError, match="item 3: not in an axial plane"):
        toposlice.load(p)
    q = tmp_path / "one.dcm"
    write_rtstruct(q, {"Tilted": [("CLOSED_PLANAR", [[0, 0, 0], [1, 0, 0.5], [1, 1, 1.0]])]})
    assert "frame" in toposlice.load(q).source  # one tilted plane: its own frame


def test_crossing_contours_name_the_item(tmp_path):
    p = tmp_path / "rs.dcm"
    write_rtstruct(p, {"X": [("CLOSED_PLANAR", ring(0, 0, 0, 2)), ("CLOSED_PLANAR", ring(0, 1, 1, 2))]})
    with pytest.raises(ContourError) as e:
        toposlice.load(p)
    msg = str(e.value)
    assert "slice 0 (z = 0 mm)" in msg and "Contour Sequence item 1" in msg and "item 2" in msg and "cross" in msg


def test_cli_info_and_convert(tmp_path, capsys):
    p = tmp_path / "rs.dcm"
    write_rtstruct(p, {"A": [("CLOSED_PLANAR", ring(0, 0, 0, 2)), ("CLOSED_PLANAR", ring(1, 0, 0, 2)),
                             ("CLOSED_PLANAR", ring(1, 5, 0, 2))]})
    assert main(["info", str(p)]) == 0  # a single structure: no need for --structure
    out = capsys.readouterr().out
    assert "2 slices" in out and "2-1" in out
    q = tmp_path / "a.json"
    assert main(["convert", str(p), "-o", str(q)]) == 0
    capsys.readouterr()
    assert toposlice.load(q) == toposlice.load(p)
    bad = tmp_path / "bad.dcm"
    write_rtstruct(bad, {"X": [("CLOSED_PLANAR", ring(0, 0, 0, 2)), ("CLOSED_PLANAR", ring(0, 1, 1, 2))]})
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "toposlice", "info", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "cross" in r.stderr
