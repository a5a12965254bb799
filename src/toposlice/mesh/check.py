"""Triangle meshes: their topology and checks, in one module.

Closed, oriented, manifold, components, genus, volume (:func:`check_mesh`, one core call on
what a file reader sees); crossings (:func:`self_intersections`, :func:`written_crossings`);
edges, boundary loops, Euler characteristic and components of small meshes
(:func:`boundary_loops`, :func:`euler_characteristic`, :func:`vertex_components`,
:func:`graph_labels`). A reconstruction must be closed, consistently oriented, edge- and
vertex-manifold, and have the genus and number of components that its Reeb graph predicts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core

__all__ = ["MeshReport", "check_mesh", "mesh_volume", "mesh_area", "self_intersections"]


@dataclass(frozen=True)
class MeshReport:
    """Topological facts of a triangle mesh.

    Attributes
    ----------
    closed : bool
        Every edge is shared by exactly two faces.
    oriented : bool
        Every directed edge appears once (neighbouring faces agree on orientation).
    vertex_manifold : bool
        Around every used vertex the faces form a single fan.
    components : int
        Connected components (through shared edges).
    euler_characteristic : int
        V - E + F over the used vertices.
    genus : int or None
        Total genus, for a closed oriented manifold (``components - χ / 2``), else None.
    boundary_edges : int
        Edges used by one face only.
    self_intersections : int
        Pairs of faces that share no edge and cross each other (at most 1000 counted;
        touching at a shared vertex and coplanar overlaps are not crossings).
    merged_vertices : int
        Vertices that a file reader merges with another one (equal float32 coordinates, as
        STL stores them). Every other figure is computed on the merged mesh.
    degenerate_faces : int
        Faces of zero area once merged (two corners at one position, or three in a line).
    cavities : int
        Components of a closed oriented mesh that face inward (negative signed volume): the
        walls of cavities, such as the vessels a lung's contours leave out as holes. The
        solid pieces are ``components - cavities`` (:attr:`pieces`). 0 for an open or
        unoriented mesh.

    Notes
    -----
    The report describes what a reader of the written file sees: vertices are merged by
    their float32 position first, so a mesh that is closed only because two vertices at one
    place are kept apart is reported as not manifold.
    """

    closed: bool
    oriented: bool
    vertex_manifold: bool
    components: int
    euler_characteristic: int
    genus: int | None
    boundary_edges: int
    self_intersections: int = 0
    merged_vertices: int = 0
    degenerate_faces: int = 0
    cavities: int = 0

    @property
    def pieces(self) -> int:
        """The components that face outward: the solid pieces (:attr:`components` less
        :attr:`cavities`)."""
        return self.components - self.cavities

    @property
    def ok(self) -> bool:
        """Closed, oriented and manifold once written (merged vertices), with no zero-area face."""
        return self.closed and self.oriented and self.vertex_manifold and self.degenerate_faces == 0


def check_mesh(vertices, faces, *, crossings: int | None = None) -> MeshReport:
    """Check a triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
    crossings : int, optional
        The number of crossing face pairs when the caller counted them already.

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    >>> r = check_mesh(v, f)
    >>> r.ok, r.components, r.genus, r.cavities
    (True, 1, 0, 0)
    """
    f = np.ascontiguousarray(faces, dtype=np.int64)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    nv = len(vertices)
    if f.ndim != 2 or f.shape[1] != 3 or (len(f) and (f.min() < 0 or f.max() >= nv)):
        from ..errors import ArgumentError

        raise ArgumentError("faces must be (F, 3) indices into the vertices")
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        from ..errors import ArgumentError

        raise ArgumentError(f"vertices must be (V, 3), got shape {vertices.shape}")
    t = _core.mesh_topology(vertices, f, None if crossings is not None else 1000)
    if crossings is None:
        crossings = t["crossings"]
    return MeshReport(t["closed"], t["oriented"], t["vertex_manifold"], t["components"], t["euler"], t["genus"],
                      t["boundary_edges"], crossings, t["merged_vertices"], t["degenerate_faces"], t["cavities"])


def _float32_groups(vertices):
    """``(merged positions (U, 3) float64, index (V,), counts (U,))`` of the vertices merged
    by float32 position (the core's weld: positions in order of first appearance)."""
    u, inv = _core.weld_float32(np.ascontiguousarray(vertices, dtype=np.float64))
    return u, inv, np.bincount(inv, minlength=len(u))


def weld(vertices, faces):
    """Merge the vertices whose float32 coordinates are equal (what an STL reader sees).

    Returns
    -------
    vertices : (U, 3) float64
        The merged positions (float32 values).
    faces : (F, 3) int64
        Re-indexed.
    merged : int
        ``V - U``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(v) == 0:
        return v.reshape(0, 3), f, 0
    u, inv, _ = _float32_groups(v)
    return u, inv[f] if len(f) else f, len(v) - len(u)


def coincident_vertices(vertices) -> list[np.ndarray]:
    """Groups (arrays of vertex ids, ascending) of vertices that :func:`weld` would merge."""
    if len(vertices) == 0:
        return []
    return _core.coincident_vertices(np.ascontiguousarray(vertices, dtype=np.float64))


def graph_labels(n: int, a, b) -> np.ndarray:
    """Component label of each of ``n`` nodes (the smallest node of its component) in the
    graph with edges ``(a[k], b[k])`` (union-find in the Rust core)."""
    from .. import _core

    return _core.graph_components(int(n), np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64))


def used_ids(faces: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The vertex ids ``faces`` use, ascending (``np.unique(faces)``), and the faces renumbered
    to index them (``np.searchsorted(ids, faces)``); ``size`` is more than every id. A mask and
    a lookup, not a sort: a block uses a few thousand of the stack's points."""
    mask = np.zeros(size, dtype=bool)
    mask[faces.ravel()] = True
    ids = np.flatnonzero(mask)
    lut = np.empty(size, dtype=np.int64)  # (only the used ids are written, and only they are read)
    lut[ids] = np.arange(len(ids))
    return ids, lut[faces]


def _used_only(vertices, faces):
    """``(vertices, faces)`` with only the vertices the faces use, where they are few of them
    (a block uses a few thousand of the stack's points): what the core is handed, so that it
    does not copy the rest, with the interpreter held."""
    if len(vertices) > 4 * len(faces) and len(faces):
        ids, faces = used_ids(faces, len(vertices))
        vertices = np.asarray(vertices)[ids]
    return vertices, faces


def self_intersections(vertices, faces, limit: int = 1000, active=None) -> list[tuple[int, int]]:
    """Pairs of faces that share no edge and intersect (an edge of one crosses the other's
    interior), at most ``limit`` of them (Rust core, uniform grid). ``active`` (F,) bool:
    test only the pairs with at least one active face (the faces a change touched)."""
    from .. import _core

    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    act = None if active is None else np.ascontiguousarray(active, dtype=bool)
    return [tuple(p) for p in _core.self_intersections(v, f, int(limit), act)]


def written_crossings(vertices, faces, limit: int = 1000, active=None) -> list[tuple[int, int]]:
    """:func:`self_intersections` of the mesh as a file holds it: coordinates rounded to
    float32 (:data:`toposlice.geometry.predicates.WELD_DTYPE`), where faces that nearly touch
    in float64 may cross. The build tests and repairs crossings this way, so that the
    report's count is that of the written file."""
    from ..geometry.predicates import WELD_DTYPE

    vertices, faces = _used_only(vertices, np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3))
    v = np.asarray(vertices, dtype=np.float64).astype(WELD_DTYPE).astype(np.float64)
    return self_intersections(v, faces, limit=limit, active=active)


def written_degenerate(vertices, faces, active=None) -> np.ndarray:
    """Faces (indices, ascending) that a file holding float32 coordinates makes degenerate:
    two corners at one position, or zero area (``active``: only among these faces; Rust core,
    ``meshtopo::written_degenerate``)."""
    from .. import _core

    f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) == 0:
        return np.zeros(0, np.int64)
    act = None if active is None else np.ascontiguousarray(active, dtype=bool)
    v, f = _used_only(vertices, f)
    return _core.written_degenerate(np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f), act)


def boundary_loops(faces: np.ndarray) -> list[list[int]] | None:
    """Boundary loops of an oriented mesh with boundary, each in the faces' edge direction;
    None when the boundary is not a set of simple loops (Rust core,
    ``meshcheck::boundary_loops``)."""
    from .. import _core

    return _core.boundary_loops(np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3))


def euler_characteristic(faces: np.ndarray) -> tuple[int, int]:
    """``(V - E + F, V)`` over the vertices the faces use (Rust core)."""
    from .. import _core

    return _core.euler_characteristic(np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3))


def vertex_components(faces: np.ndarray) -> np.ndarray:
    """Connected-component label of every vertex (through the faces' edges)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    return graph_labels(int(faces.max()) + 1, e[:, 0], e[:, 1])


def mesh_volume(vertices, faces) -> float:
    """Signed volume enclosed by a closed oriented mesh (positive for outward normals)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def mesh_area(vertices, faces) -> float:
    """Total area of the triangles."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    return float(0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum())
