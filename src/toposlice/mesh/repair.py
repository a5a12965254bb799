"""Repair of the parts that cross the surface, then untangling of what is left, and the last
touches before the surface is written (vertices a file reader would merge moved apart).

- :func:`repair_parts`: each part whose faces cross another is rebuilt its next way (see
  :class:`toposlice.mesh.parts._Part`), kept only when it crosses less.
- :func:`untangle`: what still crosses is untangled in the core by edge flips and moves of
  built vertices (never an input point or a contour edge).
- :func:`_apart`: built vertices that share a float32 position with another move a little.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from .parts import _Builder, _Part


def repair_parts(b: _Builder, pairs, rounds: int = 4):
    """Rebuild the parts whose faces cross the surface another way, each alternative in turn
    (see :class:`_Part`): a rebuilt part is kept only when it crosses less than the part it
    replaces. ``pairs``: the crossing face pairs, and ``(x, x)`` for a face that a file makes
    degenerate (rebuilt the same way). Returns the vertices, the kept faces and their pairs
    left (of both kinds)."""
    from .check import written_crossings, written_degenerate

    removed = np.zeros(len(b.faces), dtype=bool)

    def grow():
        nonlocal removed
        if len(removed) < len(b.faces):
            removed = np.concatenate([removed, np.zeros(len(b.faces) - len(removed), dtype=bool)])

    def owned(p, mask):
        """Mark the live faces of part ``p``: its own range and what was rebuilt inside it."""
        mask[p.start:p.end] = True
        for q in b.parts:
            if q.alive and q.parent is p:
                owned(q, mask)

    def kill(p):
        p.alive = False
        for q in b.parts:
            if q.alive and q.parent is p:
                kill(q)

    def crossings(active):
        """Crossing pairs among the kept faces with an active one, and each active kept face
        that a file would make degenerate as a pair with itself (the repair rebuilds both)."""
        keep = ~removed
        v, f = b.verts.view(), b.faces.view()
        kept = np.flatnonzero(keep)
        sub = written_crossings(v, f[keep], limit=1_000_000, active=active[keep])
        flat = written_degenerate(v, f[keep], active=active[keep])
        return [(int(kept[x]), int(kept[y])) for x, y in sub] + [(int(kept[x]), int(kept[x])) for x in flat]

    for _ in range(rounds):
        grow()
        bad = np.zeros(len(b.faces), dtype=bool)
        bad[np.asarray(pairs, dtype=np.int64).ravel()] = True
        todo = [p for p in b.parts if p.alive and p.ways and bad[p.start:p.end].any()]
        # the outermost parts only (a part rebuilt inside one that is rebuilt goes with it)
        ids = {id(p) for p in todo}
        todo = [p for p in todo if not any(id(a) in ids for a in _ancestors(p))]
        if not todo:
            break
        n_before = len(b.faces)
        tried = []  # (old part, its faces mask, new range, new part records)
        for p in todo:
            way = p.ways.pop(0)
            start, n_parts = len(b.faces), len(b.parts)
            with b.inside(_Part(p.kind, start, start, p.ways, p.parent)) as new:
                ok = way.build()
            if not ok:
                b.faces.truncate(start)
                del b.parts[n_parts:]
                continue
            new.end = len(b.faces)
            tried.append((p, new, n_parts))
        if not tried:
            continue
        grow()
        old_mask = np.zeros(len(b.faces), dtype=bool)
        for p, _, _ in tried:
            owned(p, old_mask)
        active = np.zeros(len(b.faces), dtype=bool)
        active[n_before:] = True
        removed |= old_mask  # for the trial
        sub = crossings(active)
        removed &= ~old_mask
        hits = np.zeros(len(b.faces), dtype=np.int64)
        for x, y in sub:
            hits[x] += 1
            hits[y] += 1
        old_hits = np.zeros(len(b.faces), dtype=np.int64)
        for x, y in pairs:
            old_hits[x] += 1
            old_hits[y] += 1
        accepted = np.zeros(len(b.faces), dtype=bool)
        every_one = True
        for p, new, n_parts in tried:
            mask = np.zeros(len(b.faces), dtype=bool)
            owned(p, mask)
            if hits[new.start:new.end].sum() < old_hits[mask].sum():
                removed |= mask
                kill(p)
                b.parts.append(new)
                accepted[new.start:new.end] = True
            else:
                every_one = False
                removed[new.start:new.end] = True
                for q in b.parts[n_parts:]:
                    q.alive = False
        pairs = [(x, y) for x, y in pairs if not removed[x] and not removed[y]]
        if accepted.any():
            # with every rebuilt part kept, the kept faces and the new ones are the trial's:
            # its crossings are theirs
            pairs = sorted(set(pairs) | set(sub if every_one else crossings(accepted)))
        if not pairs:
            break
    grow()
    keep = ~removed
    v = b.verts.view().copy()
    f = b.faces.view()[keep]
    pos = np.cumsum(keep) - 1
    return v, f, [(int(pos[x]), int(pos[y])) for x, y in pairs if keep[x] and keep[y]]


def _ancestors(p):
    out = []
    while p.parent is not None:
        p = p.parent
        out.append(p)
    return out



def contour_edges(loops: list) -> np.ndarray:
    """The input contours' edges as vertex id pairs ``(E, 2)`` (the mesh keeps them)."""
    lps = [lp for row in loops for lp in row if len(lp)]
    if not lps:
        return np.zeros((0, 2), np.int64)
    a = np.fromiter((x for lp in lps for x in lp), dtype=np.int64)
    b = np.fromiter((x for lp in lps for x in (*lp[1:], lp[0])), dtype=np.int64)  # (each loop's next vertex)
    return np.ascontiguousarray(np.c_[a, b])


def untangle(v: np.ndarray, f: np.ndarray, pairs, n_fixed: int, protected: np.ndarray):
    """Edge flips and moves of built vertices (ids from ``n_fixed`` on) where faces still
    cross (``pairs``); contour points and edges (``protected``) stay. Returns the vertices,
    faces and the crossing pairs left."""
    from .check import written_crossings

    if not pairs:
        return v, f, []
    from ..geometry.predicates import WELD_DTYPE

    movable = np.zeros(len(v), dtype=bool)
    movable[n_fixed:] = True
    # the built vertices as a file will hold them (float32), so that the core sees the
    # crossings that only the rounding makes; input points stay exact
    v = np.array(v, dtype=np.float64)
    v[n_fixed:] = v[n_fixed:].astype(WELD_DTYPE)
    v, f, left = _core.untangle_by_flips(v, np.ascontiguousarray(f), protected, movable, 32,
                                         [(int(x), int(y)) for x, y in pairs])
    return v, f, written_crossings(v, f, limit=100000)


def _apart(v: np.ndarray, f: np.ndarray, n_fixed: int) -> np.ndarray:
    """Move built vertices (ids from ``n_fixed`` on) that share a float32 position with another
    vertex a little toward the centroid of their neighbours, so that a file reader that
    merges vertices by position sees the same mesh (input points never move)."""
    from .check import coincident_vertices

    groups = coincident_vertices(v)
    if not groups:
        return v
    v = v.copy()
    for _ in range(4):
        nbr: dict = {}
        todo = {int(i) for g in groups for i in g[1:] if i >= n_fixed}
        if not todo:
            break
        mask = np.isin(f, list(todo)).any(axis=1)
        for a, b_, c in f[mask].tolist():
            for x, y, z in ((a, b_, c), (b_, c, a), (c, a, b_)):
                if x in todo:
                    nbr.setdefault(x, set()).update((y, z))
        for x in todo:
            ns = list(nbr.get(x, ()))
            if not ns:
                continue
            d = v[ns].mean(axis=0) - v[x]
            v[x] = v[x] + 0.01 * d
        groups = coincident_vertices(v)
        if not groups:
            break
    return v
