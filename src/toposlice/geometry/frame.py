"""The frame of a stack whose planes are not axial (sagittal, coronal, oblique).

toposlice works in the planes' own frame: a slice is a plane ``z = const`` and its contours
are ``(x, y)`` in that plane. A reader whose planes are not axial planes of the patient
(sagittal or coronal RTSTRUCT contours, an oblique label volume) rotates the points into a
frame in which they are, and records that frame in ``stack.source["frame"]``: a 4 × 4 matrix,
as nested lists, that maps the stack's ``(x, y, z, 1)`` to patient coordinates. The frame is a
rotation (orthonormal, determinant +1) and a translation, so lengths, areas and volumes, the
contour trees and every ranking are the same in both frames, and the orientation of faces is
kept. :func:`toposlice.reconstruct` returns vertices (and singular points) in patient
coordinates. A stack without ``"frame"`` is already in patient coordinates.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import FormatError

__all__ = ["FRAME_TOLERANCE", "AXIAL_ANGLE", "FITTED_AXIAL_ANGLE", "plane_frame", "frame_matrix", "stack_frame", "to_patient", "is_axial"]

#: How far from orthonormal (largest entry of ``R.T @ R - I``) a stored frame may be.
FRAME_TOLERANCE = 1e-6
#: A plane normal within this angle (radians) of the z axis is axial: the orientation of an
#: image (its affine or direction cosines, stored with a few digits).
AXIAL_ANGLE = 1e-6
#: The same for a normal fitted to contour points (RTSTRUCT): within this angle the planes
#: are taken as axial, and a contour that leaves its plane is named as not axial.
FITTED_AXIAL_ANGLE = 1e-3


def is_axial(normal, angle: float = AXIAL_ANGLE) -> bool:
    """Whether planes with this normal are axial planes (normal within ``angle`` radians of
    ±z)."""
    n = np.asarray(normal, dtype=np.float64)
    return bool(np.linalg.norm(n[:2]) <= angle * np.linalg.norm(n))


def plane_frame(normal) -> np.ndarray:
    """A rotation whose third column is the unit ``normal``.

    Parameters
    ----------
    normal : (3,) float
        The planes' normal (any length, not zero).

    Returns
    -------
    (3, 3) float64
        Columns ``e1, e2, e3``: ``e3`` the unit normal, ``e1`` the patient axis least aligned
        with it (the first of equals) made orthogonal to it, ``e2 = e3 × e1``; determinant +1.
        For sagittal planes (normal +x) the in-plane axes are patient y and z.

    Examples
    --------
    >>> plane_frame([1.0, 0.0, 0.0]).round(12).tolist()
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    n = np.asarray(normal, dtype=np.float64).reshape(3)
    length = float(np.linalg.norm(n))
    if not math.isfinite(length) or length == 0.0:
        raise ValueError(f"a plane normal must be finite and not zero, got {n.tolist()}")
    e3 = n / length
    axis = int(np.argmin(np.abs(e3)))
    e1 = np.zeros(3)
    e1[axis] = 1.0
    e1 -= e3 * float(e1 @ e3)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e3, e1)
    return np.column_stack([e1, e2, e3])


def frame_matrix(rotation: np.ndarray, origin=(0.0, 0.0, 0.0)) -> list:
    """The 4 × 4 stack-to-patient matrix (nested lists, JSON-ready) of a rotation and origin."""
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = origin
    return m.tolist()


def stack_frame(stack_or_source) -> tuple[np.ndarray, np.ndarray] | None:
    """``(R (3, 3), t (3,))`` of a stack's frame (``patient = R @ local + t``), or None when
    the stack is in patient coordinates. A malformed ``source["frame"]`` raises
    :class:`~toposlice.errors.FormatError` naming the source's file."""
    src = stack_or_source if isinstance(stack_or_source, dict) else stack_or_source.source
    frame = src.get("frame")
    if frame is None:
        return None
    where = src.get("path") or "stack"
    try:
        m = np.array(frame, dtype=np.float64)
    except (TypeError, ValueError):
        m = None
    if m is None or m.shape != (4, 4) or not np.isfinite(m).all():
        raise FormatError(f"{where}: source frame must be a 4 x 4 matrix of finite numbers (stack to patient)")
    r, t = m[:3, :3], m[:3, 3]
    if (np.abs(m[3] - [0, 0, 0, 1]).max() > 0 or np.abs(r.T @ r - np.eye(3)).max() > FRAME_TOLERANCE
            or np.linalg.det(r) < 0):
        raise FormatError(f"{where}: source frame must be a rotation (orthonormal, determinant +1) and a "
                          "translation, with last row 0 0 0 1")
    return r, t


def to_patient(points: np.ndarray, frame) -> np.ndarray:
    """Points ``(n, 3)`` of the stack's frame in patient coordinates (``frame`` from
    :func:`stack_frame`; None leaves them as they are)."""
    if frame is None:
        return points
    r, t = frame
    return np.asarray(points, dtype=np.float64) @ r.T + t
