"""Issue 10, item 10: planes that are not axial (sagittal, coronal, oblique label volumes and
RTSTRUCTs, a tilted gantry) and DICOM SEG. The stack is built in the planes' own frame and
the mesh comes back in patient coordinates: the same solid, moved by the same rotation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import shared_file

import toposlice
from toposlice.cli import main
from toposlice.errors import ContourError, FormatError
from toposlice.geometry.frame import plane_frame, stack_frame


def cli(capsys, *args):
    try:
        code = main([str(a) for a in args])
    except SystemExit as e:  # argparse's own errors
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def rotation(ax, ay, az):
    """Rotation about x, then y, then z (degrees)."""
    a, b, c = (math.radians(t) for t in (ax, ay, az))
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


ROTATIONS = {
    "sagittal": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),  # slices along +x
    "coronal": rotation(90, 0, 0),
    "oblique": rotation(25, 40, 10),
}


def centroid(v, f):
    """Centroid of the solid a closed outward mesh bounds."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return ((a + b + c) / 4.0 * vol[:, None]).sum(axis=0) / vol.sum()


def ellipsoid(shape=(40, 36, 20), centre=(20, 17, 10), radii=(13, 9, 7)):
    g = np.indices(shape).astype(float)
    return sum(((g[i] - centre[i]) / radii[i]) ** 2 for i in range(3)) <= 1.0


def on_planes(r, stack, tol=1e-6):
    """How many vertices lie on the stack's planes (in patient coordinates)."""
    rot, t = stack_frame(stack) or (np.eye(3), np.zeros(3))
    h = (r.vertices - t) @ rot[:, 2]
    z = stack.z
    return int((np.abs(h[:, None] - z[None, :]).min(axis=1) < tol).sum())


# -- label volumes ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(ROTATIONS))
def test_rotated_label_volume_gives_the_axial_mesh_rotated(tmp_path, name):
    nib = pytest.importorskip("nibabel")
    m = ellipsoid()
    spacing = np.diag([1.1, 0.9, 2.5])
    shift = np.array([12.0, -30.0, 41.0])
    axial = np.eye(4)
    axial[:3, :3], axial[:3, 3] = spacing, shift
    rot = ROTATIONS[name]
    turned = np.eye(4)
    turned[:3, :3], turned[:3, 3] = rot @ spacing, rot @ shift
    a_path, b_path = tmp_path / "axial.nii.gz", tmp_path / f"{name}.nii.gz"
    nib.save(nib.Nifti1Image(m.astype(np.uint8), axial), a_path)
    nib.save(nib.Nifti1Image(m.astype(np.uint8), turned), b_path)
    sa = toposlice.load(a_path, coordinates="ras")
    sb = toposlice.load(b_path, coordinates="ras")
    assert "frame" not in sa.source and "frame" in sb.source
    assert len(sa) == len(sb) and sb.source["slice_spacing"] == pytest.approx(2.5)
    np.testing.assert_allclose(stack_frame(sb)[0][:, 2], rot[:, 2], atol=1e-12)  # normal: the slicing axis
    ra, rb = toposlice.reconstruct(sa), toposlice.reconstruct(sb)
    assert ra.report.ok and rb.report.ok and rb.report.genus == 0
    assert rb.volume == pytest.approx(ra.volume, rel=2e-3)
    assert rb.volume == pytest.approx(m.sum() * 1.1 * 0.9 * 2.5, rel=0.02)
    np.testing.assert_allclose(centroid(rb.vertices, rb.faces), rot @ centroid(ra.vertices, ra.faces), atol=0.05)
    world_centre = turned[:3, :3] @ np.array([20.0, 17.0, 10.0]) + turned[:3, 3]
    np.testing.assert_allclose(centroid(rb.vertices, rb.faces), world_centre, atol=0.2)
    # every traced point is on its plane, in patient coordinates
    assert on_planes(rb, sb) >= sum(len(c) for s in sb.slices for c in s.contours)


def test_tilted_gantry_volume_keeps_axial_planes():
    """A sheared affine (the slices step sideways, as on a tilted gantry): the planes are still
    axial, so no frame, and the volume is the sheared one."""
    from toposlice.io.labels import stack_from_volume

    m = ellipsoid()
    aff = np.diag([1.0, 1.0, 2.0, 1.0])
    aff[1, 2] = 0.6  # each slice is 0.6 mm further along y
    st = stack_from_volume(m, aff)
    assert "frame" not in st.source and st.source["slice_spacing"] == pytest.approx(2.0)
    r = toposlice.reconstruct(st)
    assert r.report.ok and r.volume == pytest.approx(m.sum() * 2.0, rel=0.02)


def test_frame_is_a_rotation_with_the_normal_last():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = rng.normal(size=3)
        r = plane_frame(n)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_allclose(r[:, 2], n / np.linalg.norm(n), atol=1e-12)
    with pytest.raises(ValueError):
        plane_frame([0.0, 0.0, 0.0])


# -- RTSTRUCT ----------------------------------------------------------------------------------------
def turned_rtstruct(src, out, rot, decimals=None, only=None):
    """The RTSTRUCT with its contour points rotated (``only``: the indices of the Contour
    Sequence items of the first ROI with contours to rotate; the rest stay)."""
    pydicom = pytest.importorskip("pydicom")
    ds = pydicom.dcmread(src)
    first = True
    for rc in ds.ROIContourSequence:
        items = list(getattr(rc, "ContourSequence", []) or [])
        for k, it in enumerate(items):
            if only is not None and not (first and k in only):
                continue
            p = np.array([float(v) for v in it.ContourData]).reshape(-1, 3) @ rot.T
            it.ContourData = [f"{v:.{decimals}f}" for v in p.ravel()] if decimals is not None else p.ravel().tolist()
        first = first and not items
    ds.save_as(out)
    return out


@pytest.mark.parametrize("name,decimals", [("sagittal", None), ("coronal", 3), ("oblique", 2)])
def test_rotated_rtstruct_gives_the_axial_mesh_rotated(tmp_path, capsys, name, decimals):
    src = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    rot = ROTATIONS[name]
    f = turned_rtstruct(src, tmp_path / f"{name}.dcm", rot, decimals)
    sa, sb = toposlice.load(src, structure="Heart"), toposlice.load(f, structure="Heart")
    assert len(sa) == len(sb) and "frame" in sb.source
    np.testing.assert_allclose(sb.source["plane_normal"], rot[:, 2] * np.sign(rot[np.argmax(np.abs(rot[:, 2])), 2]),
                               atol=1e-4)
    ra, rb = toposlice.reconstruct(sa), toposlice.reconstruct(sb)
    assert rb.report.ok and rb.report.components == ra.report.components and rb.report.genus == ra.report.genus
    assert rb.volume == pytest.approx(ra.volume, rel=1e-3)
    np.testing.assert_allclose(centroid(rb.vertices, rb.faces), rot @ centroid(ra.vertices, ra.faces), atol=0.1)
    # the listing counts planes along the planes' normal
    assert [(i.name, i.slices) for i in toposlice.io.list_structures(f)] == \
        [(i.name, i.slices) for i in toposlice.io.list_structures(src)]
    # the CLI writes the mesh in patient coordinates
    out = tmp_path / "heart.stl"
    code, text, err = cli(capsys, "reconstruct", f, "--structure", "Heart", "-o", out)
    assert code == 0 and "closed, oriented, manifold" in text, err
    trimesh = pytest.importorskip("trimesh")
    written = trimesh.load(out)
    np.testing.assert_allclose(written.bounds, np.array([rb.vertices.min(0), rb.vertices.max(0)]), atol=1e-3)
    code, text, _ = cli(capsys, "info", f, "--structure", "Heart")
    assert code == 0 and "planes not axial" in text


def test_single_oblique_plane_is_a_slab_along_its_normal(tmp_path):
    src = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    f = turned_rtstruct(src, tmp_path / "obl.dcm", ROTATIONS["oblique"], 2)
    st = toposlice.load(f, structure="Heart")
    one = toposlice.ContourStack([st.slices[len(st) // 2]], units="mm", source=st.source)
    r = toposlice.reconstruct(one, thickness=3.0, end_caps="flat", smoothing="none")
    assert r.report.ok and r.volume == pytest.approx(3.0 * one.slices[0].material_area(), rel=1e-9)
    h = r.vertices @ stack_frame(st)[0][:, 2]
    assert np.ptp(h) == pytest.approx(3.0, abs=1e-9)


def test_contours_on_planes_that_are_not_parallel_are_refused(tmp_path, capsys):
    src = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    f = turned_rtstruct(src, tmp_path / "mixed.dcm", ROTATIONS["oblique"], only={0, 1, 2})
    structure = toposlice.io.list_structures(src)[0].name  # the first ROI with contours
    with pytest.raises(ContourError, match="Contour Sequence item"):
        toposlice.load(f, structure=structure)
    code, _, err = cli(capsys, "info", f, "--structure", structure)
    assert code == 2 and "Contour Sequence item" in err and len(err.strip().splitlines()) == 1


def test_frame_survives_json_and_a_bad_frame_is_refused(tmp_path, capsys):
    src = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    f = turned_rtstruct(src, tmp_path / "obl.dcm", ROTATIONS["oblique"], 2)
    st = toposlice.load(f, structure="Heart")
    j = tmp_path / "heart.json"
    code, _, _ = cli(capsys, "convert", f, "--structure", "Heart", "-o", j)
    assert code == 0
    back = toposlice.load(j)
    assert back.source["frame"] == st.source["frame"]
    np.testing.assert_array_equal(toposlice.reconstruct(back).vertices, toposlice.reconstruct(st).vertices)
    doc = json.loads(j.read_text())
    doc["source"]["frame"][0][0] = 2.0  # not a rotation
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="frame"):
        toposlice.load(bad)
    code, _, err = cli(capsys, "reconstruct", bad, "-o", tmp_path / "bad.stl")
    assert code == 2 and "frame" in err and not (tmp_path / "bad.stl").exists()


# -- DICOM SEG ----------------------------------------------------------------------------------------
def ct_series(shape, spacing, rot, origin):
    """Blank CT slices (pydicom datasets) on the planes of ``rot`` (columns: row direction,
    column direction, normal)."""
    pytest.importorskip("pydicom")
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid

    study, series, frame = generate_uid(), generate_uid(), generate_uid()
    nz, ny, nx = shape
    out = []
    for k in range(nz):
        ds = Dataset()
        ds.file_meta = FileMetaDataset()
        ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds.file_meta.MediaStorageSOPClassUID = CTImageStorage
        ds.SOPClassUID, ds.SOPInstanceUID = CTImageStorage, generate_uid()
        ds.file_meta.MediaStorageSOPInstanceUID = ds.SOPInstanceUID
        ds.StudyInstanceUID, ds.SeriesInstanceUID, ds.FrameOfReferenceUID = study, series, frame
        ds.PatientName, ds.PatientID, ds.PatientBirthDate, ds.PatientSex = "Phantom^Test", "P1", "", "O"
        ds.StudyDate, ds.StudyTime, ds.AccessionNumber, ds.ReferringPhysicianName = "20260101", "000000", "", ""
        ds.StudyID, ds.SeriesNumber, ds.InstanceNumber, ds.Modality = "1", 1, k + 1, "CT"
        ds.Manufacturer, ds.PositionReferenceIndicator = "toposlice", ""
        ds.Rows, ds.Columns = ny, nx
        ds.PixelSpacing, ds.SliceThickness = [spacing[1], spacing[2]], spacing[0]
        ds.ImageOrientationPatient = [float(v) for v in (*rot[:, 0], *rot[:, 1])]
        ds.ImagePositionPatient = [float(v) for v in np.asarray(origin) + rot[:, 2] * spacing[0] * k]
        ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleIntercept, ds.RescaleSlope = 0, 1
        ds.PixelData = np.zeros((ny, nx), np.int16).tobytes()
        out.append(ds)
    return out


def write_seg(path, masks, labels, rot, spacing=(2.0, 0.8, 0.8), origin=(-10.0, 20.0, 30.0), fractional=False):
    hd = pytest.importorskip("highdicom")
    from pydicom.uid import generate_uid

    shape = masks[0].shape
    cts = ct_series(shape, spacing, rot, origin)
    algo = hd.AlgorithmIdentificationSequence(name="test", version="1",
                                              family=hd.sr.CodedConcept("123109", "DCM", "Manual Processing"))
    descs = [hd.seg.SegmentDescription(
        segment_number=i + 1, segment_label=lab,
        segmented_property_category=hd.sr.CodedConcept("91723000", "SCT", "Anatomical Structure"),
        segmented_property_type=hd.sr.CodedConcept("10200004", "SCT", "Liver"),
        algorithm_type=hd.seg.SegmentAlgorithmTypeValues.SEMIAUTOMATIC, algorithm_identification=algo)
        for i, lab in enumerate(labels)]
    arr = np.stack(masks, axis=-1).astype(np.float32 if fractional else np.uint8)
    kind = hd.seg.SegmentationTypeValues.FRACTIONAL if fractional else hd.seg.SegmentationTypeValues.BINARY
    seg = hd.seg.Segmentation(source_images=cts, pixel_array=arr, segmentation_type=kind, segment_descriptions=descs,
                              series_instance_uid=generate_uid(), series_number=2, sop_instance_uid=generate_uid(),
                              instance_number=1, manufacturer="toposlice", manufacturer_model_name="test",
                              software_versions="0", device_serial_number="0")
    seg.save_as(path)
    return path


@pytest.mark.parametrize("name", ["axial", "oblique"])
def test_dicom_seg_segments_reconstruct_in_patient_coordinates(tmp_path, capsys, name):
    rot = np.eye(3) if name == "axial" else ROTATIONS["oblique"]
    big = ellipsoid(shape=(20, 40, 48), centre=(10, 20, 24), radii=(7, 12, 15))
    small = ellipsoid(shape=(20, 40, 48), centre=(10, 20, 8), radii=(3, 3, 3))
    f = write_seg(tmp_path / "seg.dcm", [big, small], ["Liver", "Lesion"], rot)
    assert toposlice.io.detect_format(f) == "seg"
    code, text, _ = cli(capsys, "info", f)
    assert code == 0 and "2 segments" in text and "Liver" in text and "Lesion" in text
    st = toposlice.load(f, label=1)
    assert st.source["structure"] == "Liver" and st.source["format"] == "seg"
    assert ("frame" in st.source) == (name == "oblique")
    r = toposlice.reconstruct(st)
    assert r.report.ok and r.report.genus == 0
    assert r.volume == pytest.approx(big.sum() * 2.0 * 0.8 * 0.8, rel=0.02)
    # the voxel (k, j, i) of the CT is at origin + k*2 normal + j*0.8 column + i*0.8 row
    centre = np.array([-10.0, 20.0, 30.0]) + rot @ np.array([24 * 0.8, 20 * 0.8, 10 * 2.0])
    np.testing.assert_allclose(centroid(r.vertices, r.faces), centre, atol=0.2)
    by_name = toposlice.load(f, structure="lesion")
    assert by_name.source["label"] == 2
    out = tmp_path / "lesion.stl"
    code, text, err = cli(capsys, "reconstruct", f, "--structure", "Lesion", "-o", out)
    assert code == 0 and out.exists(), err


def test_fractional_seg_is_inside_from_one_half(tmp_path):
    big = ellipsoid(shape=(20, 40, 48), centre=(10, 20, 24), radii=(7, 12, 15))
    f = write_seg(tmp_path / "frac.dcm", [big * 0.8], ["Liver"], np.eye(3), fractional=True)
    r = toposlice.reconstruct(toposlice.load(f))
    assert r.report.ok and r.volume == pytest.approx(big.sum() * 2.0 * 0.8 * 0.8, rel=0.02)


def test_seg_mistakes_exit_2_with_one_line(tmp_path, capsys):
    big = ellipsoid(shape=(20, 40, 48), centre=(10, 20, 24), radii=(7, 12, 15))
    f = write_seg(tmp_path / "seg.dcm", [big, big], ["A", "B"], np.eye(3))
    for args, words in [(["--label", "3"], "no segment number 3"), (["--structure", "C"], "no segment labelled"),
                        ([], "--label N"), (["--every", "0"], "--every")]:
        code, _, err = cli(capsys, "reconstruct", f, *args, "-o", tmp_path / "x.stl")
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1, (args, err)
        assert not (tmp_path / "x.stl").exists()
    rt = shared_file("rtstruct", "dicompyler-breast-rtss.dcm")
    code, _, err = cli(capsys, "info", rt, "--format", "seg")
    assert code == 2 and "not a DICOM Segmentation" in err
    broken = tmp_path / "broken.dcm"
    broken.write_bytes(f.read_bytes()[:4000])
    code, _, err = cli(capsys, "info", broken, "--label", "1")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
