"""The toposlice contour-stack JSON format (SPEC §9).

Reading is strict about the structure (``format``, ``version``, ``slices``, ``z``,
``contours``) and ignores unknown keys. Writing stores every coordinate as the shortest
decimal that reads back to the same float64, so that ``load(save(stack)) == stack``.
"""

from __future__ import annotations

import json
import os

from ..errors import ContourError, FormatError
from ..stack import ContourStack

__all__ = ["load", "save", "loads", "dumps", "FORMAT_NAME", "VERSION"]

FORMAT_NAME = "toposlice-contours"
VERSION = 1


def loads(text: str, *, path: str | None = None) -> ContourStack:
    """Parse a stack from JSON text."""
    where = path or "<json>"
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise FormatError(f"{where}: not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    if not isinstance(doc, dict):
        raise FormatError(f"{where}: expected a JSON object with \"format\": \"{FORMAT_NAME}\"")
    if doc.get("format") != FORMAT_NAME:
        raise FormatError(f"{where}: \"format\" must be \"{FORMAT_NAME}\", got {doc.get('format')!r}")
    if doc.get("version") != VERSION:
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
        if isinstance(z, bool) or not isinstance(z, (int, float)):
            raise ContourError(f"{where}: slice {k}: \"z\" must be a number, got {z!r}", path=path, slice=k)
        if not isinstance(s["contours"], list):
            raise FormatError(f"{where}: slice {k}: \"contours\" must be a list of contours")
        for j, c in enumerate(s["contours"]):
            if not isinstance(c, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
                for p in c
            ):
                raise ContourError(f"{where}: slice {k} (z = {z}), contour {j}: must be a list of [x, y] number pairs",
                                   path=path, slice=k, z=float(z), contours=(j,))
        raw.append((z, s["contours"]))
    source = {"path": path, "format": "json"}
    if isinstance(doc.get("source"), dict):
        source.update({k: v for k, v in doc["source"].items() if k not in ("path", "format")})
    return ContourStack.from_slices(raw, units=units, source=source)


def load(path, **options) -> ContourStack:
    """Read a stack from a JSON file."""
    if options:
        raise TypeError(f"the JSON reader takes no options (got {', '.join(options)})")
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise FormatError(f"{p}: cannot read: {e}") from None
    return loads(text, path=p)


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
    with open(p, "w", encoding="utf-8") as f:
        f.write(text)
        f.write("\n")
