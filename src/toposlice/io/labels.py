"""Label volumes: NIfTI through nibabel, NRRD/MHA/MHD and other ITK formats through SimpleITK.

Each axial slice of the volume that holds the chosen label gives one slice of the stack; its
contours are the boundaries of the label's pixels, traced by marching squares
(:func:`skimage.measure.find_contours` at level 0.5 of the label mask) and mapped to physical
coordinates. Holes come out as separate contours and are nested by the contour tree.

Coordinates are patient coordinates in mm. With ``coordinates="lps"`` (the default, as DICOM
and ITK) a NIfTI file's RAS world coordinates are turned into LPS (x and y negated), so that
a mask and the RTSTRUCT it was made from agree; ``"ras"`` keeps NIfTI's convention.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import FormatError
from ..stack import ContourStack
from ._common import require

__all__ = ["load", "stack_from_volume"]

ITK_EXT = (".nrrd", ".nhdr", ".mha", ".mhd")


def _read_nifti(p: str):
    nib = require("nibabel", purpose="reading NIfTI label volumes", extra="nifti")
    try:
        img = nib.load(p)
        data = np.asanyarray(img.dataobj)
    except Exception as e:
        raise FormatError(f"{p}: not a readable NIfTI file: {e}") from None
    affine = np.array(img.affine, dtype=np.float64)
    return data, affine, "ras"


def _read_itk(p: str):
    sitk = require("SimpleITK", purpose="reading NRRD/MHA/MHD volumes", extra="itk")
    try:
        img = sitk.ReadImage(p)
    except Exception as e:
        raise FormatError(f"{p}: not a readable ITK image: {e}") from None
    if img.GetDimension() != 3:
        raise FormatError(f"{p}: a {img.GetDimension()}-D image; a label volume must be 3-D")
    data = np.transpose(sitk.GetArrayFromImage(img), (2, 1, 0))  # to [i, j, k] = [x, y, z] index
    direction = np.array(img.GetDirection(), dtype=np.float64).reshape(3, 3)
    spacing = np.array(img.GetSpacing(), dtype=np.float64)
    affine = np.eye(4)
    affine[:3, :3] = direction * spacing
    affine[:3, 3] = img.GetOrigin()
    return data, affine, "lps"


def load(path, *, label=None, level=None, inside="above", every: int = 1, axis: int = 2,
         coordinates: str = "lps", repair: bool = False) -> ContourStack:
    """Read a label volume as a contour stack.

    Parameters
    ----------
    path : str or os.PathLike
        ``.nii``/``.nii.gz`` (nibabel) or ``.nrrd``/``.mha``/``.mhd`` (SimpleITK).
    label : int, optional
        The label to contour. Default: the only nonzero label (an error when there are several).
    level : float, optional
        Instead of a label, contour a continuous volume (e.g. a level set) at this value.
    inside : {"above", "below"}, optional
        With ``level``: whether the object is where the volume is above or below it.
    every : int, optional
        Keep every ``every``-th slice (counted from the first slice that holds the object), to
        simulate sparse sampling.
    axis : int, optional
        The volume axis along which to slice; it must map onto the world z axis.
    coordinates : {"lps", "ras"}, optional
        Patient coordinate convention of the output.

    Returns
    -------
    ContourStack
        Slices from the first to the last that hold the object (empty slices in between kept).
    """
    p = os.fspath(path)
    if coordinates not in ("lps", "ras"):
        raise ValueError(f"coordinates must be 'lps' or 'ras', got {coordinates!r}")
    if inside not in ("above", "below"):
        raise ValueError(f"inside must be 'above' or 'below', got {inside!r}")
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"every must be a positive integer, got {every!r}")
    low = p.lower()
    if low.endswith((".nii", ".nii.gz")):
        data, affine, frame = _read_nifti(p)
    elif low.endswith(ITK_EXT):
        data, affine, frame = _read_itk(p)
    else:
        raise FormatError(f"{p}: not a label volume extension (.nii, .nii.gz, {', '.join(ITK_EXT)})")
    if frame != coordinates:
        affine = np.diag([-1.0, -1.0, 1.0, 1.0]) @ affine
    source = {"path": p, "format": "labels", "coordinates": coordinates}
    if level is None:
        values = np.unique(data)
        nonzero = [v for v in values.tolist() if v != 0]
        if label is None:
            if len(nonzero) != 1:
                shown = ", ".join(map(str, nonzero[:20])) + (" ..." if len(nonzero) > 20 else "")
                raise FormatError(f"{p}: holds {len(nonzero)} labels ({shown}); choose one with label=N")
            label = nonzero[0]
        elif label not in nonzero:
            raise FormatError(f"{p}: no voxel has label {label}; labels present: {nonzero[:20]}")
        mask = data == label
        source["label"] = label if not isinstance(label, np.generic) else label.item()
    else:
        mask = data >= level if inside == "above" else data <= level
        source["level"] = float(level)
    return stack_from_volume(mask, affine, every=every, axis=axis, source=source)


def stack_from_volume(mask: np.ndarray, affine: np.ndarray, *, every: int = 1, axis: int = 2,
                      source: dict | None = None) -> ContourStack:
    """Contours of a boolean volume, slice by slice along ``axis``.

    Parameters
    ----------
    mask : (I, J, K) bool
        The object.
    affine : (4, 4) float64
        Index ``(i, j, k, 1)`` to world coordinates; the slicing axis must map onto world z and
        the other two into the xy plane.
    """
    measure = require("skimage.measure", purpose="tracing contours in label volumes", extra="nifti")
    src = dict(source or {})
    p = src.get("path", "<volume>")
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 3:
        raise FormatError(f"{p}: expected a 3-D volume, got {mask.ndim}-D")
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
    others = [a for a in range(3) if a != axis]
    m = affine[:3, :3]
    normal = m[:, axis]
    if np.linalg.norm(m[2, others]) > 1e-6 * np.linalg.norm(m) or np.linalg.norm(normal[:2]) > 1e-6 * np.linalg.norm(normal):
        raise FormatError(f"{p}: slices along axis {axis} are not axial planes of the world frame; "
                          "oblique volumes are not supported")
    vol = np.moveaxis(mask, axis, 2)
    occupied = np.nonzero(vol.any(axis=(0, 1)))[0]
    if len(occupied) == 0:
        raise FormatError(f"{p}: the object is empty")
    ks = list(range(int(occupied[0]), int(occupied[-1]) + 1, every))
    slices = []
    for k in ks:
        plane = np.pad(vol[:, :, k], 1).astype(np.float64)
        contours = []
        for c in measure.find_contours(plane, 0.5):
            idx = np.zeros((len(c), 4))
            idx[:, others[0]] = c[:, 0] - 1.0
            idx[:, others[1]] = c[:, 1] - 1.0
            idx[:, axis] = k
            idx[:, 3] = 1.0
            world = idx @ affine.T
            contours.append(world[:, :2])
        z = float((affine @ np.array([*(0, 0, 0)[:axis], k, *(0, 0, 0)[axis + 1:], 1.0]))[2]) if axis == 2 else \
            float((affine @ _unit(axis, k))[2])
        slices.append((z, contours))
    src.setdefault("every", every)
    src.setdefault("slice_spacing", float(np.linalg.norm(normal)) * every)
    return ContourStack.from_slices(slices, units="mm", source=src)


def _unit(axis: int, k: int) -> np.ndarray:
    v = np.array([0.0, 0.0, 0.0, 1.0])
    v[axis] = k
    return v
