"""The interpolating smoothing's refinement as numpy, the reference for the core's
(``toposlice_core::hermite``, ``_core.hermite_bands``): the implementation that shipped before
the refinement moved into the core, kept here only to check that the core gives the same
vertices, faces and crossings, bit for bit."""

from __future__ import annotations

import numpy as np

from toposlice.mesh.check import written_crossings
from toposlice.mesh.smoothing import tangents


def reference_hermite_bands(v, f, fixed, base_pairs=None, T=None):
    """Split band triangles through Hermite midpoints of their slanted edges (see above).
    ``T``: the tangents of the fixed vertices (the first ones), else from ``f``'s edges.
    Returns the vertices, the faces and the crossing face pairs (None: nothing was refined,
    the crossings are ``f``'s)."""
    fz = v[:, 2]
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    allfix = fixed[a] & fixed[b] & fixed[c]
    # per face: which corner is alone on its slice
    same_ab, same_bc, same_ca = fz[a] == fz[b], fz[b] == fz[c], fz[c] == fz[a]
    band = allfix & ((same_ab & ~same_bc) | (same_bc & ~same_ca) | (same_ca & ~same_ab))
    if not band.any():
        return v, f, None
    n_v = np.int64(len(v))
    n_fixed = int(fixed.sum())
    if T is None:  # vertical tangents of contour points from their neighbours above and below
        T = tangents(v, n_fixed, [reference_tangent_sums(v, f, n_fixed)])
    fb = f[band]
    # rotate each band face so that its lone corner is last: (p, q, r), pq on one slice
    za, zb, zc = fz[fb[:, 0]], fz[fb[:, 1]], fz[fb[:, 2]]
    rot = np.where(za == zb, 0, np.where(zb == zc, 1, 2))
    idx = (np.arange(3)[None, :] + rot[:, None]) % 3
    fb = np.take_along_axis(fb, idx, axis=1)
    p, q, r = fb[:, 0], fb[:, 1], fb[:, 2]
    ek = np.concatenate([np.sort(np.c_[p, r], axis=1), np.sort(np.c_[q, r], axis=1)])
    k1, inv = np.unique(ek[:, 0].astype(np.int64) * n_v + ek[:, 1], return_inverse=True)
    uk = np.c_[k1 // n_v, k1 % n_v]
    inv = inv.ravel()
    x0, x1 = v[uk[:, 0]], v[uk[:, 1]]
    dzu = (x1[:, 2] - x0[:, 2])[:, None]
    lin = 0.5 * (x0 + x1)
    off = dzu / 8.0 * (T[uk[:, 0]] - T[uk[:, 1]])
    off[:, 2] = 0.0
    L = np.linalg.norm(x1 - x0, axis=1, keepdims=True)
    mag = np.linalg.norm(off, axis=1, keepdims=True)
    off *= np.minimum(1.0, 0.25 * L / np.maximum(mag, 1e-300))
    v_lin = np.vstack([v, lin])
    v_new = np.vstack([v, lin + off])
    n_e = len(uk)
    split = np.ones(n_e, dtype=bool)  # edges kept whole where splitting exposes a crossing
    # an edge is split only when every face on it is a band face (no T-junction)
    all_e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    key_all = all_e[:, 0].astype(np.int64) * len(v) + all_e[:, 1]
    key_u = uk[:, 0].astype(np.int64) * len(v) + uk[:, 1]
    key_all = np.sort(key_all)
    n_all = np.searchsorted(key_all, key_u, side="right") - np.searchsorted(key_all, key_u, side="left")
    n_band = np.bincount(inv, minlength=n_e)
    split &= n_all == n_band


    # bend, then undo where it crosses: first the moved midpoints (back to the straight band),
    # then, where a straight split still crosses (two faces folded at a shared vertex), the
    # split itself
    f_new, parent = _split_faces(f, band, fb, inv, split, len(v))
    # crossings the unrefined mesh had already are inherited, not caused here: ignored
    inherited = {(min(a, b), max(a, b)) for a, b in (base_pairs or [])}
    band_ids, other_ids = np.flatnonzero(band), np.flatnonzero(~band)

    def new_pairs(pairs):
        if not inherited or not pairs:
            return pairs
        orig = np.where(parent >= 0, band_ids[np.maximum(parent, 0)], -1)
        orig[parent < 0] = other_ids
        return [(a, b) for a, b in pairs if (min(orig[a], orig[b]), max(orig[a], orig[b])) not in inherited]

    x = v_new.copy()
    reverted = np.zeros(len(x), dtype=bool)
    reverted[: len(v)] = True
    active = parent >= 0  # only pairs with a refined face can have changed
    for _ in range(12):
        pairs = new_pairs(written_crossings(x, f_new, limit=100000, active=active))
        if not pairs:
            break
        faces_bad = np.unique(np.asarray(pairs).ravel())
        verts_bad = np.unique(f_new[faces_bad].ravel())
        ring = np.unique(f_new[np.isin(f_new, verts_bad).any(axis=1)].ravel())
        movable = ring[~reverted[ring]]
        if len(movable):
            x[movable] = v_lin[movable]
            reverted[movable] = True
            # next round: only the faces that moved, and those still crossing
            active = np.isin(f_new, movable).any(axis=1)
            active[faces_bad] = True
            continue
        bad = np.unique(parent[faces_bad])
        bad = bad[bad >= 0]
        e_bad = np.unique(np.concatenate([inv[bad], inv[len(fb) + bad]]))
        if not split[e_bad].any():
            break  # what is left crosses in the unrefined surface too
        split[e_bad] = False
        f_new, parent = _split_faces(f, band, fb, inv, split, len(v))
        active = parent >= 0
    v_out = x
    if not base_pairs and not pairs:
        crossings = []
    elif pairs:  # something new still crosses: find everything
        crossings = written_crossings(v_out, f_new, limit=100000)
    else:  # only the inherited crossings are left, among the faces they involved
        orig = np.where(parent >= 0, band_ids[np.maximum(parent, 0)], -1)
        orig[parent < 0] = other_ids
        involved = np.zeros(len(f), dtype=bool)
        involved[np.asarray(list(inherited), dtype=np.int64).ravel()] = True
        crossings = written_crossings(v_out, f_new, limit=100000, active=involved[orig])
    # drop the midpoints of edges left whole (new vertices only: the input points keep their ids)
    keep = np.ones(len(v_out), dtype=bool)
    keep[len(v):] = np.isin(np.arange(len(v), len(v_out)), f_new)
    remap = np.cumsum(keep) - 1
    return v_out[keep], remap[f_new], crossings


def _split_faces(f, band, fb, inv, split, base):
    """Band faces split through the midpoints of their split slanted edges (1, 2 or 3 faces
    each); ``parent`` gives the band face (index into ``fb``) of each new face, -1 others."""
    p, q, r = fb[:, 0], fb[:, 1], fb[:, 2]
    e1, e2 = inv[: len(fb)], inv[len(fb):]
    s1, s2 = split[e1], split[e2]
    m1, m2 = base + e1, base + e2
    idx = np.arange(len(fb))
    parts = [f[~band]]
    parent = [np.full(int((~band).sum()), -1)]
    both, only1, only2, none = s1 & s2, s1 & ~s2, ~s1 & s2, ~s1 & ~s2
    for mask, faces in (
        (both, lambda k: [np.c_[p[k], q[k], m2[k]], np.c_[p[k], m2[k], m1[k]], np.c_[m1[k], m2[k], r[k]]]),
        (only1, lambda k: [np.c_[p[k], q[k], m1[k]], np.c_[m1[k], q[k], r[k]]]),
        (only2, lambda k: [np.c_[p[k], q[k], m2[k]], np.c_[p[k], m2[k], r[k]]]),
        (none, lambda k: [np.c_[p[k], q[k], r[k]]]),
    ):
        if mask.any():
            for arr in faces(mask):
                parts.append(arr)
                parent.append(idx[mask])
    return np.concatenate(parts).astype(np.int64), np.concatenate(parent)




def reference_tangent_sums(v, f, n_fixed):
    """The numpy version of :func:`toposlice.mesh.smoothing.tangent_sums` (the core's now),
    kept as its oracle: the sums and counts of the neighbours above and below each input point
    along the faces' distinct edges."""
    fz = v[:, 2]
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    n_v = np.int64(max(len(v), 1))
    key = np.unique(e[:, 0].astype(np.int64) * n_v + e[:, 1])
    e = np.c_[key // n_v, key % n_v]
    e = np.concatenate([e, e[:, ::-1]])
    e = e[e[:, 0] < n_fixed]
    src, dst = e[:, 0], e[:, 1]
    dz = fz[dst] - fz[src]
    ids = np.unique(src)
    pos = np.searchsorted(ids, src)
    k = len(ids)
    out = [ids]
    for m in (dz > 0, dz < 0):
        total = np.zeros((k, 3))
        for c in range(3):
            total[:, c] = np.bincount(pos[m], weights=v[dst[m], c], minlength=k)
        out += [total, np.bincount(pos[m], minlength=k).astype(float)]
    return tuple(out)
