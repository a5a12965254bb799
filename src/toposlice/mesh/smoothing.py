"""Smoothing of reconstructed meshes.

- ``"interpolating"``: every band triangle between two slices (two points of one contour, one
  of the next) is split in three through the midpoints of its two slanted edges, placed on the
  cubic Hermite curve between the edge's ends whose tangents (dx/dz, dy/dz) come from the
  neighbouring slices (Catmull–Rom across the stack): the surface keeps every input point and
  every contour edge, and bends between slices as the stack does instead of running straight.
  Parts built by the morph (:mod:`toposlice.mesh.morph`) are smooth already and stay as they
  are. Where the bent surface would cross itself, the midpoints go back to the straight band.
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


def tangent_sums(v, f, n_fixed):
    """What the faces ``f`` contribute to the vertical tangents of the input points (ids below
    ``n_fixed``): ``(ids, up_sum (k, 3), up_n (k,), down_sum (k, 3), down_n (k,))``, the sums
    and counts of the neighbours above and below each point along the faces' distinct edges
    (the core's ``tangent_sums``). Sums of blocks that share no slanted edge add up
    (:func:`tangents`)."""
    from .. import _core

    v = np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 3)
    f = np.ascontiguousarray(f, dtype=np.int64).reshape(-1, 3)
    return _core.tangent_sums(v, f, int(n_fixed))


def tangents(v, n_fixed, sums) -> np.ndarray:
    """Vertical tangents ``(N, 3)`` of the input points (``dz`` = 1) from the blocks'
    :func:`tangent_sums`: the slope from the mean neighbour below to the mean neighbour
    above (zero sideways where the point has none)."""
    n = n_fixed
    sums = list(sums)
    # each block's ids are distinct (ascending), so the sums over the blocks are bincounts of
    # them all, which add in the blocks' order from zero, as block-by-block sums would
    ids = np.concatenate([np.asarray(s[0], dtype=np.int64) for s in sums] or [np.zeros(0, np.int64)])

    def total(k, width):
        w = np.concatenate([np.asarray(s[k], dtype=np.float64).reshape(-1, width) for s in sums] or [np.zeros((0, width))])
        return np.stack([np.bincount(ids, weights=w[:, c], minlength=n) for c in range(width)], axis=1)

    up_sum, up_n, dn_sum, dn_n = total(1, 3), total(2, 1)[:, 0], total(3, 3), total(4, 1)[:, 0]
    base = v[:n]
    U = np.where(up_n[:, None] > 0, up_sum / np.maximum(up_n, 1)[:, None], base)
    D = np.where(dn_n[:, None] > 0, dn_sum / np.maximum(dn_n, 1)[:, None], base)
    T = np.zeros((n, 3))
    span = U[:, 2] - D[:, 2]
    ok = span > 0
    T[ok] = (U[ok] - D[ok]) / span[ok, None]
    T[:, 2] = 1.0
    return T


def _hermite_bands(v, f, fixed, base_pairs=None, T=None):
    """Split band triangles through Hermite midpoints of their slanted edges (see above; the
    refinement is the core's, ``toposlice_core::hermite``). ``fixed``: the input points, which
    must be the first vertices; ``T``: their tangents, else from ``f``'s edges. Returns the
    vertices, the faces and the crossing face pairs (None: nothing was refined, the
    crossings are ``f``'s)."""
    from .. import _core

    fixed = np.ascontiguousarray(fixed, dtype=bool)
    n_fixed = int(fixed.sum())
    if T is None:  # vertical tangents of contour points from their neighbours above and below
        T = tangents(v, n_fixed, [tangent_sums(v, f, n_fixed)])
    sv, sf, crossings = _core.hermite_bands(np.ascontiguousarray(v, dtype=np.float64),
                                            np.ascontiguousarray(f, dtype=np.int64), fixed,
                                            np.ascontiguousarray(T, dtype=np.float64),
                                            [(int(a), int(b)) for a, b in (base_pairs or [])])
    if crossings is None:
        return v, f, None
    return sv, sf, [tuple(p) for p in crossings]


def smooth(vertices, faces, fixed, method: str = "interpolating"):
    """Smooth a mesh.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    fixed : (V,) bool
        The vertices that must not move (input contour points).
    method : {"interpolating", "loop", "none"}

    Returns
    -------
    vertices : (V', 3) float64
    faces : (F', 3) int64
    """
    if method not in SMOOTHING:
        raise OutOfRangeError(f"unknown smoothing {method!r}; allowed: {', '.join(map(repr, SMOOTHING))}")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    return _smooth(v, f, fixed, method)[:2]


def _smooth(v, f, fixed, method, base_pairs=None):
    """``(vertices, faces, crossings)``: the crossing face pairs when the method found them
    (interpolating, where it refined), else None."""
    if method == "none" or len(f) == 0:
        return v, f, None
    if method == "loop":
        remesh = require("trimesh.remesh", purpose="Loop subdivision", extra="mesh")
        nv, nf = remesh.subdivide_loop(v, f, iterations=1)
        return np.asarray(nv, dtype=np.float64), np.asarray(nf, dtype=np.int64), None
    fixed = np.asarray(fixed, dtype=bool)
    if fixed.shape != (len(v),):
        from ..errors import ArgumentError

        raise ArgumentError(f"fixed must be one flag per vertex, shape ({len(v)},), got {fixed.shape}")
    n = int(fixed.sum())
    if fixed[:n].all():
        return _hermite_bands(v, f, fixed, base_pairs)
    # the refinement takes the fixed vertices first: renumber, refine, number back
    perm = np.concatenate([np.flatnonzero(fixed), np.flatnonzero(~fixed)])
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    sv, sf, pairs = _hermite_bands(v[perm], inv[f], fixed[perm], base_pairs)
    back = np.concatenate([perm, np.arange(len(v), len(sv))])
    out = np.empty_like(sv)
    out[back] = sv
    return out, back[sf], pairs
