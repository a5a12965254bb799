"""Planar geometry of slices: tolerances and predicates in one place."""

from .predicates import (
    MIN_TOL,
    REL_TOL,
    contour_defects,
    containment_parents,
    signed_area,
    split_self_touching,
    tolerance_for,
)

__all__ = [
    "MIN_TOL",
    "REL_TOL",
    "contour_defects",
    "containment_parents",
    "signed_area",
    "split_self_touching",
    "tolerance_for",
]
