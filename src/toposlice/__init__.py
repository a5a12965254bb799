"""toposlice: closed surfaces from planar cross-sections, honest about topology.

Between two slices, how the contours connect is ambiguous. toposlice enumerates every possible
correspondence (every Reeb graph of the interspace), counts them exactly, and lets you choose.

>>> import toposlice
>>> toposlice.count_candidates(7, 6, singularities=3)
670320
"""

from ._core import __version__
from .errors import (
    ContourError,
    FormatError,
    InfeasibleConstraintError,
    MissingDependencyError,
    InfeasibleSingularitiesError,
    InternalError,
    InvalidTreeError,
    OutOfRangeError,
    ToposliceError,
    TooLargeError,
    OptionError,
    ArgumentError,
    LimitError,
)
from .io import list_structures, load, save
from .mesh.reconstruct import PlacedSingularPoint, Reconstruction, reconstruct
from .mesh.voxelize import ImageGrid
from .io.reference import read_grid
from .stack import ContourStack, Interspace, Slice
from .topology import (
    Candidate,
    SingularPoint,
    candidate_census,
    count_candidates,
    enumerate_candidates,
    minimum_singularities,
)

__all__ = [
    "__version__",
    "load",
    "save",
    "list_structures",
    "ContourStack",
    "reconstruct",
    "Reconstruction",
    "PlacedSingularPoint",
    "ImageGrid",
    "read_grid",
    "Slice",
    "Interspace",
    "Candidate",
    "SingularPoint",
    "candidate_census",
    "count_candidates",
    "enumerate_candidates",
    "minimum_singularities",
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
