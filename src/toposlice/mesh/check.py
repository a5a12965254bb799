"""Checks of triangle meshes: closed, oriented, manifold, components, genus, volume.

Used to verify reconstructions (issue 5): a surface must be closed, consistently oriented,
edge- and vertex-manifold, and have the genus and number of components that its Reeb graph
predicts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MeshReport", "check_mesh", "mesh_volume", "mesh_area"]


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
    """

    closed: bool
    oriented: bool
    vertex_manifold: bool
    components: int
    euler_characteristic: int
    genus: int | None
    boundary_edges: int

    @property
    def ok(self) -> bool:
        """Closed, oriented and manifold."""
        return self.closed and self.oriented and self.vertex_manifold


def check_mesh(vertices, faces) -> MeshReport:
    """Check a triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    >>> r = check_mesh(v, f)
    >>> r.ok, r.components, r.genus
    (True, 1, 0)
    """
    f = np.asarray(faces, dtype=np.int64)
    nv = len(vertices)
    if f.ndim != 2 or f.shape[1] != 3 or (len(f) and (f.min() < 0 or f.max() >= nv)):
        raise ValueError("faces must be (F, 3) indices into the vertices")
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    undirected = np.sort(directed, axis=1)
    und, und_inv, und_count = np.unique(undirected, axis=0, return_inverse=True, return_counts=True)
    _, dir_count = np.unique(directed, axis=0, return_counts=True)
    closed = bool(len(und) and np.all(und_count == 2))
    oriented = bool(np.all(dir_count == 1))
    boundary = int(np.sum(und_count == 1))
    # components through shared edges (union-find over faces)
    parent = np.arange(len(f))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    face_of = np.tile(np.arange(len(f)), 3)
    order = np.argsort(und_inv, kind="stable")
    inv_sorted = und_inv.ravel()[order]
    for k in range(1, len(order)):
        if inv_sorted[k] == inv_sorted[k - 1]:
            a, b = find(face_of[order[k]]), find(face_of[order[k - 1]])
            if a != b:
                parent[b] = a
    components = len({find(i) for i in range(len(f))})
    used = np.unique(f)
    chi = int(len(used) - len(und) + len(f))
    # vertex manifold: the faces around each vertex form one fan (edges of the link connected)
    vm = True
    link: dict[int, list[tuple[int, int]]] = {}
    for a, b, c in f.tolist():
        link.setdefault(a, []).append((b, c))
        link.setdefault(b, []).append((c, a))
        link.setdefault(c, []).append((a, b))
    for v, edges in link.items():
        nxt = {}
        for x, y in edges:
            if x in nxt:
                vm = False
                break
            nxt[x] = y
        if not vm:
            break
        start = edges[0][0]
        seen, x = 0, start
        while x in nxt and seen <= len(edges):
            x = nxt[x]
            seen += 1
            if x == start:
                break
        if seen != len(edges):
            vm = False
            break
    genus = None
    if closed and oriented and vm and (2 * components - chi) % 2 == 0:
        genus = components - chi // 2
    return MeshReport(closed, oriented, vm, components, chi, genus, boundary)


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
