"""Ground truth from closed meshes (SPEC §8): cut a mesh by parallel planes, read the contours
of every plane and, between two planes, which contours the mesh surface joins.

Between planes ``a < b`` the surface of the slab is cut into connected pieces. Each piece
joins the section contours on its boundary: that is the true component. An interspace is
*in the model* of SPEC §3 only when every piece touches a plane, has genus 0, and does not
have more than one contour on one side and none on the other; interspaces outside the model
are counted apart, never as a hit or a miss.

The computation is combinatorial on the mesh (no resampling): a union-find over the slab's
vertices and the points where mesh edges cross the two planes, and the Euler characteristic
of each piece's clipped surface for its genus.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .unionfind import UnionFind

__all__ = ["SlabTruth", "MeshSlices", "slice_mesh"]

Component = tuple[tuple[int, ...], tuple[int, ...]]


@dataclass(frozen=True)
class SlabTruth:
    """The true topology of one interspace."""

    index: int
    components: frozenset  # of Component
    in_model: bool
    reason: str = ""  # why not, when not in the model

    @property
    def singularities(self) -> int:
        """The number of singular points of the true candidate (SPEC §5)."""
        m = sum(len(a) for a, _ in self.components)
        n = sum(len(b) for _, b in self.components)
        c = sum(1 for a, b in self.components if a and b)
        return m + n - 2 * c


@dataclass(frozen=True)
class MeshSlices:
    heights: np.ndarray
    contours: list  # per plane: list of (n, 2) arrays, in loop order
    truths: list = field(default_factory=list)  # per interspace: SlabTruth

    def stack(self, **kw):
        from .stack import ContourStack

        return ContourStack.from_slices(list(zip(self.heights.tolist(), self.contours)), **kw)


def _planes(z, n, margin=0.0):
    lo, hi = float(z.min()), float(z.max())
    h = lo + (hi - lo) * (np.arange(n) + 0.5) / n
    eps = 1e-7 * max(hi - lo, 1e-12)
    for k in range(n):  # keep every vertex off every plane
        for _ in range(100):
            if np.min(np.abs(z - h[k])) > eps:
                break
            h[k] += 3.3 * eps
    return h


def slice_mesh(vertices, faces, *, axis: int = 2, planes: int = 10, heights=None) -> MeshSlices:
    """Cut a closed triangle mesh by planes perpendicular to ``axis``.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
        A closed, consistently oriented triangle mesh.
    axis : {0, 1, 2}
        The planes are ``x[axis] = height``; in-plane coordinates are the other two axes in
        cyclic order (y, z for x; z, x for y; x, y for z).
    planes : int
        Number of planes, spread evenly strictly inside the mesh's extent (nudged off vertices).
    heights : sequence of float, optional
        Explicit plane heights instead.

    Returns
    -------
    MeshSlices
        Heights, contours per plane (loops of the section, in a fixed order) and the
        ground truth of each interspace.
    """
    from .errors import ArgumentError

    try:
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
    except (TypeError, ValueError, OverflowError):
        raise ArgumentError("vertices must be (V, 3) numbers and faces (F, 3) integers") from None
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        raise ArgumentError(f"vertices must be (V, 3) finite numbers, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or f.min() < 0 or f.max() >= len(v):
        raise ArgumentError(f"faces must be (F, 3) indices into the {len(v)} vertices, got shape {f.shape}")
    if axis not in (0, 1, 2) or isinstance(axis, bool):
        raise ArgumentError(f"axis must be 0, 1 or 2, got {axis!r}")
    if heights is None and (isinstance(planes, bool) or not isinstance(planes, (int, np.integer)) or not 1 <= planes <= 100_000):
        raise ArgumentError(f"planes must be an integer from 1 to 100000, got {planes!r}")
    z = v[:, axis]
    uv = v[:, [(axis + 1) % 3, (axis + 2) % 3]]
    hs = np.sort(np.asarray(heights, dtype=np.float64)) if heights is not None else _planes(z, planes)
    # unique undirected edges and, per face, its three edge ids
    e_all = np.sort(np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    edges, inv = np.unique(e_all, axis=0, return_inverse=True)
    face_edges = inv.reshape(-1, 3)
    contours, loop_of_edge = [], []
    for h in hs:
        cs, loop_ids = _section(v, uv, z, f, edges, face_edges, h)
        contours.append(cs)
        loop_of_edge.append(loop_ids)
    truths = [_slab(k, z, f, edges, face_edges, hs[k], hs[k + 1], loop_of_edge[k], loop_of_edge[k + 1])
              for k in range(len(hs) - 1)]
    return MeshSlices(heights=hs, contours=contours, truths=truths)


def _section(v, uv, z, f, edges, face_edges, h):
    """Loops of the section at height h, and for each crossing edge the index of its loop."""
    ez = z[edges]
    crossing = (ez[:, 0] - h) * (ez[:, 1] - h) < 0
    t = np.where(crossing, (h - ez[:, 0]) / np.where(crossing, ez[:, 1] - ez[:, 0], 1.0), 0.0)
    pts = uv[edges[:, 0]] + t[:, None] * (uv[edges[:, 1]] - uv[edges[:, 0]])
    # each crossing face links its two crossing edges
    fc = crossing[face_edges]
    faces_x = np.nonzero(fc.sum(axis=1) == 2)[0]
    nbr: dict[int, list[int]] = {}
    for fi in faces_x:
        a, b = face_edges[fi][fc[fi]]
        nbr.setdefault(int(a), []).append(int(b))
        nbr.setdefault(int(b), []).append(int(a))
    loop_ids = -np.ones(len(edges), dtype=np.int64)
    loops = []
    for start in sorted(nbr):
        if loop_ids[start] >= 0:
            continue
        seq, prev, cur = [], -1, start
        while True:
            loop_ids[cur] = len(loops)
            seq.append(cur)
            nxt = [x for x in nbr[cur] if x != prev]
            if not nxt:
                break
            prev, cur = cur, nxt[0]
            if cur == start:
                break
        loops.append(pts[seq])
    return loops, loop_ids


def _slab(k, z, f, edges, face_edges, a, b, loops_a, loops_b) -> SlabTruth:
    nv, ne = len(z), len(edges)
    # points: vertices [0, nv), crossings of plane a [nv, nv+ne), of plane b [nv+ne, nv+2ne)
    uf = UnionFind(nv + 2 * ne)
    inside = (z > a) & (z < b)
    ez = z[edges]
    cross_a = (ez[:, 0] - a) * (ez[:, 1] - a) < 0
    cross_b = (ez[:, 0] - b) * (ez[:, 1] - b) < 0
    fz = z[f]
    touches = (fz.max(axis=1) > a) & (fz.min(axis=1) < b)
    exists = np.zeros(nv + 2 * ne, dtype=bool)  # which points of the clipped surface exist
    exists[:nv][inside] = True
    exists[nv:nv + ne][cross_a] = True
    exists[nv + ne:][cross_b] = True
    for fi in np.nonzero(touches)[0]:
        pts = [int(x) for x in f[fi] if inside[x]]
        for e in face_edges[fi]:
            if cross_a[e]:
                pts.append(nv + int(e))
            if cross_b[e]:
                pts.append(nv + ne + int(e))
        for p in pts[1:]:
            uf.union(pts[0], p)
    roots = {}
    def comp(p):
        r = uf.find(p)
        return roots.setdefault(r, len(roots))
    # Euler characteristic per piece: V - E + F of the clipped surface
    existing = np.nonzero(exists)[0]
    V = {}
    for p in existing:
        c = comp(int(p))
        V[c] = V.get(c, 0) + 1
    E, F = {}, {}
    emin, emax = ez.min(axis=1), ez.max(axis=1)
    edge_in = (emax > a) & (emin < b)
    for e in np.nonzero(edge_in)[0]:
        u, w = edges[e]
        rep = int(u) if inside[u] else int(w) if inside[w] else (nv + int(e) if cross_a[e] else nv + ne + int(e))
        c = comp(rep)
        E[c] = E.get(c, 0) + 1
    for fi in np.nonzero(touches)[0]:
        fe = face_edges[fi]
        rep = next((int(x) for x in f[fi] if inside[x]), None)
        if rep is None:
            e0 = next(int(e) for e in fe if cross_a[e] or cross_b[e])
            rep = nv + e0 if cross_a[e0] else nv + ne + e0
        c = comp(rep)
        F[c] = F.get(c, 0) + 1
        for plane_cross in (cross_a, cross_b):
            if plane_cross[fe].sum() == 2:  # a section segment bounds this face
                E[c] = E.get(c, 0) + 1
    # contours on each side of each piece
    lower = {}
    for e in np.nonzero(cross_a)[0]:
        lower.setdefault(comp(nv + int(e)), set()).add(int(loops_a[e]))
    upper = {}
    for e in np.nonzero(cross_b)[0]:
        upper.setdefault(comp(nv + ne + int(e)), set()).add(int(loops_b[e]))
    pieces = set(V)
    components, reason = [], ""
    for c in sorted(pieces):
        lo, up = sorted(lower.get(c, ())), sorted(upper.get(c, ()))
        if not lo and not up:
            reason = reason or "a piece touches no plane"
            continue
        boundary = len(lo) + len(up)
        chi = V.get(c, 0) - E.get(c, 0) + F.get(c, 0)
        genus = (2 - chi - boundary) // 2
        if genus > 0:
            reason = reason or f"a piece has genus {genus}"
        if (len(lo) > 1 and not up) or (len(up) > 1 and not lo):
            reason = reason or "a piece has several contours on one side and none on the other"
        if lo and up:
            components.append((tuple(lo), tuple(up)))
        else:
            components.extend(((j,), ()) for j in lo) if lo else components.extend(((), (j,)) for j in up)
    return SlabTruth(index=k, components=frozenset(components), in_model=not reason, reason=reason)
