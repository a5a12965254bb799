"""Readers and writers of contour stacks, one module per format, behind :func:`load`.

Formats (chosen by extension or by content, or by ``format=``):

==============  ===============================  ==============================
format          extensions                       needs
==============  ===============================  ==============================
``json``        ``.json``                        nothing
``rtstruct``    ``.dcm`` (DICOM RT Structure)    ``pydicom``
``seg``         ``.dcm`` (DICOM Segmentation)    ``highdicom``, ``scikit-image``
``labels``      ``.nii``, ``.nii.gz``            ``nibabel``, ``scikit-image``
``labels``      ``.nrrd``, ``.mha``, ``.mhd``    ``SimpleITK``, ``scikit-image``
``csl``         ``.csl``                         nothing
``vtp``         ``.vtp``, ``.vtm``               nothing
==============  ===============================  ==============================

A DICOM file is an RT Structure Set or a Segmentation by its Modality (``RTSTRUCT``, ``SEG``).
"""

from __future__ import annotations

import os

from ..errors import FormatError

__all__ = ["load", "load_with_notes", "save", "list_structures", "detect_format", "FORMATS"]

FORMATS = ("json", "rtstruct", "seg", "labels", "csl", "vtp")


def _exists(path) -> None:
    p = os.fspath(path)
    if not os.path.exists(p):
        raise FormatError(f"{p}: no such file")
    if os.path.isdir(p):
        raise FormatError(f"{p}: is a directory, not a file")


#: Bytes read to find a DICOM file's Modality (group 0008 comes early in every dataset).
DICOM_HEAD = 65536


def _dicom_modality(head: bytes) -> str | None:
    """The Modality (0008,0060) of a DICOM file from its first bytes, explicit or implicit
    little-endian; None when not found."""
    start = 0
    while True:
        at = head.find(b"\x08\x00\x60\x00", start)
        if at < 0 or at + 8 > len(head):
            return None
        if head[at + 4:at + 6] == b"CS":
            n, value_at = int.from_bytes(head[at + 6:at + 8], "little"), at + 8
        else:
            n, value_at = int.from_bytes(head[at + 4:at + 8], "little"), at + 8
        if 0 < n <= 16:
            value = head[value_at:value_at + n].strip(b" \x00")
            if value.isalnum() or value.replace(b"_", b"").isalnum():
                return value.decode("ascii")
        start = at + 1


def detect_format(path) -> str:
    """The format of a file, from its extension, else from its first bytes."""
    p = os.fspath(path)
    low = p.lower()
    if low.endswith(".json"):
        return "json"
    if low.endswith((".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd")):
        return "labels"
    if low.endswith(".csl"):
        return "csl"
    if low.endswith((".vtp", ".vtm")):
        return "vtp"
    try:
        with open(p, "rb") as f:
            head = f.read(DICOM_HEAD)
    except OSError as e:
        raise FormatError(f"{p}: cannot read: {e.strerror or e}") from None
    if low.endswith(".dcm") or (len(head) >= 132 and head[128:132] == b"DICM"):
        return "seg" if _dicom_modality(head) == "SEG" else "rtstruct"
    stripped = head.lstrip()
    if stripped.startswith(b"{"):
        return "json"
    if stripped.startswith(b"CSLC"):
        return "csl"
    if stripped.startswith(b"<?xml") or stripped.startswith(b"<VTKFile"):
        return "vtp"
    raise FormatError(f"{p}: unknown format; use one of {', '.join(FORMATS)} (format=...)")


def load(path, *, format: str | None = None, **options):
    """Read a contour stack from a file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    format : {"json", "rtstruct", "seg", "labels", "csl", "vtp"}, optional
        Default: from the extension or the content.
    **options
        Passed to the reader: ``structure=`` (RTSTRUCT, VTP, the Segment Label of a SEG),
        ``label=`` (label volumes, the Segment Number of a SEG), ``every=`` (label volumes,
        SEG), ``axis=`` (label volumes), ``z_tolerance=`` (RTSTRUCT, VTP).

    Returns
    -------
    ContourStack
        Validated (see :mod:`toposlice.stack`).

    Raises
    ------
    FormatError
        Unknown format, unreadable file, or a file that breaks its format.
    ContourError
        A contour or slice that breaks the rules of SPEC §1.
    MissingDependencyError
        The format needs a package that is not installed.
    """
    _exists(path)
    fmt = format or detect_format(path)
    if fmt == "json":
        from .json_stack import load as _load
    elif fmt == "rtstruct":
        from .rtstruct import load as _load
    elif fmt == "seg":
        from .dicom_seg import load as _load
    elif fmt == "labels":
        from .labels import load as _load
    elif fmt == "csl":
        from .csl import load as _load
    elif fmt == "vtp":
        from .vtp import load as _load
    else:
        raise FormatError(f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}")
    import inspect

    from ..errors import OptionError

    takes = [n for n, prm in inspect.signature(_load).parameters.items() if prm.kind == prm.KEYWORD_ONLY]
    wrong = [k for k in options if k not in takes]
    if wrong:
        raise OptionError(f"{os.fspath(path)}: the {fmt} reader takes no option {', '.join(map(repr, wrong))}; "
                          f"it takes {', '.join(takes) or 'none'}", options=wrong)
    return _load(path, **options)


def load_with_notes(path, *, format: str | None = None, min_area: float = 0.0, **options):
    """:func:`load`, then the contours enclosing less than ``min_area`` dropped
    (:meth:`ContourStack.drop_small`), with what was changed in words: one note for each
    contour the reader repaired (``repair=True``) and one for the contours dropped.

    Returns
    -------
    stack : ContourStack
    notes : list of str
    """
    stack = load(path, format=format, **options)
    notes = []
    for r in stack.source.get("repairs", ()):
        where = f"slice {r['slice']} (z = {r['z']:.6g})" + (f", contour {r['contour']}" if r["contour"] is not None else "")
        notes.append(f"repaired {where}: {r['change']} ({r['why']}); area {r['area_before']:.6g} -> "
                     f"{r['area_after']:.6g} {stack.units}^2")
    if min_area:
        stack, dropped = stack.drop_small(min_area)
        if dropped:
            notes.append(f"dropped {dropped} contour(s) enclosing less than min_area {min_area:g} {stack.units}^2")
    return stack, notes


def save(stack, path) -> None:
    """Write a stack as toposlice JSON (SPEC §9)."""
    from .json_stack import save as _save

    _save(stack, path)


def list_structures(path, *, format: str | None = None):
    """The structures of a file that holds several (RTSTRUCT, VTP multiblock, the segments
    of a DICOM SEG).

    Returns
    -------
    list of StructureInfo
        ``number``, ``name``, ``slices``, ``contours`` of each.
    """
    _exists(path)
    fmt = format or detect_format(path)
    if fmt == "rtstruct":
        from .rtstruct import list_structures as _ls
    elif fmt == "seg":
        from .dicom_seg import list_structures as _ls
    elif fmt == "vtp":
        from .vtp import list_structures as _ls
    else:
        raise FormatError(f"{os.fspath(path)}: a {fmt} file holds one structure")
    return _ls(path)
