"""The exception hierarchy of toposlice.

Every error that toposlice raises on purpose is a :class:`ToposliceError`. Errors about bad
input are also :class:`ValueError`, so that generic code that catches ``ValueError`` keeps
working. The Rust core maps its error enum onto these classes by name.
"""

from __future__ import annotations

__all__ = [
    "ToposliceError",
    "InvalidTreeError",
    "InfeasibleSingularitiesError",
    "TooLargeError",
    "OutOfRangeError",
    "InternalError",
]


class ToposliceError(Exception):
    """Base class of every error raised by toposlice."""


class InvalidTreeError(ToposliceError, ValueError):
    """A contour tree (parent list) that is not a forest under the VHC.

    Raised for a parent index out of range, a cycle, or an entry that is not an integer.
    """


class InfeasibleSingularitiesError(ToposliceError, ValueError):
    """A number of singular points that no candidate of the interspace can have.

    It must have the parity of ``m + n`` and lie between the interspace's minimum and
    ``m + n`` (every contour vanishing).
    """


class TooLargeError(ToposliceError):
    """An exact computation beyond what this version can do in reasonable time or memory."""


class OutOfRangeError(ToposliceError, IndexError):
    """An index or argument outside its range."""


class InternalError(ToposliceError, RuntimeError):
    """A bug inside toposlice (a failed internal check in the core). Please report it."""
