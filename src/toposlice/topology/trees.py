"""Normalisation of contour-tree arguments (SPEC §2)."""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

from .. import _core
from ..errors import InvalidTreeError, TooLargeError

__all__ = ["TreeLike", "as_parent_list"]

#: An ``int`` (that many contours side by side) or a parent list (``-1`` is the VHC).
TreeLike = int | Sequence[int] | np.ndarray

MAX_CONTOURS = 1_000_000


def as_parent_list(tree: TreeLike, side: str | None = None) -> list[int]:
    """Return the parent list of a contour-tree argument, validated.

    Parameters
    ----------
    tree : int or (n,) sequence of int
        ``n`` (shorthand for ``n`` contours side by side, ``[-1] * n``) or a parent list:
        entry ``j`` is the index of contour ``j``'s parent, ``-1`` for the VHC.
    side : {"lower", "upper"}, optional
        Named in error messages.

    Returns
    -------
    list of int
        The parent list.

    Raises
    ------
    InvalidTreeError
        For a negative count, a non-integer entry, a parent out of range or a cycle.

    Examples
    --------
    >>> as_parent_list(3)
    [-1, -1, -1]
    >>> as_parent_list([-1, -1, -1, 2])
    [-1, -1, -1, 2]
    """
    where = f"{side} slice: " if side else ""
    if isinstance(tree, (bool, np.bool_)):
        raise InvalidTreeError(f"{where}expected a number of contours or a parent list, got {tree!r}")
    if isinstance(tree, numbers.Integral):
        n = int(tree)
        if n < 0:
            raise InvalidTreeError(f"{where}the number of contours cannot be negative (got {n})")
        if n > MAX_CONTOURS:
            raise TooLargeError(f"{where}{n} contours is more than toposlice handles ({MAX_CONTOURS})")
        return [-1] * n
    if isinstance(tree, (str, bytes)) or not isinstance(tree, (Sequence, np.ndarray)):
        raise InvalidTreeError(
            f"{where}expected a number of contours or a parent list, got {type(tree).__name__}"
        )
    arr = np.asarray(tree)
    if arr.ndim != 1 and arr.size > 0:
        raise InvalidTreeError(f"{where}a parent list must be one-dimensional, got shape {arr.shape}")
    parents: list[int] = []
    for j, p in enumerate(arr.tolist() if arr.size else []):
        if isinstance(p, bool) or not isinstance(p, numbers.Integral):
            if isinstance(p, float) and p.is_integer():
                p = int(p)
            else:
                raise InvalidTreeError(f"{where}entry {j} of the parent list is {p!r}, not an integer")
        p = int(p)
        if not -(2**62) < p < 2**62:  # beyond what the core's integers hold: out of range anyway
            raise InvalidTreeError(
                f"{where}invalid contour tree: contour {j} has parent {p}, which is out of range"
            )
        parents.append(p)
    if len(parents) > MAX_CONTOURS:
        raise TooLargeError(f"{where}{len(parents)} contours is more than toposlice handles ({MAX_CONTOURS})")
    _core.validate_tree(parents, side)
    return parents
