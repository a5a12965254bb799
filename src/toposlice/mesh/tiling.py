"""Optimal tiling of the band between two contours (Fuchs, Kedem, Uselton 1977).

The band is the strip of triangles joining a lower and an upper contour, each triangle made of
one contour edge and two spans; of all such strips the one of least total area (in 3D) is
chosen, exactly, in O(m n log n) by the Rust core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core

__all__ = ["Band", "tile"]


@dataclass(frozen=True)
class Band:
    """A tiled band.

    Attributes
    ----------
    vertices : (m + n, 3) float64
        The lower contour's points at ``z_lower``, then the upper contour's at ``z_upper``.
    faces : (m + n, 3) int64
        Triangles, oriented outward when both contours run counter-clockwise and the lower one
        is below (a band around material).
    area : float
        Total area of the triangles.
    """

    vertices: np.ndarray
    faces: np.ndarray
    area: float


def tile(lower: np.ndarray, z_lower: float, upper: np.ndarray, z_upper: float) -> Band:
    """The minimal-area band between two contours.

    Parameters
    ----------
    lower, upper : (m, 2) and (n, 2) float64
        Closed contours (the closing edge implied), at least 3 points each. They are tiled as
        given; pass both counter-clockwise for an outward band.
    z_lower, z_upper : float
        Heights of the two contours.

    Returns
    -------
    Band

    Examples
    --------
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> b = tile(sq, 0.0, sq, 1.0)
    >>> b.faces.shape, round(b.area, 6)
    ((8, 3), 4.0)
    """
    p = np.ascontiguousarray(lower, dtype=np.float64)
    q = np.ascontiguousarray(upper, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or q.ndim != 2 or q.shape[1] != 2:
        raise ValueError("contours must have shape (n, 2)")
    area, faces = _core.tile(p, float(z_lower), q, float(z_upper))
    verts = np.vstack([np.c_[p, np.full(len(p), float(z_lower))], np.c_[q, np.full(len(q), float(z_upper))]])
    return Band(vertices=verts, faces=np.asarray(faces, dtype=np.int64).reshape(-1, 3), area=float(area))
