"""Voxel masks of closed meshes, for dose-volume work.

A mask is computed on an :class:`ImageGrid`: the voxel centres of an image, in patient
coordinates, with any origin, spacing and direction (oblique grids included). The grid of a
CT or MR image is read by :func:`toposlice.io.reference.read_grid`; :meth:`ImageGrid.covering`
makes the default axis-aligned grid around a mesh. The voxels are classified in the core
(``_core.voxelize``): rays along the grid's first axis through each row of voxel centres,
with the winding number of the mesh at each centre, so the mask is the union of the
components with their cavities left empty.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..errors import ArgumentError, LimitError, ToposliceError
from ..io._common import require

__all__ = ["ImageGrid", "voxel_mask", "mask_on_grid", "write_mask", "MASK_FORMATS"]

#: The mask files written, by extension: NIfTI (nibabel), NRRD and MetaImage
#: (SimpleITK; .mha, one file).
MASK_FORMATS = (".nii", ".nii.gz", ".nrrd", ".mha")


@dataclass(frozen=True, eq=False)
class ImageGrid:
    """The voxel centres of an image, in patient coordinates.

    Attributes
    ----------
    origin : (3,) float64
        Centre of voxel ``(0, 0, 0)``.
    spacing : (3,) float64
        Distance between voxel centres along the grid's three axes, positive.
    direction : (3, 3) float64
        Column ``a`` is the unit direction of axis ``a`` (DICOM / ITK convention).
    shape : (3,) int
        Voxels along each axis.

    Notes
    -----
    Voxel ``(i, j, k)`` is centred at ``origin + direction @ ((i, j, k) * spacing)``. The
    coordinates are those of the mesh: patient LPS for DICOM data (a NIfTI image's RAS
    affine is converted when it is read).
    """

    origin: np.ndarray
    spacing: np.ndarray
    direction: np.ndarray
    shape: tuple

    def __post_init__(self):
        o = np.asarray(self.origin, dtype=np.float64).reshape(-1)
        sp = np.broadcast_to(np.asarray(self.spacing, dtype=np.float64), (3,)).copy()
        d = np.asarray(self.direction, dtype=np.float64)
        if o.shape != (3,) or not np.isfinite(o).all():
            raise ArgumentError(f"a grid origin is 3 finite numbers, got {self.origin!r}")
        if not (np.isfinite(sp).all() and (sp > 0).all()):
            raise ArgumentError(f"a grid spacing is positive and finite, got {self.spacing!r}")
        if d.shape != (3, 3) or not np.isfinite(d).all() or abs(np.linalg.det(d)) < 1e-6:
            raise ArgumentError("a grid direction is a 3 x 3 matrix of independent axes")
        try:
            shape = tuple(int(n) for n in self.shape)
        except (TypeError, ValueError):
            raise ArgumentError(f"a grid shape is 3 non-negative integers, got {self.shape!r}") from None
        if len(shape) != 3 or min(shape) < 0:
            raise ArgumentError(f"a grid shape is 3 non-negative integers, got {self.shape!r}")
        for name, v in (("origin", o), ("spacing", sp), ("direction", d)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "shape", shape)

    @classmethod
    def covering(cls, vertices, spacing, origin=None, shape=None) -> "ImageGrid":
        """The axis-aligned grid of voxel size ``spacing`` that covers ``vertices``: origin a
        half voxel inside their minimum corner unless given, enough voxels to reach their
        maximum unless ``shape`` is given."""
        v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        sp = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,)).copy()
        if not (np.all(np.isfinite(sp)) and np.all(sp > 0)):
            raise ArgumentError(f"spacing must be positive and finite, got {spacing!r}")
        if len(v) == 0:
            raise ArgumentError("the mesh has no vertices")
        o = np.asarray(origin, dtype=np.float64) if origin is not None else v.min(axis=0) + 0.5 * sp
        if shape is None:
            est = np.ceil((v.max(axis=0) - o) / sp) + 1
            _check_size(est, f"a mask of voxel size {spacing}")
            shape = tuple(int(max(x, 0)) for x in est)
        return cls(origin=o, spacing=sp, direction=np.eye(3), shape=tuple(shape))

    @property
    def affine(self) -> np.ndarray:
        """(4, 4) float64: voxel indices ``(i, j, k, 1)`` to patient coordinates."""
        a = np.eye(4)
        a[:3, :3] = self.direction * self.spacing
        a[:3, 3] = self.origin
        return a

    def to_index(self, points) -> np.ndarray:
        """(n, 3) float64: patient coordinates to (fractional) voxel indices."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.linalg.solve(self.direction * self.spacing, (p - self.origin).T).T

    @property
    def voxel_volume(self) -> float:
        """The volume of one voxel (the grid's axes need not be orthogonal)."""
        return float(abs(np.linalg.det(self.direction * self.spacing)))

    def __repr__(self) -> str:
        def nums(a, d):
            return "(" + ", ".join(f"{float(x):.{d}g}" for x in a) + ")"

        axial = np.allclose(self.direction, np.eye(3))
        return (f"ImageGrid(shape={self.shape}, spacing={nums(self.spacing, 6)}, origin={nums(self.origin, 7)}"
                + ("" if axial else f", direction={nums(self.direction.reshape(-1), 4)}") + ")")


def _check_size(shape, what: str) -> None:
    from ..limits import MAX_MASK_VOXELS

    est = np.asarray(shape, dtype=np.float64)
    n = float(np.prod(np.maximum(est, 1)))
    if not np.all(np.isfinite(est)) or n > MAX_MASK_VOXELS:
        raise LimitError(f"{what} would have {n:.3g} voxels, more than the limit of {MAX_MASK_VOXELS:.3g} "
                         "(toposlice.limits.MAX_MASK_VOXELS); use a larger voxel size (--voxel)",
                         limit="MAX_MASK_VOXELS")


def mask_on_grid(vertices, faces, grid: ImageGrid) -> np.ndarray:
    """Boolean mask of a closed, outward-oriented mesh on an image grid.

    Parameters
    ----------
    vertices : (V, 3) float64
        In the grid's patient coordinates.
    faces : (F, 3) int
    grid : ImageGrid

    Returns
    -------
    mask : (I, J, K) bool
        ``mask[i, j, k]`` is the voxel centred at ``grid.origin + grid.direction @ ((i, j, k)
        * grid.spacing)``; true where the mesh's winding number there is positive.

    Examples
    --------
    >>> import numpy as np
    >>> from toposlice.mesh.voxelize import ImageGrid, mask_on_grid
    >>> v = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, 4]], float)
    >>> f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> int(mask_on_grid(v, f, ImageGrid.covering(v, 1.0)).sum())
    10
    """
    if not isinstance(grid, ImageGrid):
        raise ArgumentError(f"grid must be an ImageGrid, got {type(grid).__name__}")
    _check_size(grid.shape, f"the grid {grid.shape}")
    v = np.ascontiguousarray(grid.to_index(vertices), dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    return _core.voxelize(v, f, list(grid.shape)).view(bool)


def voxel_mask(vertices, faces, spacing, origin=None, shape=None):
    """Boolean mask of a closed mesh on an axis-aligned grid.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
    spacing : float or (3,) float
        Voxel size along x, y, z.
    origin : (3,) float, optional
        Centre of voxel (0, 0, 0); default: the mesh's minimum corner (a half voxel in).
    shape : (3,) int, optional
        Default: enough voxels to cover the mesh.

    Returns
    -------
    mask : (I, J, K) bool
        ``mask[i, j, k]`` is the voxel centred at ``origin + (i, j, k) * spacing``.
    origin : (3,) float64

    See Also
    --------
    mask_on_grid : the same on any image grid.
    """
    grid = ImageGrid.covering(vertices, spacing, origin, shape)
    return mask_on_grid(vertices, faces, grid), np.array(grid.origin)


def write_mask(path, mask, origin=None, spacing=None, *, grid: ImageGrid | None = None,
               coordinates: str = "lps") -> None:
    """Write a mask atomically as NIfTI (.nii, .nii.gz), NRRD (.nrrd) or MetaImage (.mha),
    with the grid's origin, spacing and direction.

    Parameters
    ----------
    mask : (I, J, K) bool
    origin, spacing
        An axis-aligned grid (when ``grid`` is not given).
    grid : ImageGrid, optional
        The grid the mask is on (e.g. a CT's, from :func:`toposlice.io.reference.read_grid`).
    coordinates : {"lps", "ras"}
        The frame of the grid. NIfTI files hold RAS, so LPS grids are converted (x and y
        negated); NRRD and MetaImage hold LPS.
    """
    p = os.fspath(path)
    low = p.lower()
    if not low.endswith(MASK_FORMATS):
        raise ToposliceError(f"{p}: a mask is written as {', '.join(MASK_FORMATS)}")
    if coordinates not in ("lps", "ras"):
        raise ArgumentError(f"coordinates must be one of 'lps', 'ras', got {coordinates!r}")
    if grid is None:
        if origin is None or spacing is None:
            raise ArgumentError("write_mask needs a grid, or an origin and a spacing")
        grid = ImageGrid(origin=origin, spacing=spacing, direction=np.eye(3), shape=np.shape(mask))
    m = np.asarray(mask)
    if m.shape != grid.shape:
        raise ArgumentError(f"the mask has shape {m.shape}, the grid {grid.shape}")
    from ..io._common import atomic_path

    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    if low.endswith((".nii", ".nii.gz")):
        nib = require("nibabel", purpose="writing NIfTI masks", extra="nifti")
        aff = grid.affine if coordinates == "ras" else flip @ grid.affine
        img = nib.Nifti1Image(m.astype(np.uint8), aff)
        img.set_qform(aff, code=1)
        img.set_sform(aff, code=1)
        with atomic_path(p) as tmp:
            nib.save(img, tmp)
        return
    sitk = require("SimpleITK", purpose="writing NRRD and MetaImage masks", extra="itk")
    aff = grid.affine if coordinates == "lps" else flip @ grid.affine
    sp = np.linalg.norm(aff[:3, :3], axis=0)
    img = sitk.GetImageFromArray(np.ascontiguousarray(m.astype(np.uint8).transpose(2, 1, 0)))
    img.SetOrigin(tuple(float(x) for x in aff[:3, 3]))
    img.SetSpacing(tuple(float(x) for x in sp))
    img.SetDirection(tuple(float(x) for x in (aff[:3, :3] / sp).reshape(-1)))
    with atomic_path(p) as tmp:
        sitk.WriteImage(img, tmp, useCompression=True)
