"""DICOM Segmentation (SEG) objects as label sources, with highdicom.

A SEG holds one or more segments, each a stack of binary (or fractional) frames on the planes
of the image it segments. One segment becomes one contour stack: its frames are assembled into
a volume by highdicom (:meth:`highdicom.seg.Segmentation.get_volume`: frames sorted along the
planes' normal, missing empty frames filled in) and traced as a label volume
(:func:`toposlice.io.labels.stack_from_volume`, slicing along the frames). A fractional segment
is inside where its value is at least one half.

Coordinates are DICOM patient coordinates (LPS), in mm. Frames that are not axial planes
(sagittal, coronal, oblique acquisitions) give a stack in the planes' own frame
(``source["frame"]``, :mod:`toposlice.geometry.frame`); meshes come back in patient
coordinates.

Choose the segment by number (``label=N``, the Segment Number) or by its label
(``structure=NAME``, the Segment Label, exact else case-insensitive).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, FormatError, LimitError
from ..limits import MAX_VOXELS
from ..stack import ContourStack
from ._common import require

__all__ = ["load", "list_segments", "list_structures", "SegmentInfo"]


@dataclass(frozen=True)
class SegmentInfo:
    """One segment of a DICOM SEG.

    Attributes
    ----------
    number : int
        Segment Number.
    label : str
        Segment Label.
    frames : int
        Frames of the file that hold it.
    kind : str
        Segmentation Type (``"BINARY"``, ``"FRACTIONAL"``, ``"LABELMAP"``).
    """

    number: int
    label: str
    frames: int
    kind: str


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:200] or type(e).__name__


def _read(p: str):
    hd = require("highdicom", purpose="reading DICOM SEG", extra="seg")
    pydicom = require("pydicom", purpose="reading DICOM SEG", extra="seg")
    import logging
    import warnings

    logging.getLogger("highdicom").setLevel(logging.ERROR)
    logging.getLogger("pydicom").setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            head = pydicom.dcmread(p, stop_before_pixels=True)
            modality = getattr(head, "Modality", None)
            if modality != "SEG":
                raise FormatError(f"{p}: not a DICOM Segmentation (Modality {modality!r})")
            frames = int(getattr(head, "NumberOfFrames", 1) or 1)
            voxels = frames * int(getattr(head, "Rows", 0) or 0) * int(getattr(head, "Columns", 0) or 0)
            if voxels > MAX_VOXELS:
                raise LimitError(f"{p}: declares {voxels} voxels ({frames} frames), more than the limit of "
                                 f"{MAX_VOXELS} (toposlice.limits.MAX_VOXELS)")
            seg = hd.seg.segread(p)
    except (FormatError, LimitError):
        raise
    except Exception as e:  # pydicom and highdicom raise several types for broken files
        raise FormatError(f"{p}: not a readable DICOM Segmentation: {_one_line(e)}") from None
    return seg


def _segments(seg) -> list[SegmentInfo]:
    counts: dict[int, int] = {}
    try:
        for item in getattr(seg, "PerFrameFunctionalGroupsSequence", []) or []:
            ident = item.get("SegmentIdentificationSequence")
            if ident:
                n = int(ident[0].ReferencedSegmentNumber)
                counts[n] = counts.get(n, 0) + 1
    except (AttributeError, TypeError, ValueError):
        counts = {}
    kind = str(getattr(seg, "SegmentationType", ""))
    out = []
    for item in getattr(seg, "SegmentSequence", []) or []:
        n = int(item.SegmentNumber)
        out.append(SegmentInfo(number=n, label=str(getattr(item, "SegmentLabel", "")), frames=counts.get(n, 0),
                               kind=kind))
    return out


def list_segments(path) -> list[SegmentInfo]:
    """The segments of a DICOM SEG, in the file's order."""
    return _segments(_read(os.fspath(path)))


def list_structures(path):
    """The segments as :class:`~toposlice.io._common.StructureInfo` (``slices``: the frames
    that hold each; ``contours`` is 0, as they are known only once traced)."""
    from ._common import StructureInfo

    return [StructureInfo(number=s.number, name=s.label, slices=s.frames, contours=0, kinds=(s.kind,))
            for s in list_segments(path)]


def _choose(p: str, segments: list[SegmentInfo], label, structure) -> SegmentInfo:
    listing = ", ".join(f"{s.number} {s.label!r}" for s in segments)
    if label is not None and structure is not None:
        raise ArgumentError(f"{p}: give the segment by label=N or by structure=NAME, not both")
    if label is not None:
        if isinstance(label, bool) or not isinstance(label, (int, np.integer)):
            raise ArgumentError(f"label must be an integer (a Segment Number), got {label!r}")
        hit = [s for s in segments if s.number == int(label)]
        if not hit:
            raise FormatError(f"{p}: no segment number {label}; the segments are: {listing}")
        return hit[0]
    if structure is not None:
        name = str(structure)
        hit = [s for s in segments if s.label == name] or [
            s for s in segments if s.label.strip().lower() == name.strip().lower()]
        if len(hit) == 1:
            return hit[0]
        if hit:
            raise FormatError(f"{p}: several segments are labelled {name!r} (numbers "
                              f"{[s.number for s in hit]}); choose one with label=N")
        raise FormatError(f"{p}: no segment labelled {name!r}; the segments are: {listing}")
    if len(segments) == 1:
        return segments[0]
    raise FormatError(f"{p}: holds {len(segments)} segments; choose one with label=N (its number) or "
                      f"structure=NAME: {listing}")


def load(path, *, label=None, structure=None, every: int = 1, repair: bool = False) -> ContourStack:
    """Read one segment of a DICOM SEG as a contour stack.

    Parameters
    ----------
    path : str or os.PathLike
        The SEG file.
    label : int, optional
        Segment Number.
    structure : str, optional
        Segment Label (instead of ``label``).
    every : int, optional
        Keep every ``every``-th plane (counted from the first that holds the segment).
    repair : bool, optional
        Accepted for symmetry with the other readers (traced contours are always valid).

    Returns
    -------
    ContourStack
        In mm, LPS patient coordinates; ``source`` has ``path``, ``format`` (``"seg"``),
        ``label`` (the Segment Number), ``structure`` (its label), ``slice_spacing``, and
        ``frame`` when the planes are not axial.

    Raises
    ------
    FormatError
        Not a readable SEG, no such segment, or frames that do not form a regular volume.
    LimitError
        More voxels than :data:`toposlice.limits.MAX_VOXELS`.
    """
    from .labels import stack_from_volume

    p = os.fspath(path)
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ArgumentError(f"every must be a positive integer, got {every!r}")
    seg = _read(p)
    segments = _segments(seg)
    if not segments:
        raise FormatError(f"{p}: the Segmentation has no segments")
    chosen = _choose(p, segments, label, structure)
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            volume = seg.get_volume(segment_numbers=[chosen.number])
    except Exception as e:  # highdicom: ValueError/RuntimeError for frames that are no volume
        raise FormatError(f"{p}: segment {chosen.number} ({chosen.label!r}): its frames do not form a regularly "
                          f"spaced volume: {_one_line(e)}") from None
    data = np.asarray(volume.array)
    if data.ndim == 4:
        data = data[..., 0]
    mask = data >= 0.5 if np.issubdtype(data.dtype, np.floating) else data > 0
    if not mask.any():
        raise FormatError(f"{p}: segment {chosen.number} ({chosen.label!r}) is empty")
    source = {"path": p, "format": "seg", "label": chosen.number, "structure": chosen.label, "coordinates": "lps"}
    return stack_from_volume(mask, np.asarray(volume.affine, dtype=np.float64), every=every, axis=0, source=source)
