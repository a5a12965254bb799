"""Voxel masks (issue 14 item 3): the core's winding-number voxeliser against analytic and
brute-force oracles, image grids read from NIfTI / NRRD / DICOM series, masks on a CT's grid
against the planning system's volumes, and the command's options."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import toposlice
from toposlice.cli import main
from toposlice.errors import ArgumentError, FormatError, LimitError
from toposlice.mesh.voxelize import ImageGrid, mask_on_grid, voxel_mask, write_mask
from conftest import shared_file

BREAST = ("rtstruct", "dicompyler-breast-rtss.dcm")


def icosphere(r=1.0, subdivisions=4):
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=r)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def centres(grid):
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in grid.shape], indexing="ij"), axis=-1).reshape(-1, 3)
    return (grid.affine[:3, :3] @ idx.T).T + grid.origin


def test_sphere_volume_and_centres_on_an_oblique_grid():
    v, f = icosphere(10.0)
    inner = 10.0 * np.cos(np.arctan(1 / 16)) ** 2  # well inside the polyhedron's faces
    for d in (np.eye(3), rotation([1, 2, 3], 0.7)):
        grid = ImageGrid(origin=d @ [-11.3, -11.1, -10.9], spacing=(0.5, 0.6, 0.7), direction=d, shape=(46, 39, 33))
        m = mask_on_grid(v, f, grid)
        assert m.dtype == bool and m.shape == grid.shape
        r = np.linalg.norm(centres(grid), axis=1).reshape(grid.shape)
        assert m[r < inner - 0.05].all() and not m[r > 10.0 + 1e-9].any()
        assert m.sum() * grid.voxel_volume == pytest.approx(4 / 3 * np.pi * 1000, rel=0.01)


def test_cavities_stay_empty_and_components_are_united():
    v, f = icosphere(5.0)
    vi, fi = icosphere(2.0)
    grid = ImageGrid.covering(v, 0.25)
    hollow = mask_on_grid(np.vstack([v, vi]), np.vstack([f, fi[:, ::-1] + len(v)]), grid)
    r = np.linalg.norm(centres(grid), axis=1).reshape(grid.shape)
    assert not hollow[r < 1.9].any() and hollow[(r > 2.1) & (r < 4.8)].all()
    # two overlapping balls (both outward): their union, not an even-odd hole where they meet
    both = mask_on_grid(np.vstack([v, v + [3.0, 0, 0]]), np.vstack([f, f + len(v)]),
                        ImageGrid.covering(np.vstack([v, v + [3.0, 0, 0]]), 0.25))
    g2 = ImageGrid.covering(np.vstack([v, v + [3.0, 0, 0]]), 0.25)
    p = centres(g2)
    inside = (np.linalg.norm(p, axis=1) < 4.8) | (np.linalg.norm(p - [3.0, 0, 0], axis=1) < 4.8)
    assert both.reshape(-1)[inside].all()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-5, 5, allow_nan=False)] * 3), min_size=5, max_size=20, unique=True),
       st.floats(0.2, 1.0), st.floats(0, 3.0))
def test_convex_hulls_against_their_half_spaces(points, spacing, angle):
    """Brute-force oracle: a voxel centre of a convex hull's mask is inside every face's
    half-space, and every centre strictly inside all of them (by a margin) is in the mask."""
    scipy_spatial = pytest.importorskip("scipy.spatial")
    p = np.array(points)
    try:
        hull = scipy_spatial.ConvexHull(p)
    except Exception:
        return  # flat: no hull
    if hull.volume < 1e-3:
        return
    v, f = p, hull.simplices.copy()
    c = p[hull.vertices].mean(axis=0)
    for k, t in enumerate(f):  # outward
        if np.dot(np.cross(v[t[1]] - v[t[0]], v[t[2]] - v[t[0]]), v[t[0]] - c) < 0:
            f[k] = t[[0, 2, 1]]
    d = rotation([1, -1, 2], angle)
    grid = ImageGrid(origin=d @ [-6, -6, -6], spacing=spacing, direction=d, shape=[int(12 / spacing) + 1] * 3)
    m = mask_on_grid(v, f, grid).reshape(-1)
    eq = hull.equations  # a . x + b <= 0 inside
    s = centres(grid) @ eq[:, :3].T + eq[:, 3]
    assert not m[(s > 1e-9).any(axis=1)].any()
    assert m[(s < -1e-9).all(axis=1)].all()


def test_bad_grids_and_meshes():
    v, f = icosphere(1.0, 1)
    with pytest.raises(ArgumentError):
        ImageGrid(origin=(0, 0), spacing=1, direction=np.eye(3), shape=(2, 2, 2))
    with pytest.raises(ArgumentError):
        ImageGrid(origin=(0, 0, 0), spacing=(1, 0, 1), direction=np.eye(3), shape=(2, 2, 2))
    with pytest.raises(ArgumentError):
        ImageGrid(origin=(0, 0, 0), spacing=1, direction=np.zeros((3, 3)), shape=(2, 2, 2))
    with pytest.raises(ArgumentError):
        ImageGrid(origin=(0, 0, 0), spacing=1, direction=np.eye(3), shape=(2, -1, 2))
    with pytest.raises(LimitError):
        mask_on_grid(v, f, ImageGrid(origin=(0, 0, 0), spacing=1, direction=np.eye(3), shape=(10**4, 10**4, 10**4)))
    with pytest.raises(ArgumentError):
        mask_on_grid(v, f, "grid")
    with pytest.raises(ArgumentError, match="does not exist"):
        mask_on_grid(v, np.array([[0, 1, 10**6]]), ImageGrid.covering(v, 0.5))
    with pytest.raises(ArgumentError):
        voxel_mask(np.zeros((0, 3)), np.zeros((0, 3), int), 1.0)
    # an empty grid is an empty mask
    assert mask_on_grid(v, f, ImageGrid(origin=(0, 0, 0), spacing=1, direction=np.eye(3), shape=(0, 3, 3))).shape == (0, 3, 3)


def test_mask_files_keep_the_grid(tmp_path):
    pytest.importorskip("nibabel")
    pytest.importorskip("SimpleITK")
    from toposlice.io.reference import read_grid

    v, f = icosphere(3.0, 2)
    d = rotation([0, 0, 1], 0.3)
    grid = ImageGrid(origin=(-4, -4, -4), spacing=(0.5, 0.4, 0.6), direction=d, shape=(20, 22, 15))
    m = mask_on_grid(v, f, grid)
    for name in ("m.nii.gz", "m.nii", "m.nrrd", "m.mha"):
        write_mask(tmp_path / name, m, grid=grid)
        back = read_grid(tmp_path / name)
        assert back.shape == grid.shape
        assert np.allclose(back.affine, grid.affine, atol=1e-5), name
    with pytest.raises(toposlice.ToposliceError, match="a mask is written as"):
        write_mask(tmp_path / "m.png", m, grid=grid)
    with pytest.raises(ArgumentError, match="shape"):
        write_mask(tmp_path / "m.nii", m[:-1], grid=grid)


def _write_series(folder, z, *, uid="1.2.3", spacing=(0.8, 0.7), size=(6, 5), shift=0.0):
    pydicom = pytest.importorskip("pydicom")
    from pydicom.dataset import FileDataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    folder.mkdir(exist_ok=True)
    for n, zz in enumerate(z):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.2"
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = FileDataset(str(folder / f"{uid}-{n}.dcm"), {}, file_meta=meta, preamble=b"\0" * 128)
        ds.Modality = "CT"
        ds.SeriesInstanceUID = uid
        ds.ImagePositionPatient = [-10.0 + shift * n, -20.0, float(zz)]
        ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
        ds.PixelSpacing = list(spacing)
        ds.Rows, ds.Columns = size[1], size[0]
        ds.save_as(folder / f"{uid}-{n}.dcm", enforce_file_format=True)
    (folder / "notes.txt").write_text("not DICOM")


def test_dicom_series_grid(tmp_path):
    from toposlice.io.reference import read_grid

    _write_series(tmp_path / "ct", [5.0, 2.5, 0.0, 7.5])  # out of order on disk
    g = read_grid(tmp_path / "ct")
    assert g.shape == (6, 5, 4)
    assert np.allclose(g.spacing, [0.7, 0.8, 2.5]) and np.allclose(g.origin, [-10, -20, 0])
    assert np.allclose(g.direction, np.eye(3))
    _write_series(tmp_path / "tilt", [0.0, 2.0, 4.0], shift=0.5)  # a gantry tilt shears the grid
    gt = read_grid(tmp_path / "tilt")
    assert np.allclose(gt.affine[:3, 2], [0.5, 0.0, 2.0])
    _write_series(tmp_path / "uneven", [0.0, 2.5, 7.5])
    with pytest.raises(FormatError, match="not evenly spaced"):
        read_grid(tmp_path / "uneven")
    _write_series(tmp_path / "two", [0.0, 2.5], uid="1.2.3")
    _write_series(tmp_path / "two", [0.0, 2.5], uid="1.2.4")
    with pytest.raises(FormatError, match="2 image series"):
        read_grid(tmp_path / "two")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FormatError, match="no DICOM image slices"):
        read_grid(tmp_path / "empty")
    with pytest.raises(FormatError, match="no such reference"):
        read_grid(tmp_path / "missing.nii.gz")
    (tmp_path / "x.png").write_bytes(b"png")
    with pytest.raises(FormatError, match="unknown reference image"):
        read_grid(tmp_path / "x.png")
    (tmp_path / "bad.nii.gz").write_bytes(b"not nifti")
    with pytest.raises(FormatError, match="not a readable NIfTI"):
        read_grid(tmp_path / "bad.nii.gz")


def test_ibsi_mask_on_its_ct_grid_matches_the_reference_mask():
    """The IBSI sarcoma: our mask on the grid of the reference mask (the CT's grid) against
    that mask: the same voxels but a handful, the volume within 0.1%."""
    nib = pytest.importorskip("nibabel")
    from toposlice.io.reference import read_grid

    ref_path = shared_file("rtstruct", "ibsi-sts013-ct-mask.nii.gz")
    st = toposlice.load(shared_file("rtstruct", "ibsi-sts013-ct-rs.dcm"), structure="GTV_Mass_CT")
    grid = read_grid(ref_path)
    m = toposlice.reconstruct(st).mask_on(grid)
    ref = np.asarray(nib.load(ref_path).dataobj) > 0
    assert m.shape == ref.shape
    assert 2 * (m & ref).sum() / (m.sum() + ref.sum()) > 0.999
    assert m.sum() == pytest.approx(ref.sum(), rel=1e-3)


@pytest.mark.parametrize("name, planning_cc", [("Lt Lung", 2008.95), ("Heart", 437.46)])
def test_breast_masks_on_a_ct_grid_agree_with_the_planning_volumes(name, planning_cc):
    """No CT comes with the breast plan: a CT's grid is made as a planning CT has it, 512 x 512
    over a 50 cm field, one image on each contour plane."""
    st = toposlice.load(shared_file(*BREAST), structure=name)
    r = toposlice.reconstruct(st)
    z = st.z
    dz = float(np.median(np.diff(z)))
    grid = ImageGrid(origin=(-250.0, -250.0 - 100.0, z[0] - 4 * dz), spacing=(500 / 512, 500 / 512, dz),
                     direction=np.eye(3), shape=(512, 512, len(z) + 8))
    m = r.mask_on(grid)
    assert m.sum() * grid.voxel_volume / 1000 == pytest.approx(planning_cc, rel=0.02)


def test_command_writes_the_mask_on_the_reference_grid(tmp_path, capsys):
    nib = pytest.importorskip("nibabel")
    rs = shared_file("rtstruct", "ibsi-sts013-ct-rs.dcm")
    ref = shared_file("rtstruct", "ibsi-sts013-ct-mask.nii.gz")
    out = tmp_path / "gtv.nii.gz"
    assert main(["reconstruct", str(rs), "--structure", "GTV_Mass_CT", "-o", str(tmp_path / "gtv.stl"),
                 "--mask", str(out), "--reference", str(ref)]) == 0
    assert "the grid of" in capsys.readouterr().out
    a, b = nib.load(out), nib.load(ref)
    assert a.shape == b.shape and np.allclose(a.affine, b.affine, atol=1e-4)
    # the options that do not go together, and a bad reference, exit 2 before any work
    for argv, msg in ((["--reference", str(ref)], "give --mask"),
                      (["--mask", str(out), "--reference", str(ref), "--voxel", "2"], "give one of them"),
                      (["--mask", str(out), "--reference", str(tmp_path)], "no DICOM image slices"),
                      (["--mask", str(tmp_path / "m.png")], "must end in")):
        try:
            code = main(["reconstruct", str(rs), "--structure", "GTV_Mass_CT", "-o", str(tmp_path / "x.stl"), *argv])
        except SystemExit as e:  # argparse's own checks
            code = e.code
        assert code == 2
        assert msg in capsys.readouterr().err
        assert not (tmp_path / "x.stl").exists()
