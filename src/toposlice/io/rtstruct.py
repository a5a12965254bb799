"""DICOM RT Structure Set (RTSTRUCT) reader, with pydicom.

Conventions handled:

- A ROI's contours on one plane (the same z within ``z_tolerance``, default 0.01 mm) form one
  slice; planes are sorted by z (by their height along the normal, for non-axial planes).
- Only ``CLOSED_PLANAR`` contours describe a surface; a ROI with ``POINT``, ``OPEN_PLANAR`` or
  ``OPEN_NONPLANAR`` contours is refused with a message naming them.
- Keyhole contours (a hole drawn as part of its outer contour through a zero-width channel,
  as several planning systems export them) are split into outer contour and hole.
- Points of one contour must lie in one plane (within ``z_tolerance``). The planes are
  usually axial; when a ROI's contours lie on parallel planes that are not (sagittal, coronal
  or oblique contours), the stack is built in the planes' own frame (their common normal,
  fitted to every contour by least squares, is ``source["plane_normal"]``; the frame is
  ``source["frame"]``, :mod:`toposlice.geometry.frame`) and meshes come back in patient
  coordinates. Along a non-axial normal the tolerance is at least what rounding the
  coordinates to the file's decimals can cause.

Contour indices within a slice follow the order of the ROI's Contour Sequence.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping

import numpy as np

from .. import _core
from ..errors import ContourError, FormatError
from ..geometry.frame import FITTED_AXIAL_ANGLE, frame_matrix, is_axial, plane_frame
from ..geometry.predicates import successors
from ..stack import ContourStack
from ._common import StructureInfo, check_tolerance, group_by_height, require

__all__ = ["load", "load_all", "list_structures"]

CLOSED = "CLOSED_PLANAR"
#: Contours within this distance (mm) of a plane lie on it (the readers' ``z_tolerance``).
Z_TOLERANCE = 0.01


def _read(path):
    pydicom = require("pydicom", purpose="reading DICOM RTSTRUCT", extra="dicom")
    p = os.fspath(path)
    import logging
    import warnings

    logging.getLogger("pydicom").setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # parsed from memory: pydicom's many small reads and tells cost a quarter of the
            # time on a file
            with open(p, "rb") as fh:
                raw = fh.read()
            try:
                ds = pydicom.dcmread(io.BytesIO(raw))
            except pydicom.errors.InvalidDicomError:
                # no preamble / "DICM" prefix: read it anyway, and keep it only if it is an RTSTRUCT
                ds = pydicom.dcmread(io.BytesIO(raw), force=True)
                if getattr(ds, "Modality", None) != "RTSTRUCT":
                    raise FormatError(f"{p}: not a DICOM file (no DICM prefix, and not an RT Structure Set)") from None
            ds.get("StructureSetROISequence")
    except FormatError:
        raise
    except Exception as e:  # pydicom raises several types for broken files
        msg = " ".join(str(e).split())[:200]
        raise FormatError(f"{p}: not a readable DICOM file: {msg}") from None
    modality = getattr(ds, "Modality", None)
    if modality != "RTSTRUCT" or "StructureSetROISequence" not in ds:
        raise FormatError(f"{p}: not an RT Structure Set (Modality {modality!r})")
    return ds


class _Contours(Mapping):
    """The Contour Sequence of each ROI by ROI number, each read when first asked for (a
    file's other ROIs are not parsed to load one of them)."""

    def __init__(self, ds):
        self._items = {int(rc.ReferencedROINumber): rc for rc in getattr(ds, "ROIContourSequence", [])}
        self._read: dict = {}

    def __getitem__(self, number):
        if number not in self._read:
            self._read[number] = list(getattr(self._items[number], "ContourSequence", []) or [])
        return self._read[number]

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)


def _rois(ds):
    names = {int(r.ROINumber): str(getattr(r, "ROIName", "")) for r in ds.StructureSetROISequence}
    return names, _Contours(ds)


def _contour_points(item) -> np.ndarray:
    """ContourData as (n, 3) float64, parsed from the raw bytes when possible (fast)."""
    raw = item.get_item(0x30060050) if hasattr(item, "get_item") else None
    value = getattr(raw, "value", None)
    if isinstance(value, (bytes, bytearray)):
        data = _core.decimal_strings(bytes(value))
        if data is None:  # not all numbers: the slow path says which
            txt = bytes(value).replace(b"\\", b" ").decode("ascii", errors="replace")
            data = np.array(txt.split(), dtype=np.float64) if txt.strip() else np.zeros(0)
    else:
        data = np.asarray([float(v) for v in item.ContourData], dtype=np.float64)
    if data.size % 3:
        raise ValueError(f"Contour Data has {data.size} values, not a multiple of 3")
    return data.reshape(-1, 3)


def list_structures(path) -> list[StructureInfo]:
    """The ROIs of an RTSTRUCT file with their numbers of planes and contours."""
    ds = _read(path)
    names, contours = _rois(ds)
    out = []
    for number, name in names.items():
        items = contours.get(number, [])
        kinds, parsed = set(), []
        for it in items:
            kinds.add(str(getattr(it, "ContourGeometricType", "")))
            try:
                pts = _contour_points(it)
            except ValueError:
                continue
            if len(pts) and np.isfinite(pts).all():
                parsed.append(pts)
        planes = 0
        if parsed:
            normal, tol = _planes_normal(parsed, Z_TOLERANCE)
            n = np.array([0.0, 0.0, 1.0]) if normal is None else normal
            planes = len({round(float(np.median(pts @ n)), 2) for pts in parsed})
        out.append(StructureInfo(number=number, name=name, slices=planes, contours=len(items),
                                 kinds=tuple(sorted(k for k in kinds if k))))
    return out


def _select(path, names, structure):
    p = os.fspath(path)
    listing = ", ".join(f"{n} {nm!r}" for n, nm in names.items())
    if structure is None:
        if len(names) == 1:
            return next(iter(names))
        raise FormatError(f"{p}: holds {len(names)} structures; choose one with structure=NAME or NUMBER: {listing}")
    if isinstance(structure, (int, np.integer)) and not isinstance(structure, bool):
        if int(structure) in names:
            return int(structure)
        raise FormatError(f"{p}: no structure number {structure}; the structures are: {listing}")
    s = str(structure)
    exact = [n for n, nm in names.items() if nm == s]
    if not exact:
        exact = [n for n, nm in names.items() if nm.strip().lower() == s.strip().lower()]
    if not exact and s.isdigit() and int(s) in names:
        exact = [int(s)]
    if len(exact) == 1:
        return exact[0]
    if len(exact) > 1:
        raise FormatError(f"{p}: several structures are named {s!r} (numbers {exact}); give the number")
    raise FormatError(f"{p}: no structure named {s!r}; the structures are: {listing}")


def load_all(path, *, z_tolerance: float = Z_TOLERANCE, skip_empty: bool = True) -> dict:
    """Every ROI of an RTSTRUCT, reading the file once.

    Returns
    -------
    dict of str to ContourStack
        By ROI name, in the file's order; ROIs without contours are left out (or raise
        :class:`FormatError` with ``skip_empty=False``).
    """
    p = os.fspath(path)
    ds = _read(p)
    names, contours = _rois(ds)
    out = {}
    for number, name in names.items():
        if not contours.get(number) and skip_empty:
            continue
        out[name] = _stack(p, number, name, contours.get(number, []), z_tolerance, contours)
    return out


def load(path, *, structure=None, z_tolerance: float = Z_TOLERANCE, repair: bool = False) -> ContourStack:
    """Read one ROI of an RTSTRUCT as a contour stack.

    Parameters
    ----------
    path : str or os.PathLike
        The RTSTRUCT file.
    structure : str or int, optional
        ROI name (exact, else case-insensitive) or ROI number. Needed when the file holds
        more than one ROI.
    z_tolerance : float, optional
        Contours whose planes lie within this distance (mm) are on the same slice, and the
        points of one contour may spread this much in z.

    Returns
    -------
    ContourStack
        In mm, patient coordinates; ``source`` has ``path``, ``format``, ``structure``,
        ``roi_number``.
    """
    check_tolerance(z_tolerance, "z_tolerance")
    p = os.fspath(path)
    ds = _read(p)
    names, contours = _rois(ds)
    number = _select(p, names, structure)
    return _stack(p, number, names[number], contours.get(number, []), z_tolerance, contours, repair)


def _plane_spacing(contours, normal=None, tol: float = Z_TOLERANCE) -> float | None:
    """The usual spacing of the contour planes of every ROI of the file (the median gap between
    neighbouring planes, along ``normal``, default z; contours not in planes normal to it are
    left out), the thickness of a structure drawn on a single plane; None when the file has
    fewer than two such planes."""
    n = np.array([0.0, 0.0, 1.0]) if normal is None else np.asarray(normal, dtype=np.float64)
    hs = set()
    for items in contours.values():
        for it in items:
            try:
                pts = _contour_points(it)
            except ValueError:
                continue
            if len(pts) and np.isfinite(pts).all():
                h = pts @ n
                if float(np.ptp(h)) <= tol:
                    hs.add(round(float(np.median(h)), 2))
    gaps = np.diff(sorted(hs))
    gaps = gaps[gaps > 0]
    return float(np.median(gaps)) if len(gaps) else None


def _quantum(values: np.ndarray) -> float:
    """The step of the decimal digits the coordinates were written with (0.01 for
    ``"12.34"``), 0 when they carry more than six decimals."""
    v = np.abs(values[np.isfinite(values)])
    for d in range(7):
        scaled = v * 10.0 ** d
        if np.all(np.abs(scaled - np.round(scaled)) <= 1e-6 * np.maximum(1.0, scaled)):
            return 10.0 ** -d
    return 0.0


#: Contours whose own plane normals are within this angle (radians) of each other are taken to
#: lie on parallel planes when the common normal is found (coordinates rounded to 0.01 mm
#: tilt a 5 mm contour's plane by up to about 0.003).
PARALLEL_ANGLE = 0.02


def _newell(pts: np.ndarray) -> np.ndarray:
    """The area vector of a closed polygon in space (Newell's method)."""
    c = pts - pts.mean(axis=0)
    return 0.5 * np.cross(c, successors(c)).sum(axis=0)


def _planes_normal(parsed: list, z_tolerance: float):
    """The common normal of the contours' planes: ``(None, z_tolerance)`` when every contour
    lies in an axial plane (z within ``z_tolerance``) or most contours do; else
    ``(normal (3,), tolerance)``: the normal of the largest group of contours whose own planes
    are parallel (within :data:`PARALLEL_ANGLE`), fitted to that group by least squares over
    the contours' own centred points, its largest component made positive, and the spread
    allowed along it: ``z_tolerance`` or, if larger, what rounding the coordinates to the
    file's decimals can cause. Contours of the other groups are then named as off their
    plane."""
    if all(float(np.ptp(pts[:, 2])) <= z_tolerance for pts in parsed):
        return None, z_tolerance
    groups: list[list] = []  # [unit normal of the first, members]
    cos = math.cos(PARALLEL_ANGLE)
    for pts in parsed:
        a = _newell(pts) if len(pts) >= 3 else np.zeros(3)
        length = float(np.linalg.norm(a))
        if not length > 0:
            continue
        u = a / length
        for g in groups:
            if abs(float(u @ g[0])) >= cos:
                g[1].append(pts)
                break
        else:
            groups.append([u, [pts]])
    if not groups:
        return None, z_tolerance
    members = max(groups, key=lambda g: len(g[1]))[1]
    scatter = np.zeros((3, 3))
    for pts in members:
        c = pts - pts.mean(axis=0)
        scatter += c.T @ c
    normal = np.linalg.eigh(scatter)[1][:, 0]
    if normal[int(np.argmax(np.abs(normal)))] < 0:
        normal = -normal
    if is_axial(normal, FITTED_AXIAL_ANGLE):
        return None, z_tolerance
    q = _quantum(np.concatenate([pts.ravel() for pts in parsed]))
    return normal, max(z_tolerance, q * float(np.abs(normal).sum()) + 1e-9)


def _stack(p, number, name, items, z_tolerance, every_roi=None, repair=False) -> ContourStack:
    if not items:
        raise FormatError(f"{p}: structure {name!r} (ROI {number}) has no contours")
    open_ones = [(k, str(getattr(it, "ContourGeometricType", "?"))) for k, it in enumerate(items)
                 if str(getattr(it, "ContourGeometricType", CLOSED)) != CLOSED]
    if open_ones:
        kinds = sorted({t for _, t in open_ones})
        raise FormatError(
            f"{p}: structure {name!r} has {len(open_ones)} contour(s) of type {', '.join(kinds)} "
            f"(first: Contour Sequence item {open_ones[0][0] + 1}); only CLOSED_PLANAR contours describe a surface")
    parsed = []
    for k, it in enumerate(items):
        try:
            pts = _contour_points(it)
        except ValueError as e:
            raise FormatError(f"{p}: structure {name!r}, Contour Sequence item {k + 1}: {e}") from None
        if len(pts) == 0:
            raise FormatError(f"{p}: structure {name!r}, Contour Sequence item {k + 1}: no points")
        if not np.isfinite(pts).all():
            raise ContourError(f"{p}: structure {name!r}, Contour Sequence item {k + 1}: a coordinate is not a "
                               "finite number", path=p)
        parsed.append(pts)
    normal, tol = _planes_normal(parsed, z_tolerance)
    rot = None if normal is None else plane_frame(normal)
    planar = []
    for k, pts in enumerate(parsed):
        local = pts if rot is None else pts @ rot
        h = local[:, 2]
        spread = float(np.ptp(h))
        if spread > tol:
            if rot is None:
                raise ContourError(
                    f"{p}: structure {name!r}, Contour Sequence item {k + 1}: not in an axial plane "
                    f"(z from {h.min():.6g} to {h.max():.6g} mm, more than z_tolerance = {z_tolerance} mm)", path=p)
            raise ContourError(
                f"{p}: structure {name!r}, Contour Sequence item {k + 1}: not in a plane parallel to the "
                f"structure's other contours (it spreads {np.ptp(h):.6g} mm along their normal "
                f"({', '.join(f'{x:.4f}' for x in normal)}), more than the tolerance {tol:.6g} mm; z_tolerance)",
                path=p)
        planar.append((float(h[0]) if spread == 0.0 else float(np.median(h)), (k, local)))  # (an axial plane: one z)
    slices, labels = [], []
    for z, group in group_by_height(planar, tol):
        slices.append((z, [pts[:, :2] for _, pts in group]))
        labels.append([f"{name}, Contour Sequence item {k + 1}" for k, _ in group])
    source = {"path": p, "format": "rtstruct", "structure": name, "roi_number": number}
    if rot is not None:
        source["frame"] = frame_matrix(rot)
        source["plane_normal"] = [float(x) for x in normal]
    spacing = _plane_spacing(every_roi, normal, tol) if len(slices) == 1 and every_roi else None
    if spacing is not None:
        source["slice_spacing"] = spacing
    return ContourStack.from_slices(slices, units="mm", source=source, split_keyholes=True, labels=labels,
                                    repair=repair)
