"""Geometric predicates and tolerances of toposlice (the only place that defines them).

Distances below a slice's tolerance count as zero: two points closer than that are one point,
a point closer than that to an edge lies on it. The tolerance of a slice is
``REL_TOL * max(1, largest absolute coordinate)`` (for coordinates in mm, 1e-9 mm per mm of
extent: 0.5 nm for a 500 mm field of view). The kernels are in the Rust core
(``toposlice-core/src/geometry.rs``), which uses the same constants.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import _core

__all__ = [
    "REL_TOL",
    "MIN_TOL",
    "tolerance_for",
    "signed_area",
    "successors",
    "inside_region",
    "contour_defects",
    "containment_parents",
    "split_self_touching",
    "separate_touching",
    "TOUCH_SEPARATION",
    "WELD_DTYPE",
    "Tolerances",
    "TOLERANCES",
]

#: Relative distance tolerance (times the extent of the coordinates); ``TOLERANCES.rel``.
REL_TOL = 1e-9
#: Smallest absolute distance tolerance; ``TOLERANCES.min_abs``.
MIN_TOL = 1e-12
#: Contours of one slice that touch at a shared point are moved apart there by this fraction
#: of the shorter neighbouring edge (each into its own region), so that the mesh does not
#: pinch once a file reader merges vertices by position.
TOUCH_SEPARATION = 1e-3  # TOLERANCES.touch_separation
#: Mesh files store coordinates as float32 (STL): the checks merge vertices whose float32
#: coordinates are equal, as a file reader would.
WELD_DTYPE = np.float32


@dataclass(frozen=True)
class Tolerances:
    """Every tolerance of toposlice, in one place (the core's are mirrored: ``rel``,
    ``min_abs``, ``contact_rel``, ``shared_vertex_rel`` and ``inside_rel`` equal
    ``toposlice._core.TOLERANCES``, which a test checks).

    Attributes
    ----------
    rel, min_abs : float
        A slice's distance tolerance is ``rel * max(1, largest coordinate)``, at least
        ``min_abs`` (:func:`tolerance_for`).
    contact_rel, shared_vertex_rel, inside_rel : float
        Mesh crossings (core ``meshcheck``): distances below ``contact_rel`` times the
        triangles' size are contact; with a shared vertex, a meeting within
        ``shared_vertex_rel`` of it is contact there; a crossing point lies ``inside_rel``
        inside a triangle.
    touch_separation : float
        Contours that share a point move apart by this fraction of the shorter edge there.
    field_zero_rel : float
        A morph field value within this fraction of the field's largest is moved off zero (no
        extracted vertex exactly on a grid node).
    field_off_node : float
        The morph's zero set is kept this fraction of a grid step (and of the thinnest
        contour's width) off the grid nodes.
    dome_close_rel : float
        A dome's field closes this fraction of its inradius below zero at its apex.
    level_rel : float
        Two heights within this fraction of the stack's extent are one level (morph grids,
        loops on a slice).
    voxel_plane_rel : float
        Voxel centres are kept this fraction of a voxel off the contour planes.
    """

    rel: float = 1e-9
    min_abs: float = 1e-12
    contact_rel: float = 1e-9
    shared_vertex_rel: float = 1e-6
    inside_rel: float = 1e-9
    touch_separation: float = 1e-3
    field_zero_rel: float = 1e-9
    field_off_node: float = 0.02
    dome_close_rel: float = 1e-6
    level_rel: float = 1e-9
    voxel_plane_rel: float = 1e-7


#: The tolerances in use.
TOLERANCES = Tolerances()


def tolerance_for(contours: Sequence[np.ndarray]) -> float:
    """Distance tolerance for a set of contours (see the module notes).

    Examples
    --------
    >>> round(tolerance_for([np.array([[0.0, 0.0], [500.0, 0.0], [0.0, 10.0]])]), 15)
    5e-07
    """
    m = 1.0
    for c in contours:
        if len(c):
            m = max(m, float(np.abs(c).max()))
    return max(REL_TOL * m, MIN_TOL)


def successors(a: np.ndarray) -> np.ndarray:
    """The next element of each along the first axis, cyclically (``a[1:]`` then ``a[0]``):
    the far end of each edge of a closed polygon. The same array as ``np.roll(a, -1, axis=0)``,
    without its overhead (called for every contour)."""
    a = np.asarray(a)
    return np.concatenate((a[1:], a[:1]))


def signed_area(points: np.ndarray) -> float:
    """Signed area of a closed polygon (shoelace formula).

    Parameters
    ----------
    points : (n, 2) float64
        Vertices in order; the closing edge is implied.

    Returns
    -------
    float
        Positive when the vertices run counter-clockwise (x to the right, y up).

    Examples
    --------
    >>> signed_area(np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float))
    2.0
    >>> signed_area(np.array([[0, 0], [0, 1], [2, 1], [2, 0]], float))
    -2.0
    """
    p = np.asarray(points, dtype=np.float64)
    if len(p) < 3:
        return 0.0
    q = p - p[0]
    x, y = q[:, 0], q[:, 1]
    return 0.5 * float(np.dot(x, successors(y)) - np.dot(successors(x), y))


def perimeter(points: np.ndarray) -> float:
    """Length of a closed polygon ``(n, 2)`` (the closing edge included)."""
    p = np.asarray(points, dtype=np.float64)
    return float(np.linalg.norm(successors(p) - p, axis=1).sum())


def mean_width(points: np.ndarray) -> float:
    """Mean width of a closed polygon, ``2 |area| / perimeter`` (the radius of a circle; half
    the width of a long thin strip)."""
    return 2.0 * abs(signed_area(points)) / max(perimeter(points), 1e-300)


def nearest_on_polygon(pts: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest point of the closed polygon ``poly (n, 2)`` to each of ``pts (m, 2)``, and
    the distances: ``((m, 2), (m,))`` (Rust core).

    Examples
    --------
    >>> sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    >>> q, d = nearest_on_polygon(np.array([[1.0, -1.0], [1.0, 1.5]]), sq)
    >>> q.tolist(), d.tolist()
    ([[1.0, 0.0], [1.0, 2.0]], [1.0, 0.5])
    """
    q = np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
    a = np.ascontiguousarray(np.asarray(poly, dtype=np.float64).reshape(-1, 2))
    return _core.nearest_on_polygon(q, a)


def inside_region(pts: np.ndarray, contours: Sequence[np.ndarray]) -> np.ndarray:
    """Whether each of ``pts (m, 2)`` lies in the region bounded by ``contours`` (even-odd:
    inside an outer contour and not in its holes): ``(m,) bool``.

    Examples
    --------
    >>> sq = lambda s: np.array([[-s, -s], [s, -s], [s, s], [-s, s]], float)
    >>> inside_region(np.array([[0.0, 0.0], [1.5, 0.0], [3.0, 0.0]]), [sq(2), sq(1)]).tolist()
    [False, True, False]
    """
    q = np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
    cs = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in contours]
    if not cs:
        return np.zeros(len(q), dtype=bool)
    p, o = _pack(cs)
    return _core.inside_region(q, p, o)  # (a ray toward +x crosses an odd number of edges)


def _pack(contours: Sequence[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """Contours one after another as one (N, 2) float64 array, with offsets (the core's layout)."""
    offsets = [0]
    for c in contours:
        offsets.append(offsets[-1] + len(c))
    pts = np.ascontiguousarray(np.vstack(contours) if contours else np.zeros((0, 2)), dtype=np.float64)
    return pts, offsets


def contour_defects(contours: Sequence[np.ndarray], tol: float | None = None) -> list[tuple]:
    """Self-intersections and crossings among the contours of one slice.

    Returns
    -------
    list of tuple
        ``(what, kind, contour_a, edge_a, contour_b, edge_b, x, y)`` with ``what`` in
        ``{"self", "crossing"}`` and ``kind`` in ``{"cross", "touch", "overlap"}``, sorted by
        the contours and edges involved. Two contours that touch at a point are not a defect;
        a contour touching itself is.
    """
    if tol is None:
        tol = tolerance_for(contours)
    pts, off = _pack(contours)
    return _core.slice_defects(pts, off, tol)


def containment_parents(contours: Sequence[np.ndarray], tol: float | None = None):
    """The contour tree of a slice: parent of each contour by containment (SPEC §2).

    Returns
    -------
    (list of int, tuple or None)
        The parent list (``-1`` for the VHC) and ``None``, or ``([], defect)`` when two
        contours coincide.
    """
    if tol is None:
        tol = tolerance_for(contours)
    pts, off = _pack(contours)
    return _core.containment_parents(pts, off, tol)


def split_self_touching(points: np.ndarray, tol: float) -> list[np.ndarray]:
    """Split a contour that touches itself (a keyhole or a pinch) into simple rings.

    Vertices on non-adjacent edges are inserted into those edges, the ring is cut at repeated
    vertices, and rings of zero area (the keyhole's channel) are dropped.
    """
    return _core.split_self_touching(np.ascontiguousarray(points, dtype=np.float64), tol)


def separate_touching(contours: list, tol: float) -> int:
    """Move apart, in place, the points that two contours of one slice share (within ``tol``):
    the smaller contour's point moves into its own region (away from a sibling, and from the
    contour that holds it) by :data:`TOUCH_SEPARATION` times its
    shorter neighbouring edge (at least 1e-6 of the coordinates' size, which float32 keeps
    apart). ``contours``: counter-clockwise ``(n, 2)`` float64 arrays. Returns how many moved.
    """
    if len(contours) < 2:
        return 0
    pts = np.vstack(contours)
    key = np.round(pts / max(tol, MIN_TOL)).astype(np.int64)
    # the groups of points with one key, in the order of their keys (x, then y), each in the
    # order of the points (a stable sort)
    order = np.lexsort((key[:, 1], key[:, 0]))
    sk = key[order]
    starts = np.flatnonzero(np.concatenate(([True], (sk[1:] != sk[:-1]).any(axis=1), [True])))
    shared = np.flatnonzero(np.diff(starts) > 1)
    if len(shared) == 0:
        return 0  # no point shared (most slices)
    owner = np.concatenate([np.full(len(c), k) for k, c in enumerate(contours)])
    local = np.concatenate([np.arange(len(c)) for c in contours])
    scale = max(1.0, float(np.abs(pts).max()))
    area = np.array([abs(signed_area(c)) for c in contours])
    moved = 0
    for g in shared:
        ids = order[starts[g]:starts[g + 1]]
        ids = ids[np.argsort(-area[owner[ids]], kind="stable")]
        seen = {int(owner[ids[0]])}
        for q in ids[1:]:
            k, i = int(owner[q]), int(local[q])
            if k in seen:
                continue
            seen.add(k)
            c = contours[k]
            prv, nxt = c[i - 1], c[(i + 1) % len(c)]
            e1, e2 = c[i] - prv, nxt - c[i]
            step = max(TOUCH_SEPARATION * min(np.hypot(*e1), np.hypot(*e2)), 1e-6 * scale)
            # inward: left of the direction of travel (counter-clockwise contours)
            n = np.array([-e1[1], e1[0]]) / max(np.hypot(*e1), 1e-300) + np.array([-e2[1], e2[0]]) / max(np.hypot(*e2), 1e-300)
            if np.hypot(*n) < 1e-12:
                n = np.array([-e2[1], e2[0]])
            c[i] = c[i] + step * n / np.hypot(*n)
            moved += 1
    return moved
