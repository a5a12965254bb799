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
    from ..io._common import atomic_output

    with atomic_output(os.fspath(path), "w") as f:
        json.dump(doc, f)
        f.write("\n")


def load_topology(path, stack) -> tuple:
    """The candidates described by a topology file, validated against ``stack``."""
    from ..io._common import read_text
    from ..io.json_stack import parse_json

    p = os.fspath(path)
    doc = parse_json(read_text(p, what="topology file"), p)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise FormatError(f"{p}: \"format\" must be \"{FORMAT}\"")
    entries = doc.get("interspaces")
    its = stack.interspaces
    if not isinstance(entries, list) or len(entries) != len(its):
        raise FormatError(f"{p}: lists {len(entries) if isinstance(entries, list) else 'no'} interspaces; "
                          f"the stack has {len(its)}")
    out = []
    if isinstance(doc.get("version"), bool) or doc.get("version") != 1:
        raise FormatError(f"{p}: unsupported version {doc.get('version')!r} (this reader knows 1)")

    def index_list(v):
        if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            raise TypeError
        return list(v)

    for k, (e, it) in enumerate(zip(entries, its)):
        try:
            if not isinstance(e, dict) or not isinstance(e.get("components"), list):
                raise TypeError
            comps = []
            for pair in e["components"]:
                if not isinstance(pair, list) or len(pair) != 2:
                    raise TypeError
                comps.append((index_list(pair[0]), index_list(pair[1])))
        except (KeyError, TypeError, ValueError):
            raise FormatError(f"{p}: interspace {k}: \"components\" must be a list of [lower, upper] pairs of "
                              "lists of integer contour indices") from None
        try:
            raw = _core.candidate_from_components(it.lower_tree, it.upper_tree, comps)
        except Exception as err:  # a ToposliceError from the core: say where
            raise FormatError(f"{p}: interspace {k}: {err}") from None
        out.append(_wrap(None, raw[2:], rank=None, cost=None))
    return tuple(out)
