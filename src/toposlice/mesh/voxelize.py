"""Voxel masks of closed meshes, for dose-volume work: the mesh is cut at every voxel layer's
centre plane and each section's regions are filled (even-odd, so holes stay empty)."""

from __future__ import annotations

import os

import numpy as np

from ..errors import ToposliceError
from ..geometry.predicates import TOLERANCES
from ..io._common import require

__all__ = ["voxel_mask", "write_mask"]


def voxel_mask(vertices, faces, spacing, origin=None, shape=None):
    """Boolean mask of a closed mesh on a regular grid.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
    spacing : float or (3,) float
        Voxel size along x, y, z.
    origin : (3,) float, optional
        Centre of voxel (0, 0, 0); default: the mesh's minimum corner (a half voxel in).
    shape : (3,) int, optional
        Default: enough voxels to cover the mesh.

    Returns
    -------
    mask : (I, J, K) bool
        ``mask[i, j, k]`` is the voxel centred at ``origin + (i, j, k) * spacing``.
    origin : (3,) float64
    """
    from ..evaluation import _section

    draw = require("skimage.draw", purpose="voxel masks", extra="nifti")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    sp = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,)).copy()
    lo, hi = v.min(axis=0), v.max(axis=0)
    o = np.asarray(origin, dtype=np.float64) if origin is not None else lo + 0.5 * sp
    from ..errors import ArgumentError, LimitError
    from ..limits import MAX_MASK_VOXELS

    if not (np.all(np.isfinite(sp)) and np.all(sp > 0)):
        raise ArgumentError(f"spacing must be positive and finite, got {spacing!r}")
    if len(v) == 0:
        raise ArgumentError("the mesh has no vertices")
    est = np.ceil((hi - o) / sp) + 1 if shape is None else np.asarray(shape, dtype=np.float64)
    if not np.all(np.isfinite(est)) or float(np.prod(np.maximum(est, 1))) > MAX_MASK_VOXELS:
        raise LimitError(f"a mask of voxel size {spacing} would have {float(np.prod(np.maximum(est, 1))):.3g} voxels, "
                         f"more than the limit of {MAX_MASK_VOXELS:.3g} (toposlice.limits.MAX_MASK_VOXELS); "
                         "use a larger voxel size (--voxel)", limit="MAX_MASK_VOXELS")
    n = tuple(int(x) for x in shape) if shape is not None else tuple(int(x) for x in est)
    mask = np.zeros(n, dtype=bool)
    e_all = np.sort(np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    edges, inv = np.unique(e_all, axis=0, return_inverse=True)
    face_edges = inv.reshape(-1, 3)
    z = v[:, 2]
    uv = v[:, :2]
    for k in range(n[2]):
        h = o[2] + k * sp[2]
        if h <= z.min() or h >= z.max():
            continue
        # nudge the plane off vertices
        while np.min(np.abs(z - h)) < TOLERANCES.level_rel * max(sp[2], TOLERANCES.min_abs):
            h += TOLERANCES.voxel_plane_rel * sp[2]
        loops, _ = _section(v, uv, z, f, edges, face_edges, h)
        layer = np.zeros(n[:2], dtype=bool)
        for c in loops:
            rr, cc = draw.polygon((c[:, 0] - o[0]) / sp[0], (c[:, 1] - o[1]) / sp[1], shape=n[:2])
            m = np.zeros(n[:2], dtype=bool)
            m[rr, cc] = True
            layer ^= m
        mask[:, :, k] = layer
    return mask, o


def write_mask(path, mask, origin, spacing, *, coordinates: str = "lps") -> None:
    """Write a mask as NIfTI (.nii / .nii.gz). Coordinates are patient LPS (DICOM) by default
    and written as NIfTI's RAS (x and y negated)."""
    nib = require("nibabel", purpose="writing NIfTI masks", extra="nifti")
    p = os.fspath(path)
    if not p.lower().endswith((".nii", ".nii.gz")):
        raise ToposliceError(f"{p}: a mask is written as .nii or .nii.gz")
    sp = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,))
    aff = np.diag([sp[0], sp[1], sp[2], 1.0])
    aff[:3, 3] = origin
    if coordinates == "lps":
        aff = np.diag([-1.0, -1.0, 1.0, 1.0]) @ aff
    from ..io._common import atomic_path

    with atomic_path(p) as tmp:
        nib.save(nib.Nifti1Image(np.asarray(mask, dtype=np.uint8), aff), tmp)
