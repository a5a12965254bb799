"""Meshes from contour stacks (issue 5, in progress): the tiling of bands between contours."""

from .tiling import Band, tile

__all__ = ["Band", "tile"]
