"""Readers and writers: JSON round trip, CSL, VTP, label volumes, dispatch and errors."""

import base64
import json
import struct
import sys
import zlib

import numpy as np
import pytest

import toposlice
from conftest import square
from toposlice import io
from toposlice.errors import ContourError, FormatError, MissingDependencyError
from toposlice.stack import ContourStack

SPEC_EXAMPLE = {
    "format": "toposlice-contours",
    "version": 1,
    "units": "mm",
    "slices": [
        {"z": 0.0, "contours": [[[0, 0], [10, 0], [10, 10], [0, 10]]]},
        {"z": 2.5, "contours": [[[1, 1], [9, 1], [9, 9], [1, 9]], [[20, 0], [24, 0], [22, 3]]]},
    ],
}


def test_json_spec_example_and_round_trip(tmp_path):
    p = tmp_path / "a.json"
    doc = dict(SPEC_EXAMPLE, extra={"ignored": True})
    doc["slices"][1]["tool"] = "other"
    p.write_text(json.dumps(doc))
    st = toposlice.load(p)
    assert len(st) == 2 and st.units == "mm" and st.source["format"] == "json"
    q = tmp_path / "b.json"
    st.save(q)
    again = io.load(q)
    assert again == st
    # bit-exact floats
    rng = np.random.default_rng(1)
    pts = rng.random((50, 2))
    order = np.argsort(np.arctan2(pts[:, 1] - 0.5, pts[:, 0] - 0.5))
    st2 = ContourStack.from_slices([(0.1 + 1e-17, [pts[order]]), (1 / 3, [pts[order] * 3])])
    st2.save(q)
    assert io.load(q) == st2


@pytest.mark.parametrize(
    "text, words",
    [
        ("not json", ["not valid JSON"]),
        ("[]", ["expected a JSON object"]),
        ('{"format": "other", "version": 1, "slices": []}', ["\"format\" must be"]),
        ('{"format": "toposlice-contours", "version": 2, "slices": []}', ["unsupported version 2"]),
        ('{"format": "toposlice-contours", "version": 1, "slices": [{"z": 0}]}', ["slice 0 must be an object"]),
        ('{"format": "toposlice-contours", "version": 1, "slices": [{"z": 0, "contours": [[[0, 0], [1]]]}]}',
         ["slice 0 (z = 0), contour 0", "[x, y]"]),
        ('{"format": "toposlice-contours", "version": 1, "slices": [{"z": "a", "contours": []}]}', ["\"z\" must be a finite number"]),
    ],
)
def test_json_errors(tmp_path, text, words):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises((FormatError, ContourError)) as e:
        io.load(p)
    assert str(e.value).startswith(str(p))
    for w in words:
        assert w in str(e.value)


def test_dispatch_errors(tmp_path):
    with pytest.raises(FormatError, match="no such file"):
        io.load(tmp_path / "missing.json")
    p = tmp_path / "x.bin"
    p.write_bytes(b"\x00\x01garbage")
    with pytest.raises(FormatError, match="unknown format"):
        io.load(p)
    with pytest.raises(FormatError, match="unknown format 'xyz'"):
        io.load(p, format="xyz")
    with pytest.raises(FormatError, match="is a directory"):
        io.load(tmp_path)


CSL = """CSLC
3 2

1 4 1 0.0 0.0 1.0 -1.0
0 0 1
10 0 1
10 10 1
0 10 1
4 1 0 1 2 3

2 8 2 0 0 1 -2
0 0 2
10 0 2
10 10 2
0 10 2
2 2 2
2 8 2
8 8 2
8 2 2
4 1 0 1 2 3
4h0 1 4 5 6 7

3 0 0 0 0 1 -3
"""


def test_csl(tmp_path):
    p = tmp_path / "a.csl"
    p.write_text(CSL)
    st = io.load(p)
    assert list(st.z) == [1.0, 2.0, 3.0]
    assert st.trees() == [[-1], [-1, 0], []]
    assert st.slices[1].material_area() == pytest.approx(64)
    bad = CSL.replace("3 0 0 0 0 1 -3", "3 0 0 1 0 1 -3")
    p.write_text(bad)
    with pytest.raises(FormatError, match="plane 3 is not parallel to plane 1"):
        io.load(p)
    p.write_text(CSL.replace("4 1 0 1 2 3\n\n2", "4 1 0 1 2 9\n\n2"))
    with pytest.raises(FormatError, match="line 9: plane 1: component 0"):
        io.load(p)
    p.write_text("CSLC\n2 2\n")
    with pytest.raises(FormatError, match="unexpected end of file"):
        io.load(p)


def test_csl_tilted_planes(tmp_path):
    # the same square stack, with planes x = 1 and x = 2
    text = """CSLC
2 2
1 3 1 1 0 0 -1
1 0 0
1 4 0
1 0 3
3 1 0 1 2
2 3 1 1 0 0 -2
2 0 0
2 4 0
2 0 3
3 1 0 1 2
"""
    p = tmp_path / "t.csl"
    p.write_text(text)
    st = io.load(p)
    assert list(st.z) == [1.0, 2.0]
    assert st.slices[0].areas()[0] == pytest.approx(6.0)


def _vtk_binary(arr: np.ndarray, compress: bool) -> str:
    raw = arr.tobytes()
    if not compress:
        return base64.b64encode(struct.pack("<I", len(raw)) + raw).decode()
    comp = zlib.compress(raw)
    head = struct.pack("<4I", 1, len(raw), len(raw), len(comp))
    return base64.b64encode(head).decode() + base64.b64encode(comp).decode()


def _write_vtp(path, contours, fmt="binary", compress=True):
    pts = np.vstack([np.c_[np.asarray(c, float), np.full(len(c), z)] for z, c in contours]).astype(np.float32)
    conn, offs, k = [], [], 0
    for _, c in contours:
        conn.extend(range(k, k + len(c)))
        conn.append(k)  # closed polyline repeats its first point
        k += len(c)
        offs.append(len(conn))
    conn, offs = np.array(conn, np.int64), np.array(offs, np.int64)

    def arr(name, a, typ, comps=""):
        if fmt == "ascii":
            body = " ".join(map(str, a.ravel().tolist()))
        else:
            body = _vtk_binary(a, compress)
        return f'<DataArray type="{typ}" Name="{name}" {comps} format="{fmt}">{body}</DataArray>'

    compressor = ' compressor="vtkZLibDataCompressor"' if compress and fmt == "binary" else ""
    name = _vtk_binary(np.frombuffer(b"Cube\0", np.uint8), compress and fmt == "binary") if fmt == "binary" else None
    field = (f'<FieldData><Array type="String" Name="Segment_Name" NumberOfTuples="1" format="binary">{name}</Array></FieldData>'
             if name else "")
    path.write_text(f"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt32"{compressor}>
<PolyData>{field}
<Piece NumberOfPoints="{len(pts)}" NumberOfVerts="0" NumberOfLines="{len(offs)}" NumberOfStrips="0" NumberOfPolys="0">
<Points>{arr("Points", pts, "Float32", 'NumberOfComponents="3"')}</Points>
<Lines>{arr("connectivity", conn, "Int64")}{arr("offsets", offs, "Int64")}</Lines>
</Piece></PolyData></VTKFile>""")


@pytest.mark.parametrize("fmt,compress", [("binary", True), ("binary", False), ("ascii", False)])
def test_vtp_encodings(tmp_path, fmt, compress):
    p = tmp_path / "c.vtp"
    _write_vtp(p, [(0.0, square(0, 0, 10)), (0.0, square(2, 2, 4)), (2.5, square(1, 1, 8))], fmt, compress)
    st = io.load(p)
    assert list(st.z) == [0.0, 2.5]
    assert st.trees() == [[-1, 0], [-1]]
    if fmt == "binary":
        assert st.source["structure"] == "Cube"


def test_label_volume_nifti(tmp_path):
    nib = pytest.importorskip("nibabel")
    vol = np.zeros((30, 30, 8), np.uint8)
    vol[5:25, 5:25, 1:7] = 1
    vol[10:20, 10:20, 3:5] = 0  # a hole on two slices
    vol[12:18, 12:18, 4] = 1  # an island in the hole on one slice
    vol[26:29, 26:29, 2] = 2
    aff = np.diag([-0.5, -0.5, 2.0, 1.0])
    aff[:3, 3] = [10, 20, -5]
    p = tmp_path / "m.nii.gz"
    nib.save(nib.Nifti1Image(vol, aff), str(p))
    with pytest.raises(FormatError, match="holds 2 labels"):
        io.load(p)
    st = io.load(p, label=1)
    assert list(st.z) == [-3.0, -1.0, 1.0, 3.0, 5.0, 7.0]
    assert [s.max_depth for s in st] == [1, 1, 2, 3, 1, 1]
    # areas: 20x20 voxels of 0.25 mm2, marching squares cuts the corners (4 * 0.125 voxel)
    assert st.slices[0].material_area() == pytest.approx((400 - 0.5) * 0.25)
    # LPS: x = -(-0.5 i + 10) = 0.5 i - 10
    xs = np.concatenate([c[:, 0] for c in st.slices[0].contours])
    assert xs.min() == pytest.approx(0.5 * 4.5 - 10)
    sparse = io.load(p, label=1, every=2)
    assert list(sparse.z) == [-3.0, 1.0, 5.0]
    with pytest.raises(FormatError, match="no voxel has label 7"):
        io.load(p, label=7)
    with pytest.raises(ValueError, match="every"):
        io.load(p, label=1, every=0)


def test_label_volume_itk(tmp_path):
    sitk = pytest.importorskip("SimpleITK")
    vol = np.zeros((6, 20, 20), np.uint8)  # z, y, x
    vol[1:5, 4:16, 4:16] = 1
    img = sitk.GetImageFromArray(vol)
    img.SetSpacing((1.0, 1.0, 3.0))
    img.SetOrigin((0.0, 0.0, 100.0))
    p = tmp_path / "m.mha"
    sitk.WriteImage(img, str(p))
    st = io.load(p)
    assert list(st.z) == [103.0, 106.0, 109.0, 112.0]
    assert st.slices[0].material_area() == pytest.approx(144 - 0.5)


def test_missing_dependency_is_clear(tmp_path, monkeypatch):
    p = tmp_path / "a.dcm"
    p.write_bytes(b"\0" * 128 + b"DICM" + b"\0" * 16)
    monkeypatch.setitem(sys.modules, "pydicom", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'toposlice\[dicom\]'"):
        io.load(p)
