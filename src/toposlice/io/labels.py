"""Label volumes: NIfTI through nibabel, NRRD/MHA/MHD and other ITK formats through SimpleITK.

Each slice of the volume (along ``axis``, the last by default) that holds the chosen label gives
one slice of the stack; its
contours are the boundaries of the label's pixels, traced by marching squares
(:func:`skimage.measure.find_contours` at level 0.5 of the label mask) and mapped to physical
coordinates. Holes come out as separate contours and are nested by the contour tree.
Slices that are not axial planes of the patient (sagittal, coronal or oblique volumes) are
traced in the planes' own frame, recorded in ``source["frame"]``
(:mod:`toposlice.geometry.frame`); meshes built from the stack come back in patient
coordinates.

Coordinates are patient coordinates in mm. With ``coordinates="lps"`` (the default, as DICOM
and ITK) a NIfTI file's RAS world coordinates are turned into LPS (x and y negated), so that
a mask and the RTSTRUCT it was made from agree; ``"ras"`` keeps NIfTI's convention.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import ArgumentError, FormatError, LimitError
from ..geometry.frame import frame_matrix, is_axial, plane_frame
from ..limits import MAX_VOLUME_BYTES, MAX_VOXELS
from ..stack import ContourStack
from ._common import inside_folder, require

__all__ = ["load", "stack_from_volume", "list_labels"]

ITK_EXT = (".nrrd", ".nhdr", ".mha", ".mhd")


def _first_line(e: Exception) -> str:
    """A library's exception as one short line (SimpleITK's run over several)."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    pick = next((ln for ln in lines if "rror" in ln and len(ln) > 20), lines[-1] if lines else type(e).__name__)
    return re.sub(r"^.*?(?:E|e)rror:?\s*", "", pick)[:200] or type(e).__name__


def _check_size(p: str, shape, itemsize: int) -> None:
    n = 1
    for d in shape:
        n *= int(d)
    if n > MAX_VOXELS or n * itemsize > MAX_VOLUME_BYTES:
        raise LimitError(f"{p}: declares {'x'.join(str(int(d)) for d in shape)} voxels ({n * itemsize / 2**30:.3g} GiB), "
                         f"more than the limit of {MAX_VOXELS:.3g} voxels or {MAX_VOLUME_BYTES / 2**30:g} GiB "
                         "(toposlice.limits.MAX_VOXELS, MAX_VOLUME_BYTES)", limit="MAX_VOXELS")


def _squeeze(p: str, shape) -> tuple:
    """A 4-D (or higher) volume whose extra axes have length 1 is 3-D."""
    shape = tuple(int(d) for d in shape)
    if len(shape) > 3 and all(d == 1 for d in shape[3:]):
        return shape[:3]
    if len(shape) != 3:
        raise FormatError(f"{p}: a {len(shape)}-D image of shape {shape}; a label volume must be 3-D "
                          "(a 4-D one only with a 4th axis of length 1)")
    return shape


def _read_nifti(p: str):
    nib = require("nibabel", purpose="reading NIfTI label volumes", extra="nifti")
    try:
        img = nib.load(p)
        hdr = img.header
        shape = _squeeze(p, img.shape)
        itemsize = np.dtype(hdr.get_data_dtype()).itemsize
        _check_size(p, shape, itemsize)
        if not p.lower().endswith(".gz"):
            need = int(hdr.get_data_offset()) + itemsize * int(np.prod(img.shape))
            have = os.path.getsize(p)
            if have < need:
                raise FormatError(f"{p}: truncated: the header declares {need} bytes of data, the file holds {have}")
        data = np.asanyarray(img.dataobj).reshape(shape)
    except (FormatError, LimitError):
        raise
    except MemoryError:
        raise LimitError(f"{p}: not enough memory to read the volume", limit="memory") from None
    except Exception as e:
        raise FormatError(f"{p}: not a readable NIfTI file: {_first_line(e)}") from None
    affine = np.array(img.affine, dtype=np.float64)
    return data, affine, "ras"


def _detached_data(p: str) -> list[str]:
    """The data files that a detached header (.mhd ``ElementDataFile``, .nhdr ``data file``)
    names, as written."""
    low = p.lower()
    if not low.endswith((".mhd", ".nhdr")):
        return []
    try:
        with open(p, "rb") as f:
            head = f.read(1 << 16).decode("latin-1")
    except OSError as e:
        raise FormatError(f"{p}: cannot read: {e.strerror or e}") from None
    out = []
    lines = head.splitlines()
    for k, line in enumerate(lines):
        key, sep, value = line.partition("=" if low.endswith(".mhd") else ":")
        key = key.strip().lower()
        if low.endswith(".nhdr") and key in ("data file", "datafile"):
            v = value.strip()
            if v.upper().startswith("LIST"):
                out += [ln.strip() for ln in lines[k + 1:] if ln.strip()]
            else:
                out.append(v.split()[0] if "%" in v else v)
        elif low.endswith(".mhd") and key == "elementdatafile":
            v = value.strip()
            if v.upper() == "LIST":
                out += [ln.strip() for ln in lines[k + 1:] if ln.strip()]
            elif v.upper() != "LOCAL":
                out.append(v.split()[0] if "%" in v else v)
    return out


def _read_itk(p: str, allow_external: bool = False):
    sitk = require("SimpleITK", purpose="reading NRRD/MHA/MHD volumes", extra="itk")
    for f in _detached_data(p):
        if not allow_external and (os.path.isabs(f) or not inside_folder(p, f)):
            raise FormatError(f"{p}: its header names the data file {f!r}, outside the header's own folder; "
                              "refused (allow_external=True to read it)")
    try:
        sitk.ProcessObject.SetGlobalWarningDisplay(False)
        reader = sitk.ImageFileReader()
        reader.SetFileName(p)
        reader.ReadImageInformation()
        size = reader.GetSize()
        shape = _squeeze(p, size)
        comps = reader.GetNumberOfComponents()
        _check_size(p, shape, 8 * max(comps, 1))
        img = reader.Execute()
    except (FormatError, LimitError):
        raise
    except MemoryError:
        raise LimitError(f"{p}: not enough memory to read the volume", limit="memory") from None
    except Exception as e:
        raise FormatError(f"{p}: not a readable ITK image: {_first_line(e)}") from None
    if img.GetNumberOfComponentsPerPixel() != 1:
        raise FormatError(f"{p}: a vector image ({img.GetNumberOfComponentsPerPixel()} components a voxel); "
                          "a label volume has one value a voxel")
    dim = img.GetDimension()
    arr = sitk.GetArrayFromImage(img)  # [k, j, i] (or with leading axes of length 1)
    arr = arr.reshape(arr.shape[-3:]) if arr.ndim > 3 else arr
    data = np.transpose(arr, (2, 1, 0))  # to [i, j, k] = [x, y, z] index
    direction = np.array(img.GetDirection(), dtype=np.float64).reshape(dim, dim)[:3, :3]
    spacing = np.array(img.GetSpacing(), dtype=np.float64)[:3]
    affine = np.eye(4)
    affine[:3, :3] = direction * spacing
    affine[:3, 3] = img.GetOrigin()[:3]
    return data, affine, "lps"


def _read(p: str, allow_external: bool = False):
    low = p.lower()
    if low.endswith((".nii", ".nii.gz")):
        return _read_nifti(p)
    if low.endswith(ITK_EXT):
        return _read_itk(p, allow_external)
    raise FormatError(f"{p}: not a label volume extension (.nii, .nii.gz, {', '.join(ITK_EXT)})")


def list_labels(path, *, allow_external: bool = False) -> list[tuple[int, int]]:
    """The nonzero labels of a label volume with their voxel counts, ascending by label."""
    p = os.fspath(path)
    data, _, _ = _read(p, allow_external)
    values, counts = np.unique(data, return_counts=True)
    return [(v.item() if hasattr(v, "item") else v, int(n)) for v, n in zip(values, counts) if v != 0]


def load(path, *, label=None, level=None, inside="above", every: int = 1, axis: int = 2,
         coordinates: str = "lps", repair: bool = False, allow_external: bool = False) -> ContourStack:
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
        The volume axis along which to slice (any orientation of the volume; see the module
        notes on frames).
    coordinates : {"lps", "ras"}, optional
        Patient coordinate convention of the output.
    repair : bool, optional
        Accepted for symmetry with the other readers (traced contours are always valid).
    allow_external : bool, optional
        Let a detached header (``.mhd``, ``.nhdr``) name a data file outside its own folder
        (refused by default).

    Returns
    -------
    ContourStack
        Slices from the first to the last that hold the object (empty slices in between kept).
    """
    p = os.fspath(path)
    if coordinates not in ("lps", "ras"):
        raise ArgumentError(f"coordinates must be 'lps' or 'ras', got {coordinates!r}")
    if inside not in ("above", "below"):
        raise ArgumentError(f"inside must be 'above' or 'below', got {inside!r}")
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ArgumentError(f"every must be a positive integer, got {every!r}")
    if label is not None and (isinstance(label, bool) or not isinstance(label, (int, np.integer))):
        raise ArgumentError(f"label must be an integer, got {label!r}")
    data, affine, frame = _read(p, allow_external)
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
        Index ``(i, j, k, 1)`` to world coordinates. Any orientation: when the slices are
        not axial planes of the world (sagittal, coronal, oblique volumes), the stack is built
        in the planes' own frame and ``source["frame"]`` maps it back
        (:mod:`toposlice.geometry.frame`); a sheared affine (gantry tilt) is fine too.
    """
    measure = require("skimage.measure", purpose="tracing contours in label volumes", extra="nifti")
    src = dict(source or {})
    p = src.get("path", "<volume>")
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 3:
        raise FormatError(f"{p}: expected a 3-D volume, got {mask.ndim}-D")
    if axis not in (0, 1, 2):
        raise ArgumentError(f"axis must be 0, 1 or 2, got {axis!r}")
    others = [a for a in range(3) if a != axis]
    affine = np.asarray(affine, dtype=np.float64)
    m = affine[:3, :3]
    normal = np.cross(m[:, others[0]], m[:, others[1]])  # of the slice planes
    if not np.isfinite(affine).all() or np.linalg.norm(normal) == 0 or abs(np.linalg.det(m)) == 0:
        raise FormatError(f"{p}: the volume's orientation (affine) is singular or not finite")
    step = m[:, axis]  # from one slice to the next
    if float(normal @ step) < 0:
        normal = -normal
    if is_axial(normal):
        frame = None  # axial planes: the stack is in patient coordinates
        to_local = np.eye(3)
    else:  # sagittal, coronal or oblique planes: work in the planes' own frame
        rot = plane_frame(normal)
        frame = frame_matrix(rot)
        to_local = rot.T
    # index (i, j, k, 1) -> stack coordinates
    local = np.zeros((4, 4))
    local[:3] = to_local @ affine[:3]
    local[3, 3] = 1.0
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
            contours.append((idx @ local.T)[:, :2])
        z = float((local @ _unit(axis, k))[2])
        slices.append((z, contours))
    src.setdefault("every", every)
    # the distance between neighbouring planes (along their normal)
    src.setdefault("slice_spacing", abs(float(normal @ step)) / float(np.linalg.norm(normal)) * every)
    if frame is not None:
        src["frame"] = frame
    return ContourStack.from_slices(slices, units="mm", source=src)


def _unit(axis: int, k: int) -> np.ndarray:
    v = np.array([0.0, 0.0, 0.0, 1.0])
    v[axis] = k
    return v
