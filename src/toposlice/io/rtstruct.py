"""DICOM RT Structure Set (RTSTRUCT) reader, with pydicom.

Conventions handled:

- A ROI's contours on one plane (the same z within ``z_tolerance``, default 0.01 mm) form one
  slice; planes are sorted by z.
- Only ``CLOSED_PLANAR`` contours describe a surface; a ROI with ``POINT``, ``OPEN_PLANAR`` or
  ``OPEN_NONPLANAR`` contours is refused with a message naming them.
- Keyhole contours (a hole drawn as part of its outer contour through a zero-width channel,
  as several planning systems export them) are split into outer contour and hole.
- Points of one contour must lie in one axial plane (z within ``z_tolerance``).

Contour indices within a slice follow the order of the ROI's Contour Sequence.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ContourError, FormatError
from ..stack import ContourStack
from ._common import StructureInfo, check_tolerance, group_by_height, require

__all__ = ["load", "load_all", "list_structures"]

CLOSED = "CLOSED_PLANAR"


def _read(path):
    pydicom = require("pydicom", purpose="reading DICOM RTSTRUCT", extra="dicom")
    p = os.fspath(path)
    import logging
    import warnings

    logging.getLogger("pydicom").setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                ds = pydicom.dcmread(p)
            except pydicom.errors.InvalidDicomError:
                # no preamble / "DICM" prefix: read it anyway, and keep it only if it is an RTSTRUCT
                ds = pydicom.dcmread(p, force=True)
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


def _rois(ds):
    names = {int(r.ROINumber): str(getattr(r, "ROIName", "")) for r in ds.StructureSetROISequence}
    contours = {}
    for rc in getattr(ds, "ROIContourSequence", []):
        contours[int(rc.ReferencedROINumber)] = list(getattr(rc, "ContourSequence", []) or [])
    return names, contours


def _contour_points(item) -> np.ndarray:
    """ContourData as (n, 3) float64, parsed from the raw bytes when possible (fast)."""
    raw = item.get_item(0x30060050) if hasattr(item, "get_item") else None
    value = getattr(raw, "value", None)
    if isinstance(value, (bytes, bytearray)):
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
        zs, kinds = set(), set()
        for it in items:
            kinds.add(str(getattr(it, "ContourGeometricType", "")))
            try:
                pts = _contour_points(it)
                if len(pts):
                    zs.add(round(float(pts[0, 2]), 2))
            except ValueError:
                pass
        out.append(StructureInfo(number=number, name=name, slices=len(zs), contours=len(items),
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


def load_all(path, *, z_tolerance: float = 0.01, skip_empty: bool = True) -> dict:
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
        out[name] = _stack(p, number, name, contours.get(number, []), z_tolerance, _plane_spacing(contours))
    return out


def load(path, *, structure=None, z_tolerance: float = 0.01, repair: bool = False) -> ContourStack:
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
    return _stack(p, number, names[number], contours.get(number, []), z_tolerance, _plane_spacing(contours), repair)


def _plane_spacing(contours) -> float | None:
    """The usual spacing of the contour planes of every ROI of the file (the median gap between
    neighbouring planes), the thickness of a structure drawn on a single plane; None when the
    file has fewer than two planes."""
    zs = set()
    for items in contours.values():
        for it in items:
            try:
                pts = _contour_points(it)
            except ValueError:
                continue
            if len(pts):
                zs.add(round(float(pts[0, 2]), 2))
    gaps = np.diff(sorted(zs))
    gaps = gaps[gaps > 0]
    return float(np.median(gaps)) if len(gaps) else None


def _stack(p, number, name, items, z_tolerance, spacing=None, repair=False) -> ContourStack:
    if not items:
        raise FormatError(f"{p}: structure {name!r} (ROI {number}) has no contours")
    open_ones = [(k, str(getattr(it, "ContourGeometricType", "?"))) for k, it in enumerate(items)
                 if str(getattr(it, "ContourGeometricType", CLOSED)) != CLOSED]
    if open_ones:
        kinds = sorted({t for _, t in open_ones})
        raise FormatError(
            f"{p}: structure {name!r} has {len(open_ones)} contour(s) of type {', '.join(kinds)} "
            f"(first: Contour Sequence item {open_ones[0][0] + 1}); only CLOSED_PLANAR contours describe a surface")
    planar = []
    for k, it in enumerate(items):
        try:
            pts = _contour_points(it)
        except ValueError as e:
            raise FormatError(f"{p}: structure {name!r}, Contour Sequence item {k + 1}: {e}") from None
        if len(pts) == 0:
            raise FormatError(f"{p}: structure {name!r}, Contour Sequence item {k + 1}: no points")
        z = float(np.median(pts[:, 2]))
        spread = float(np.ptp(pts[:, 2]))
        if spread > z_tolerance:
            raise ContourError(
                f"{p}: structure {name!r}, Contour Sequence item {k + 1}: not in an axial plane "
                f"(z from {pts[:, 2].min():.6g} to {pts[:, 2].max():.6g} mm, more than z_tolerance = {z_tolerance} mm)",
                path=p)
        planar.append((z, (k, pts)))
    slices, labels = [], []
    for z, group in group_by_height(planar, z_tolerance):
        slices.append((z, [pts[:, :2] for _, pts in group]))
        labels.append([f"{name}, Contour Sequence item {k + 1}" for k, _ in group])
    source = {"path": p, "format": "rtstruct", "structure": name, "roi_number": number}
    if len(slices) == 1 and spacing is not None:
        source["slice_spacing"] = spacing
    return ContourStack.from_slices(slices, units="mm", source=source, split_keyholes=True, labels=labels,
                                    repair=repair)
