"""The toposlice contour-stack JSON format (SPEC §9).

Reading is strict about the structure (``format``, ``version``, ``slices``, ``z``,
``contours``) and ignores unknown keys. Writing stores every coordinate as the shortest
decimal that reads back to the same float64, so that ``load(save(stack)) == stack``.
"""

from __future__ import annotations

import json
import math
import os

from ..errors import ContourError, FormatError, OptionError
from ..stack import ContourStack

__all__ = ["load", "save", "loads", "dumps", "FORMAT_NAME", "VERSION"]

FORMAT_NAME = "toposlice-contours"
VERSION = 1


def loads(text: str, *, path: str | None = None, repair: bool = False) -> ContourStack:
    """Parse a stack from JSON text."""
    where = path or "<json>"
    doc = parse_json(text, where)
    if not isinstance(doc, dict):
        raise FormatError(f"{where}: expected a JSON object with \"format\": \"{FORMAT_NAME}\"")
    if doc.get("format") != FORMAT_NAME:
        raise FormatError(f"{where}: \"format\" must be \"{FORMAT_NAME}\", got {doc.get('format')!r}")
    if isinstance(doc.get("version"), bool) or doc.get("version") != VERSION:
        raise FormatError(f"{where}: unsupported version {doc.get('version')!r} (this reader knows {VERSION})")
    units = doc.get("units", "mm")
    if not isinstance(units, str):
        raise FormatError(f"{where}: \"units\" must be a string")
    slices = doc.get("slices")
    if not isinstance(slices, list):
        raise FormatError(f"{where}: \"slices\" must be a list")
    raw = []
    for k, s in enumerate(slices):
        if not isinstance(s, dict) or "z" not in s or "contours" not in s:
            raise FormatError(f"{where}: slice {k} must be an object with \"z\" and \"contours\"")
        z = s["z"]
        if isinstance(z, bool) or not isinstance(z, (int, float)) or not _finite(z):
            raise ContourError(f"{where}: slice {k}: \"z\" must be a finite number, got {_short(z)}", path=path, slice=k)
        if not isinstance(s["contours"], list):
            raise FormatError(f"{where}: slice {k}: \"contours\" must be a list of contours")
        for j, c in enumerate(s["contours"]):
            if not isinstance(c, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                            and _finite(v) for v in p)
                for p in c
            ):
                raise ContourError(f"{where}: slice {k} (z = {z}), contour {j}: must be a list of [x, y] pairs of "
                                   "finite numbers", path=path, slice=k, z=float(z), contours=(j,))
        raw.append((z, s["contours"]))
    source = {"path": path, "format": "json"}
    if isinstance(doc.get("source"), dict):
        source.update({k: v for k, v in doc["source"].items() if k not in ("path", "format")})
    return ContourStack.from_slices(raw, units=units, source=source, repair=repair)


def parse_json(text: str, where: str):
    """``json.loads`` with every failure a :class:`FormatError` naming ``where``: invalid JSON,
    nesting deeper than :data:`toposlice.limits.MAX_JSON_DEPTH`, integers of more digits than
    Python converts, ``NaN``/``Infinity`` (not JSON)."""
    from ..limits import MAX_JSON_DEPTH

    def bad_constant(name):
        raise FormatError(f"{where}: {name} is not a JSON number")

    too_deep = FormatError(f"{where}: JSON nested deeper than {MAX_JSON_DEPTH} levels (toposlice.limits.MAX_JSON_DEPTH)")
    try:
        doc = json.loads(text, parse_constant=bad_constant)
    except json.JSONDecodeError as e:
        raise FormatError(f"{where}: not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    except RecursionError:
        raise too_deep from None
    except ValueError as e:  # e.g. an integer of 5,000 digits
        raise FormatError(f"{where}: not valid JSON: {str(e).splitlines()[0][:120]}") from None
    level = [doc] if isinstance(doc, (list, dict)) else []  # the depth, level by level over the containers
    for _ in range(MAX_JSON_DEPTH):
        level = [x for c in level for x in (c.values() if isinstance(c, dict) else c) if isinstance(x, (list, dict))]
        if not level:
            return doc
    raise too_deep


def _finite(v) -> bool:
    try:
        return math.isfinite(float(v))
    except (OverflowError, ValueError):
        return False


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 40 else r[:37] + "..."


def load(path, *, repair: bool = False, **options) -> ContourStack:
    """Read a stack from a JSON file (``repair``: see :meth:`ContourStack.from_slices`)."""
    if options:
        raise OptionError(f"the JSON reader takes no options but repair (got {', '.join(options)})",
                          options=tuple(options))
    from ._common import read_text

    p = os.fspath(path)
    return loads(read_text(p, what="toposlice JSON stack"), path=p, repair=repair)


def dumps(stack: ContourStack) -> str:
    """The JSON text of a stack."""
    src = {k: v for k, v in stack.source.items() if k != "path" and _jsonable(v)}
    doc = {
        "format": FORMAT_NAME,
        "version": VERSION,
        "units": stack.units,
        "slices": [{"z": s.z, "contours": [c.tolist() for c in s.contours]} for s in stack.slices],
    }
    if src:
        doc["source"] = src
    return json.dumps(doc, separators=(",", ":"))


def _jsonable(v) -> bool:
    try:
        json.dumps(v)
        return True
    except (TypeError, ValueError):
        return False


def save(stack: ContourStack, path) -> None:
    """Write a stack to a JSON file."""
    p = os.fspath(path)
    text = dumps(stack)
    from ._common import atomic_output

    with atomic_output(p, "w") as f:
        f.write(text)
        f.write("\n")
