"""Readers and writers of contour stacks, one module per format, behind :func:`load`.

Formats (chosen by extension or by content, or by ``format=``):

==============  ===============================  ==============================
format          extensions                       needs
==============  ===============================  ==============================
``json``        ``.json``                        nothing
``rtstruct``    ``.dcm`` (DICOM RT Structure)    ``pydicom``
``labels``      ``.nii``, ``.nii.gz``            ``nibabel``, ``scikit-image``
``labels``      ``.nrrd``, ``.mha``, ``.mhd``    ``SimpleITK``, ``scikit-image``
``csl``         ``.csl``                         nothing
``vtp``         ``.vtp``, ``.vtm``               nothing
==============  ===============================  ==============================
"""

from __future__ import annotations

import os

from ..errors import FormatError

__all__ = ["load", "save", "list_structures", "detect_format", "FORMATS"]

FORMATS = ("json", "rtstruct", "labels", "csl", "vtp")


def _exists(path) -> None:
    p = os.fspath(path)
    if not os.path.exists(p):
        raise FormatError(f"{p}: no such file")
    if os.path.isdir(p):
        raise FormatError(f"{p}: is a directory, not a file")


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
    if low.endswith(".dcm"):
        return "rtstruct"
    try:
        with open(p, "rb") as f:
            head = f.read(512)
    except OSError as e:
        raise FormatError(f"{p}: cannot read: {e.strerror or e}") from None
    if len(head) >= 132 and head[128:132] == b"DICM":
        return "rtstruct"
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
    format : {"json", "rtstruct", "labels", "csl", "vtp"}, optional
        Default: from the extension or the content.
    **options
        Passed to the reader: ``structure=`` (RTSTRUCT, VTP), ``label=``, ``every=`` and
        ``axis=`` (label volumes), ``z_tolerance=`` (RTSTRUCT, VTP).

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


def save(stack, path) -> None:
    """Write a stack as toposlice JSON (SPEC §9)."""
    from .json_stack import save as _save

    _save(stack, path)


def list_structures(path, *, format: str | None = None):
    """The structures of a file that holds several (RTSTRUCT, VTP multiblock).

    Returns
    -------
    list of StructureInfo
        ``number``, ``name``, ``slices``, ``contours`` of each.
    """
    _exists(path)
    fmt = format or detect_format(path)
    if fmt == "rtstruct":
        from .rtstruct import list_structures as _ls
    elif fmt == "vtp":
        from .vtp import list_structures as _ls
    else:
        raise FormatError(f"{os.fspath(path)}: a {fmt} file holds one structure")
    return _ls(path)
