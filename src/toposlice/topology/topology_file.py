"""Saving and replaying a chosen topology (per-interspace components) as JSON.

::

    {"format": "toposlice-topology", "version": 1,
     "interspaces": [{"index": 0, "components": [[[0], [0, 1]], [[1], []]]}, ...]}
"""

from __future__ import annotations

import json
import os

from .. import _core
from ..errors import FormatError
from .candidates import _wrap

__all__ = ["save_topology", "load_topology"]

FORMAT = "toposlice-topology"


def save_topology(path, choices, places=()) -> None:
    """Write the components of every interspace's chosen candidate; ``places`` (the
    reconstruction's ``singular_points``) adds each singular point's SPEC §7 position, for
    reference (reading ignores it)."""
    entries = [{"index": i, "singularities": c.singularities,
                "components": [[list(a), list(b)] for a, b in c.components]}
               for i, c in enumerate(choices)]
    for p in places:
        entries[p.interspace].setdefault("singular_points", []).append(
            {"kind": p.kind, "side": p.side, "contours": list(p.contours), "position": [float(x) for x in p.position]})
    doc = {"format": FORMAT, "version": 1, "interspaces": entries}
    with open(os.fspath(path), "w", encoding="utf-8") as f:
        json.dump(doc, f)
        f.write("\n")


def load_topology(path, stack) -> tuple:
    """The candidates described by a topology file, validated against ``stack``."""
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise FormatError(f"{p}: not a readable topology file: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise FormatError(f"{p}: \"format\" must be \"{FORMAT}\"")
    entries = doc.get("interspaces")
    its = stack.interspaces
    if not isinstance(entries, list) or len(entries) != len(its):
        raise FormatError(f"{p}: lists {len(entries) if isinstance(entries, list) else 'no'} interspaces; "
                          f"the stack has {len(its)}")
    out = []
    for k, (e, it) in enumerate(zip(entries, its)):
        try:
            comps = [(list(map(int, a)), list(map(int, b))) for a, b in e["components"]]
        except (KeyError, TypeError, ValueError):
            raise FormatError(f"{p}: interspace {k}: \"components\" must be a list of [lower, upper] pairs") from None
        try:
            raw = _core.candidate_from_components(it.lower_tree, it.upper_tree, comps)
        except Exception as err:  # a ToposliceError from the core: say where
            raise FormatError(f"{p}: interspace {k}: {err}") from None
        out.append(_wrap(None, raw[2:], rank=None, cost=None))
    return tuple(out)
