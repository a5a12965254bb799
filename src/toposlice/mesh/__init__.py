"""Meshes from contour stacks (issue 5, in progress): band tiling and mesh checks."""

from .check import MeshReport, check_mesh, mesh_area, mesh_volume
from .tiling import Band, tile

__all__ = ["Band", "MeshReport", "check_mesh", "mesh_area", "mesh_volume", "tile"]
