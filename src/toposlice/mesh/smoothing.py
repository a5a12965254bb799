"""Smoothing of reconstructed meshes.

- ``"interpolating"``: every triangle is split in four (new vertices at edge midpoints), then
  Taubin's λ|μ smoothing (non-shrinking) moves every vertex except the input contours' points,
  which stay fixed: the smooth surface still passes through every input contour.
- ``"loop"``: Loop subdivision (the paper's; through trimesh), approximating: the surface no
  longer passes through the input contours.
- ``"none"``: the initial mesh.
"""

from __future__ import annotations

import numpy as np

from ..errors import OutOfRangeError
from ..io._common import require

__all__ = ["SMOOTHING", "smooth"]

SMOOTHING = ("interpolating", "loop", "none")


def _subdivide_midpoint(v, f, fixed):
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    key = edges[:, 0] * np.int64(len(v)) + edges[:, 1]
    ukey, inv = np.unique(key, return_inverse=True)
    uniq = np.c_[ukey // len(v), ukey % len(v)]
    mids = 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])
    base = len(v)
    m = base + inv.reshape(3, -1).T  # midpoint ids of edges (01, 12, 20) per face
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = m[:, 0], m[:, 1], m[:, 2]
    nf = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    return np.vstack([v, mids]), nf, np.concatenate([fixed, np.zeros(len(uniq), bool)])


def _taubin(v, f, fixed, iterations=10, lam=0.5, mu=-0.53):
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    key = np.unique(edges[:, 0] * np.int64(len(v)) + edges[:, 1])
    i, j = key // len(v), key % len(v)
    deg = np.bincount(np.concatenate([i, j]), minlength=len(v)).astype(float)
    deg[deg == 0] = 1
    free = ~fixed
    x = v.copy()
    for _ in range(iterations):
        for w in (lam, mu):
            acc = np.stack([np.bincount(i, weights=x[j, k], minlength=len(x))
                            + np.bincount(j, weights=x[i, k], minlength=len(x)) for k in range(3)], axis=1)
            lap = acc / deg[:, None] - x
            x[free] += w * lap[free]
    return x


def smooth(vertices, faces, fixed, method: str = "interpolating", *, iterations: int = 10):
    """Smooth a mesh; ``fixed`` marks the vertices that must not move (input contour points)."""
    if method not in SMOOTHING:
        raise OutOfRangeError(f"unknown smoothing {method!r}; allowed: {', '.join(map(repr, SMOOTHING))}")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if method == "none" or len(f) == 0:
        return v, f
    if method == "loop":
        remesh = require("trimesh.remesh", purpose="Loop subdivision", extra="mesh")
        nv, nf = remesh.subdivide_loop(v, f, iterations=1)
        return np.asarray(nv, dtype=np.float64), np.asarray(nf, dtype=np.int64)
    v2, f2, fixed2 = _subdivide_midpoint(v, f, np.asarray(fixed, dtype=bool))
    x = _taubin(v2, f2, fixed2, iterations=iterations)
    return _untangle(x, v2, f2), f2


def _untangle(x, base, f, rounds: int = 8):
    """Where smoothing made the surface cross itself, move the vertices of the crossing faces
    (and their neighbours) back to the unsmoothed surface, which does not cross itself."""
    from .check import self_intersections

    x = x.copy()
    reverted = np.zeros(len(x), dtype=bool)
    for _ in range(rounds):
        pairs = self_intersections(x, f, limit=100000)
        if not pairs:
            return x
        bad = np.unique(f[np.array(pairs).ravel()].ravel())
        ring = np.isin(f, bad).any(axis=1)
        idx = np.unique(f[ring].ravel())
        idx = idx[~reverted[idx]]
        if len(idx) == 0:
            return x  # what is left crosses in the unsmoothed surface too
        x[idx] = base[idx]
        reverted[idx] = True
    return x
