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
    "ContourError",
    "FormatError",
    "MissingDependencyError",
    "InfeasibleConstraintError",
    "OptionError",
    "ArgumentError",
    "LimitError",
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


class ContourError(ToposliceError, ValueError):
    """A contour or slice that breaks the rules of SPEC §1 (it names file, slice and contour).

    Attributes
    ----------
    path : str or None
        The file the stack came from.
    slice : int or None
        Index of the slice in the stack (sorted by z, lowest first).
    z : float or None
        Height of the slice.
    contours : tuple of int
        Input positions of the contours involved.
    """

    def __init__(self, message: str, *, path=None, slice=None, z=None, contours=()):
        super().__init__(message)
        self.path = path
        self.slice = slice
        self.z = z
        self.contours = tuple(contours)


class FormatError(ToposliceError, ValueError):
    """A file that cannot be read as the format it claims (or no known format)."""


class MissingDependencyError(ToposliceError, ImportError):
    """An optional package needed for this format is not installed."""


class InfeasibleConstraintError(ToposliceError, ValueError):
    """A global constraint (components, genus, singular points) that no topology meets."""


class OptionError(ToposliceError, TypeError):
    """An option (keyword argument) that the chosen reader or function does not take, or an
    argument of the wrong type. ``options`` names the options concerned."""

    def __init__(self, message: str, *, options=()):
        super().__init__(message)
        self.options = tuple(options)


class LimitError(ToposliceError, MemoryError):
    """Input or work beyond a documented limit (:mod:`toposlice.limits`), refused before the
    memory or time is taken. ``limit`` names it."""

    def __init__(self, message: str, *, limit: str | None = None):
        super().__init__(message)
        self.limit = limit


class ArgumentError(ToposliceError, ValueError):
    """An argument of a function with a value it cannot take (the message names it)."""
