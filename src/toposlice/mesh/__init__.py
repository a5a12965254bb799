"""Meshes from contour stacks: the reconstruction (``reconstruct``, its stages in
:mod:`~toposlice.mesh.pipeline`), band tiling and mesh checks (see ``docs/architecture.md``)."""

from .check import MeshReport, check_mesh, mesh_area, mesh_volume
from .tiling import Band, tile

__all__ = ["Band", "MeshReport", "check_mesh", "mesh_area", "mesh_volume", "tile"]
