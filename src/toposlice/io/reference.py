"""The voxel grid of a reference image (a CT or MR), for masks on the image's own grid.

:func:`read_grid` reads only the geometry (no pixel data is decoded where the format allows):

==========================  =====================  ==========================================
reference                   needs                  geometry from
==========================  =====================  ==========================================
``.nii``, ``.nii.gz``       ``nibabel``            the affine (RAS, turned into LPS)
``.nrrd``, ``.mha``,        ``SimpleITK``          origin, spacing, direction (LPS)
``.mhd``
a DICOM series folder       ``pydicom``            Image Position / Orientation (Patient),
                                                   Pixel Spacing, Rows, Columns of each file
==========================  =====================  ==========================================

The grid is in patient LPS coordinates, like the meshes of DICOM structure sets.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import FormatError
from ._common import require

__all__ = ["read_grid", "REFERENCE_FORMATS", "SLICE_SPACING_TOLERANCE"]

REFERENCE_FORMATS = (".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd")
#: The largest relative difference between the gaps of a DICOM series' slices (and between
#: the rows and columns' directions across files) for the series to be one regular grid.
SLICE_SPACING_TOLERANCE = 0.01


def read_grid(path):
    """The voxel grid of a reference image.

    Parameters
    ----------
    path : str or os.PathLike
        A NIfTI, NRRD or MetaImage file, or a folder holding one DICOM image series.

    Returns
    -------
    toposlice.mesh.voxelize.ImageGrid

    Raises
    ------
    FormatError
        No such file, an unknown kind of file, a folder with no image series or several, a
        series whose slices are not one regular grid.
    MissingDependencyError
        The format needs a package that is not installed.
    """
    from ..mesh.voxelize import ImageGrid

    p = os.fspath(path)
    if os.path.isdir(p):
        return _dicom_series(p)
    if not os.path.exists(p):
        raise FormatError(f"{p}: no such reference image")
    low = p.lower()
    if low.endswith((".nii", ".nii.gz")):
        nib = require("nibabel", purpose="reading NIfTI reference images", extra="nifti")
        try:
            img = nib.load(p)
            shape = img.shape
            aff = np.diag([-1.0, -1.0, 1.0, 1.0]) @ np.asarray(img.affine, dtype=np.float64)
        except Exception as e:  # nibabel raises many kinds
            raise FormatError(f"{p}: not a readable NIfTI image ({e})") from None
        if len(shape) < 3:
            raise FormatError(f"{p}: a reference image needs 3 dimensions, this one has {len(shape)}")
        sp = np.linalg.norm(aff[:3, :3], axis=0)
        if not (np.isfinite(sp).all() and (sp > 0).all()):
            raise FormatError(f"{p}: the image's affine is singular")
        return ImageGrid(origin=aff[:3, 3], spacing=sp, direction=aff[:3, :3] / sp, shape=tuple(shape[:3]))
    if low.endswith((".nrrd", ".nhdr", ".mha", ".mhd")):
        sitk = require("SimpleITK", purpose="reading NRRD and MetaImage reference images", extra="itk")
        r = sitk.ImageFileReader()
        r.SetFileName(p)
        try:
            r.ReadImageInformation()
        except RuntimeError as e:
            raise FormatError(f"{p}: not a readable image ({str(e).strip().splitlines()[-1]})") from None
        dim = r.GetDimension()
        if dim < 3:
            raise FormatError(f"{p}: a reference image needs 3 dimensions, this one has {dim}")
        d = np.array(r.GetDirection(), dtype=np.float64).reshape(dim, dim)[:3, :3]
        return ImageGrid(origin=r.GetOrigin()[:3], spacing=r.GetSpacing()[:3], direction=d, shape=r.GetSize()[:3])
    raise FormatError(f"{p}: unknown reference image; use a NIfTI, NRRD or MetaImage file "
                      f"({', '.join(REFERENCE_FORMATS)}) or a DICOM series folder")


def _dicom_series(folder: str):
    from ..mesh.voxelize import ImageGrid

    pydicom = require("pydicom", purpose="reading DICOM reference series", extra="dicom")
    series: dict = {}
    for name in sorted(os.listdir(folder)):
        f = os.path.join(folder, name)
        if not os.path.isfile(f):
            continue
        try:
            ds = pydicom.dcmread(f, stop_before_pixels=True,
                                 specific_tags=["SeriesInstanceUID", "ImagePositionPatient", "ImageOrientationPatient",
                                                "PixelSpacing", "Rows", "Columns", "Modality"])
        except Exception:  # not a DICOM file: skipped, as a folder often holds others
            continue
        if not all(hasattr(ds, t) for t in ("ImagePositionPatient", "ImageOrientationPatient", "PixelSpacing",
                                            "Rows", "Columns")):
            continue  # not an image slice (e.g. the structure set itself)
        series.setdefault(str(getattr(ds, "SeriesInstanceUID", "")), []).append((f, ds))
    if not series:
        raise FormatError(f"{folder}: no DICOM image slices in this folder")
    if len(series) > 1:
        desc = ", ".join(f"{uid or '(no UID)'} ({len(v)} files)" for uid, v in series.items())
        raise FormatError(f"{folder}: holds {len(series)} image series ({desc}); give a folder with one")
    files = next(iter(series.values()))
    try:
        iop = np.array([[float(x) for x in ds.ImageOrientationPatient] for _, ds in files])
        ipp = np.array([[float(x) for x in ds.ImagePositionPatient] for _, ds in files])
        ps = np.array([[float(x) for x in ds.PixelSpacing] for _, ds in files])
        rc = {(int(ds.Rows), int(ds.Columns)) for _, ds in files}
    except (TypeError, ValueError):
        raise FormatError(f"{folder}: a slice's position, orientation or pixel spacing is not numeric") from None
    if iop.shape[1] != 6 or ipp.shape[1] != 3 or ps.shape[1] != 2:
        raise FormatError(f"{folder}: a slice's position, orientation or pixel spacing has the wrong length")
    tol = SLICE_SPACING_TOLERANCE
    if np.abs(iop - iop[0]).max() > tol * 0.1 or np.abs(ps - ps[0]).max() > tol * ps[0].min() or len(rc) != 1:
        raise FormatError(f"{folder}: the slices differ in orientation, pixel spacing or size; not one grid")
    row, col = iop[0, :3], iop[0, 3:]
    if abs(np.linalg.norm(row) - 1) > tol or abs(np.linalg.norm(col) - 1) > tol or abs(row @ col) > tol:
        raise FormatError(f"{folder}: Image Orientation (Patient) is not two orthonormal directions")
    normal = np.cross(row, col)
    order = np.argsort(ipp @ normal)
    ipp = ipp[order]
    depth = ipp @ normal
    gaps = np.diff(depth)
    if len(ipp) > 1:
        if gaps.min() <= 0:
            dup = files[order[int(np.argmin(gaps)) + 1]][0]
            raise FormatError(f"{folder}: two slices at the same position ({os.path.basename(dup)})")
        if gaps.max() - gaps.min() > tol * gaps.mean():
            raise FormatError(f"{folder}: the slices are not evenly spaced (gaps from {gaps.min():.4g} to "
                              f"{gaps.max():.4g} mm); a mask needs one regular grid")
        step = ipp[-1] - ipp[0]
        dz = float(np.linalg.norm(step)) / (len(ipp) - 1)
        third = step / np.linalg.norm(step)  # along the slices' offsets (a gantry tilt shears)
    else:
        dz, third = 1.0, normal
    rows, cols = next(iter(rc))
    # axis 0 runs along a row (the columns' index), axis 1 down the rows; PixelSpacing is
    # (between rows, between columns)
    d = np.stack([row, col, third], axis=1)
    return ImageGrid(origin=ipp[0], spacing=(ps[0, 1], ps[0, 0], dz), direction=d, shape=(cols, rows, len(ipp)))
