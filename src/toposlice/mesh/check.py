"""Checks of triangle meshes: closed, oriented, manifold, components, genus, volume.

Used to verify reconstructions (issue 5): a surface must be closed, consistently oriented,
edge- and vertex-manifold, and have the genus and number of components that its Reeb graph
predicts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
    >>> r.ok, r.components, r.genus
    (True, 1, 0)
    """
    f = np.asarray(faces, dtype=np.int64)
    vertices = np.asarray(vertices, dtype=np.float64)
    nv = len(vertices)
    if f.ndim != 2 or f.shape[1] != 3 or (len(f) and (f.min() < 0 or f.max() >= nv)):
        from ..errors import ArgumentError

        raise ArgumentError("faces must be (F, 3) indices into the vertices")
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        from ..errors import ArgumentError

        raise ArgumentError(f"vertices must be (V, 3), got shape {vertices.shape}")
    wv, f, merged = weld(vertices, f)
    collapsed = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    q = wv[f]
    flat = np.linalg.norm(np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]), axis=1) == 0
    degenerate = int((collapsed | flat).sum())
    f = f[~collapsed]
    nv = len(wv)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    nv64 = np.int64(max(nv, 1))
    dkey = directed[:, 0] * nv64 + directed[:, 1]
    ukey = np.minimum(directed[:, 0], directed[:, 1]) * nv64 + np.maximum(directed[:, 0], directed[:, 1])
    und, und_inv, und_count = np.unique(ukey, return_inverse=True, return_counts=True)
    dir_count = np.unique(dkey, return_counts=True)[1]
    closed = bool(len(und) and np.all(und_count == 2))
    oriented = bool(np.all(dir_count == 1))
    boundary = int(np.sum(und_count == 1))
    used = np.unique(f)
    chi = int(len(used) - len(und) + len(f))
    nf = len(f)
    face_of = np.tile(np.arange(nf), 3)
    # faces joined through shared edges; corners (face, vertex) joined around each vertex
    order = np.argsort(und_inv, kind="stable")
    same = und_inv[order][1:] == und_inv[order][:-1]
    fa, fb = face_of[order][1:][same], face_of[order][:-1][same]
    components = _count_components(nf, fa, fb)
    # corner k of face t is 3 * t + k; the directed edge (a -> b) of face t leaves corner a and
    # enters corner b; across a shared edge, corner a of one face meets corner a of the other
    corner_of = np.concatenate([np.c_[3 * np.arange(nf), 3 * np.arange(nf) + 1],
                                np.c_[3 * np.arange(nf) + 1, 3 * np.arange(nf) + 2],
                                np.c_[3 * np.arange(nf) + 2, 3 * np.arange(nf)]])
    ea = corner_of[order][1:][same]
    eb = corner_of[order][:-1][same]
    da = directed[order][1:][same]
    db = directed[order][:-1][same]
    # pair the corners at equal vertices: (a0 with b0 or b1) and (a1 with the other)
    match = da[:, 0] == db[:, 0]
    u = np.concatenate([ea[:, 0], ea[:, 1]])
    w = np.concatenate([np.where(match, eb[:, 0], eb[:, 1]), np.where(match, eb[:, 1], eb[:, 0])])
    fans = _count_components(3 * nf, u, w)
    vm = fans == len(used)
    genus = None
    if closed and oriented and vm and (2 * components - chi) % 2 == 0:
        genus = components - chi // 2
    if crossings is None:
        crossings = len(self_intersections(wv, f, limit=1000)) if len(f) else 0
    return MeshReport(closed, oriented, vm, components, chi, genus, boundary, crossings, merged, degenerate)


def _float32_groups(vertices):
    """``(unique float32 positions (U, 3) float64, inverse (V,), counts (U,))``."""
    from ..geometry.predicates import WELD_DTYPE

    q = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64).astype(WELD_DTYPE))
    u, inv, cnt = np.unique(q, axis=0, return_inverse=True, return_counts=True)
    return u.astype(np.float64), inv.ravel(), cnt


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
    _, inv, cnt = _float32_groups(vertices)
    dup = np.nonzero(cnt > 1)[0]
    if not len(dup):
        return []
    order = np.argsort(inv, kind="stable")
    starts = np.concatenate([[0], np.cumsum(cnt)])
    return [order[starts[g]:starts[g + 1]] for g in dup]


def _count_components(n: int, a: np.ndarray, b: np.ndarray) -> int:
    """Connected components of a graph on n nodes with edges (a[k], b[k])."""
    return len(np.unique(graph_labels(n, a, b))) if n else 0


def graph_labels(n: int, a, b) -> np.ndarray:
    """Component label of each of ``n`` nodes (the smallest node of its component) in the
    graph with edges ``(a[k], b[k])`` (union-find in the Rust core)."""
    from .. import _core

    return _core.graph_components(int(n), np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64))


def self_intersections(vertices, faces, limit: int = 1000, active=None) -> list[tuple[int, int]]:
    """Pairs of faces that share no edge and intersect (an edge of one crosses the other's
    interior), at most ``limit`` of them (Rust core, uniform grid). ``active`` (F,) bool:
    test only the pairs with at least one active face (the faces a change touched)."""
    from .. import _core

    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    act = None if active is None else np.ascontiguousarray(active, dtype=bool)
    return [tuple(p) for p in _core.self_intersections(v, f, int(limit), act)]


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
