"""From a stack and a chosen topology to a closed triangle mesh (SPEC §7).

- Every input contour's points are mesh vertices (they come first, in stack order, and
  never move); contours run counter-clockwise around material (holes, at even depth, are
  reversed), so that all faces point out of the solid.
- A one-to-one part (one lower contour, one upper contour) is a minimal-area band (Fuchs,
  Kedem, Uselton; the Rust core, tiled on every core).
- ``joins="morph"`` (default): a part that joins contours, a vanishing contour (a dome to half
  the spacing, nested ones lower) and, with ``end_caps="smooth"``, each material region of
  the end slices (a dome over it) are the zero set of a morph of the part's own signed
  distances (:mod:`toposlice.mesh.morph`), stitched to the exact contours. The intermediate
  contours are its level sets, shaped by both sides; where the morph does not have the
  topology the candidate asks for, that part is built as with ``"bridge"``.
- ``joins="bridge"``: SPEC §7 literally. The contours of a block are merged in the candidate's
  join order into one composite contour, bridged at their closest points through two new
  vertices over the bridge (the e1 singular point, lifted into the interspace, the side's
  joins spaced evenly between the slice and the middle) and a four-triangle saddle patch; a
  vanishing contour is closed by a cone to its centroid; smooth end caps are cones contour by
  contour.
- ``end_caps="flat"`` closes each material region of the end slices in its plane (ear
  clipping, mapbox-earcut), so that a ring stays a ring; ``"none"`` leaves them open.
- Parts whose faces cross the rest are rebuilt another way (a stitch by minimal area, a
  one-to-one band by a morph whose two sides move toward each other); then the mesh is
  checked (closed, oriented, manifold, crossings) and its components and genus must be the
  chosen Reeb graph's, else ``InternalError``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core
from ..errors import OutOfRangeError
from ..geometry.predicates import nearest_on_polygon, signed_area
from ..io._common import require
from .check import MeshReport, check_mesh, mesh_area, mesh_volume

__all__ = ["Reconstruction", "reconstruct", "END_CAPS", "JOINS"]

END_CAPS = ("smooth", "flat", "none")
JOINS = ("morph", "bridge")


@dataclass(frozen=True)
class Reconstruction:
    """A reconstructed surface.

    Attributes
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
        Outward oriented (for ``end_caps="smooth"``, a closed surface).
    choices : tuple of Candidate
        The candidate used for every interspace.
    report : MeshReport
        Closed, oriented, manifold, components and genus of the mesh.
    """

    vertices: np.ndarray
    faces: np.ndarray
    choices: tuple
    report: MeshReport
    smoothing: str = "none"

    @property
    def volume(self) -> float:
        """Enclosed volume (units³) of a closed mesh."""
        return mesh_volume(self.vertices, self.faces)

    @property
    def area(self) -> float:
        return mesh_area(self.vertices, self.faces)

    def mask(self, spacing, origin=None, shape=None):
        """Voxel mask of the surface: ``(mask (I, J, K) bool, origin (3,))`` (see
        :func:`toposlice.mesh.voxelize.voxel_mask`)."""
        from .voxelize import voxel_mask

        return voxel_mask(self.vertices, self.faces, spacing, origin, shape)


class _Builder:
    def __init__(self):
        self.verts: list = []
        self.faces: list = []
        # parts that can be built another way when they cross the surface: (first face,
        # end face, rebuild); a rebuild appends the part anew and returns True
        self.parts: list = []

    def part(self, start: int, rebuild) -> None:
        self.parts.append((start, len(self.faces), rebuild))

    def add(self, pts3) -> list[int]:
        start = len(self.verts)
        self.verts.extend(map(tuple, np.asarray(pts3, dtype=np.float64)))
        return list(range(start, start + len(pts3)))

    def xyz(self, ids) -> np.ndarray:
        return np.array([self.verts[i] for i in ids], dtype=np.float64)


def _bridge(b: _Builder, lx: list, ly: list, z: float, upper_side: bool) -> list:
    """Merge two loops at their closest points into one composite loop, with a small saddle
    patch: the loops' edges (x_i, x_i+1) and (y_j, y_j+1) are replaced by the bridge
    x_i → S → y_j+1 ... y_j → S' → x_i+1, where S and S' are new vertices over the bridge
    (the e1 singular point), and four triangles close the gap between the old and new edges.
    No vertex appears twice in the composite, so its band is a manifold."""
    px, py = b.xyz(lx)[:, :2], b.xyz(ly)[:, :2]
    d = ((px[:, None, :] - py[None, :, :]) ** 2).sum(-1)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    nx, ny = len(lx), len(ly)
    xi, xi1 = lx[i], lx[(i + 1) % nx]
    yj, yj1 = ly[j], ly[(j + 1) % ny]
    pa, pb = b.xyz([xi, yj1])[:, :2], b.xyz([yj, xi1])[:, :2]
    s, s2 = b.add([[*(0.5 * (pa[0] + pa[1])), z], [*(0.5 * (pb[0] + pb[1])), z]])
    patch = [(xi, xi1, s2), (xi, s2, s), (yj, yj1, s), (yj, s, s2)]
    if upper_side:  # the band uses the upper composite's edges the other way round
        patch = [(a, c, b_) for a, b_, c in patch]
    b.faces.extend(patch)
    x_run = [lx[(i + 1 + k) % nx] for k in range(nx)]  # x_i+1 ... x_i
    y_run = [ly[(j + 1 + k) % ny] for k in range(ny)]  # y_j+1 ... y_j
    return x_run + [s] + y_run + [s2]


def _centroid(xy: np.ndarray) -> np.ndarray:
    """Area centroid of a polygon (the e0 singular point's position, SPEC §7)."""
    q = xy - xy[0]
    x, y = q[:, 0], q[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    w = x * y1 - x1 * y
    a = w.sum()
    if abs(a) < 1e-300:
        return xy.mean(axis=0)
    return xy[0] + np.array([((x + x1) * w).sum(), ((y + y1) * w).sum()]) / (3 * a)


def _cone(b: _Builder, loop: list, z_apex: float, upward: bool) -> None:
    pts = b.xyz(loop)
    c = _centroid(pts[:, :2])
    (apex,) = b.add([[c[0], c[1], z_apex]])
    n = len(loop)
    for k in range(n):
        a, c2 = loop[k], loop[(k + 1) % n]
        b.faces.append((a, c2, apex) if upward else (apex, c2, a))


def _oriented_like(b: _Builder, loop: list, ref_ids: list) -> list:
    """``loop`` turned to run the same way round as the contour ``ref_ids``."""
    a = signed_area(b.xyz(loop)[:, :2])
    r = signed_area(b.xyz(ref_ids)[:, :2])
    return loop if (a > 0) == (r > 0) else loop[::-1]


def _band(b: _Builder, lo: list, up: list, stitch: bool = False) -> None:
    """Minimal-area band between two loops that run round the material the same way (or,
    with ``stitch``, the fast arc-length band for two loops close to each other, which is
    tiled the minimal-area way instead when it crosses the surface)."""
    start = len(b.faces)
    faces = _core.stitch3(b.xyz(lo), b.xyz(up)) if stitch else _core.tile3(b.xyz(lo), b.xyz(up))[1]
    ids = lo + up
    b.faces.extend((ids[f0], ids[f1], ids[f2]) for f0, f1, f2 in faces)
    if stitch:
        b.part(start, lambda: (_band(b, lo, up), True)[1])


def _morph(b: _Builder, lower_loops: list, upper_loops: list, z0: float, z1: float, dome: bool = False,
           void: bool = False, align: bool = False, extractor: str = "auto") -> bool:
    """Add a morph part (see :mod:`toposlice.mesh.morph`) stitched to the given contour loops
    (vertex ids in material orientation; ``void``: the part bounds a hole, whose inside is
    not material); False (nothing added) when the morph does not have the asked topology."""
    from .morph import morph_part

    lo_xy = [b.xyz(lp)[:, :2] for lp in lower_loops]
    up_xy = [b.xyz(lp)[:, :2] for lp in upper_loops]
    res = morph_part(lo_xy, None if dome else up_xy, z0, z1, dome=dome, align=align, extractor=extractor)
    if res is None:
        return False
    v, f, lb, ub = res
    v = v.copy()
    if void:  # the morph's outside is the material
        f = f[:, ::-1]
    # the loops traced next to the contours move onto them (seen from above): the stitches
    # are then upright ribbons, which cannot fold over
    for lps, xys in ((lb, lo_xy), (ub, up_xy)):
        for lp, xy in zip(lps, xys):
            v[lp, :2] = nearest_on_polygon(v[lp, :2], xy)[0]
    ids = np.asarray(b.add(v))
    b.faces.extend(map(tuple, ids[f].tolist()))
    down = z1 < z0  # the part lies below the contours it starts from
    for lp, contour in zip(lb, lower_loops):
        mt = _oriented_like(b, ids[lp].tolist(), contour)
        _band(b, mt, contour, True) if down else _band(b, contour, mt, True)
    for lp, contour in zip(ub, upper_loops):
        _band(b, _oriented_like(b, ids[lp].tolist(), contour), contour, True)
    return True


def _tile_bands(b: _Builder, jobs) -> None:
    """Minimal-area bands for ``(lo ids, up ids, lo xyz, up xyz, rebuild)`` jobs; the core
    releases the interpreter, so the bands are tiled on every core."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    def tile(job):
        return _core.tile3(job[2], job[3])[1]

    workers = min(len(jobs), os.cpu_count() or 1)
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as ex:
            results = list(ex.map(tile, jobs))
    else:
        results = [tile(j) for j in jobs]
    for (lo, up, _, _, rebuild), faces in zip(jobs, results):
        start = len(b.faces)
        ids = lo + up
        b.faces.extend((ids[f0], ids[f1], ids[f2]) for f0, f1, f2 in faces)
        if rebuild is not None:
            b.part(start, rebuild)


def _repair(b: _Builder, pairs, rounds: int = 1):
    """Rebuild the parts whose faces cross the surface another way (a stitch tiled by minimal
    area, a one-to-one band by the morph), keeping the new part only when it crosses less."""
    from .check import self_intersections

    removed = np.zeros(len(b.faces), dtype=bool)
    for _ in range(rounds):
        bad = np.zeros(len(b.faces), dtype=bool)
        bad[np.asarray(pairs, dtype=np.int64).ravel()] = True
        todo = [(k, p) for k, p in enumerate(b.parts) if p is not None and p[2] is not None
                and bad[p[0]:p[1]].any() and not removed[p[0]:p[1]].any()]
        if not todo:
            break
        n_before = len(b.faces)
        for k, (s0, s1, rebuild) in todo:
            start = len(b.faces)
            n_parts = len(b.parts)
            if rebuild():
                removed = np.concatenate([removed, np.zeros(len(b.faces) - len(removed), dtype=bool)])
                removed[s0:s1] = True
                b.parts[k] = None
            else:
                del b.faces[start:]
                del b.parts[n_parts:]
        removed = np.concatenate([removed, np.zeros(len(b.faces) - len(removed), dtype=bool)])
        keep = ~removed
        v = np.array(b.verts, dtype=np.float64).reshape(-1, 3)
        f_all = np.array(b.faces, dtype=np.int64).reshape(-1, 3)
        f = f_all[keep]
        act = np.zeros(len(f_all), dtype=bool)
        act[n_before:] = True  # the rebuilt parts: only pairs with one of their faces are new
        sub = self_intersections(v, f, limit=100000, active=act[keep])
        kept_ids = np.flatnonzero(keep)  # back to indices of b.faces
        old = [(x, y) for x, y in pairs if keep[x] and keep[y]]
        pairs = sorted(set(old) | {(int(kept_ids[x]), int(kept_ids[y])) for x, y in sub})
        if not pairs:
            break
    keep = ~removed
    v = np.array(b.verts, dtype=np.float64).reshape(-1, 3)
    f = np.array(b.faces, dtype=np.int64).reshape(-1, 3)[keep]
    kept_ids = np.flatnonzero(keep)
    pos = {int(x): k for k, x in enumerate(kept_ids)}
    return v, f, [(pos[x], pos[y]) for x, y in pairs if x in pos and y in pos]


def _flat_cap(b: _Builder, slice_, loops_row, depths, top: bool, only=None) -> None:
    """Close each material region of an end slice (or only the region ``only``) in its plane."""
    earcut = require("mapbox_earcut", purpose="flat end caps", extra="mesh")
    for region in ([only] if only is not None else slice_.regions()):
        pts = np.vstack([slice_.contours[j] for j in region])
        ends = np.cumsum([len(slice_.contours[j]) for j in region]).astype(np.uint32)
        ids = np.concatenate([np.asarray(loops_row[j] if depths[j] % 2 == 1 else loops_row[j][::-1]) for j in region])
        # loops_row holds material orientation (holes reversed): undo it so ids follow pts
        tri = np.asarray(earcut.triangulate_float64(pts, ends), dtype=np.int64).reshape(-1, 3)
        tri = _restore_skipped(tri, ends)
        for t in tri:
            a, c, d = pts[t[0]], pts[t[1]], pts[t[2]]
            up = (c[0] - a[0]) * (d[1] - a[1]) - (c[1] - a[1]) * (d[0] - a[0]) > 0
            face = tuple(int(ids[k]) for k in t)
            b.faces.append(face if up == top else face[::-1])


def _restore_skipped(tri: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Earcut drops collinear ring vertices; fan them back into the triangle whose edge skips
    them, so that every ring edge of the cap is an edge of the mesh."""
    n = int(ends[-1])
    starts = np.concatenate([[0], ends[:-1]]).astype(np.int64)
    nxt = np.empty(n, dtype=np.int64)
    for a, e in zip(starts, ends):
        idx = np.arange(a, e)
        nxt[idx] = np.roll(idx, -1)
    prv = np.empty(n, dtype=np.int64)
    prv[nxt] = np.arange(n)
    used = np.zeros(n, dtype=bool)
    used[tri.ravel()] = True
    if used.all():
        return tri
    out = []
    for t in tri.tolist():
        done = False
        for k in range(3):
            u, w, x = t[k], t[(k + 1) % 3], t[(k + 2) % 3]
            for step in (nxt, prv):
                path, v = [], int(step[u])
                while v != w and not used[v] and len(path) < n:
                    path.append(v)
                    v = int(step[v])
                if path and v == w:
                    chain = [u] + path + [w]
                    out.extend([chain[q], chain[q + 1], x] for q in range(len(chain) - 1))
                    used[path] = True
                    done = True
                    break
            if done:
                break
        if not done:
            out.append(t)
    return np.asarray(out, dtype=np.int64)


def reconstruct(stack, topology="auto", *, objective: str = "overlap", end_caps: str = "smooth",
                smoothing: str = "interpolating", joins: str = "morph", components: int | None = None,
                genus: int | None = None, progress=None) -> Reconstruction:
    """Build the closed surface of a stack for a topology.

    Parameters
    ----------
    stack : ContourStack
    topology : "auto", sequence of Candidate, or path
        ``"auto"``: the best topology by ``objective`` (under the ``components``/``genus``
        constraints when given); a sequence: one candidate per interspace; a path: a topology
        file written by ``--save-topology`` / :func:`toposlice.topology.topology_file.save_topology`.
    objective : {"overlap", "paper"}
    end_caps : {"smooth", "flat", "none"}
        ``"smooth"``: a dome over each end region (an outer contour minus its holes; with
        ``joins="bridge"``, a cone over each end contour, SPEC §7 contour by contour);
        ``"flat"``: each end region closed in its plane; ``"none"`` leaves the first and last
        slices open (the surface is then not closed).
    smoothing : {"interpolating", "loop", "none"}
        See :mod:`toposlice.mesh.smoothing`; the default still passes through every contour.
    joins : {"morph", "bridge"}
        How a component that is not a one-to-one band (joins, a vanishing contour, a smooth
        end cap) is built. ``"morph"``: the zero set of a morph of the component's own signed
        distances (:mod:`toposlice.mesh.morph`), stitched to the contours, wherever it has the
        topology the candidate asks for (else ``"bridge"`` for that component); ``"bridge"``:
        SPEC §7 literally, contours bridged at their closest points with the singular points at
        evenly spaced heights, and cones to the centroids of vanishing contours.
    progress : callable, optional
        Called as ``progress(done, total, what)`` as the interspaces are built and the mesh is
        checked and smoothed (the CLI draws a bar with it).

    Returns
    -------
    Reconstruction
        ``vertices (V, 3) float64``, ``faces (F, 3) int64`` (outward), the ``choices`` used,
        a ``report`` (closed, oriented, manifold, components, genus) and ``volume``.

    Examples
    --------
    >>> from toposlice.demo import sample_stacks
    >>> r = reconstruct(sample_stacks()["ring"])
    >>> r.report.ok, r.report.components, r.report.genus
    (True, 1, 1)
    """
    choices = None if isinstance(topology, str) and topology == "auto" else topology
    if isinstance(choices, (str, bytes)) or hasattr(choices, "__fspath__"):
        from ..topology.topology_file import load_topology

        choices = load_topology(choices, stack)
    from .smoothing import SMOOTHING

    if smoothing not in SMOOTHING:
        raise OutOfRangeError(f"unknown smoothing {smoothing!r}; allowed: {', '.join(map(repr, SMOOTHING))}")
    if end_caps not in END_CAPS:
        raise OutOfRangeError(f"unknown end_caps {end_caps!r}; allowed: {', '.join(map(repr, END_CAPS))}")
    if joins not in JOINS:
        raise OutOfRangeError(f"unknown joins {joins!r}; allowed: {', '.join(map(repr, JOINS))}")
    its = stack.interspaces
    if choices is None:
        if components is not None or genus is not None:
            caps = "contours" if (end_caps == "smooth" and joins == "bridge") else "regions"
            choices = stack.best_topology(components=components, genus=genus, objective=objective,
                                          caps=caps).topology.choices
        else:
            choices = [it.ranked(1, objective=objective).best for it in its]
    choices = tuple(choices)
    if len(choices) != len(its):
        raise OutOfRangeError(f"{len(choices)} choices for {len(its)} interspaces")
    b = _Builder()
    loops = []  # per slice: per contour, vertex ids in material orientation
    depths = []
    for s in stack.slices:
        d = s.depths()
        depths.append(d)
        row = []
        for c, dep in zip(s.contours, d):
            ids = b.add(np.c_[c, np.full(len(c), s.z)])
            row.append(ids if dep % 2 == 1 else ids[::-1])
        loops.append(row)
    n_contour_vertices = len(b.verts)  # the input contours' points come first
    total = len(its) + 2
    band_jobs: list = []  # the minimal-area bands, tiled together at the end (in threads)
    for it, cand in zip(its, choices):
        if progress is not None:
            progress(it.index, total, "interspaces")
        i, h = it.index, it.spacing
        zl, zu = it.lower.z, it.upper.z
        comps = {"lower": {j: [j] for j in range(len(it.lower))}, "upper": {j: [j] for j in range(len(it.upper))}}
        loop_of = {"lower": {j: list(loops[i][j]) for j in range(len(it.lower))},
                   "upper": {j: list(loops[i + 1][j]) for j in range(len(it.upper))}}
        join_pts = {"lower": [p for p in cand.singular_points if p.side == "lower" and p.kind != "e0"],
                 "upper": [p for p in cand.singular_points if p.side == "upper" and p.kind != "e0"]}
        # per matched part: merge its joins in order
        for lower, upper in cand.components:
            if not lower or not upper:
                continue
            if (len(lower) > 1 or len(upper) > 1) and joins == "morph":
                void = min(depths[i][j] for j in lower) % 2 == 0
                if _morph(b, [loops[i][j] for j in lower], [loops[i + 1][j] for j in upper], zl, zu, void=void):
                    continue
            for side, members, z0, sign in (("lower", lower, zl, 1.0), ("upper", upper, zu, -1.0)):
                mine = [p for p in join_pts[side] if p.joined[0][0] in members]
                key = {j: j for j in members}  # contour -> representative
                for k, p in enumerate(mine, start=1):
                    ra, rb = key[p.joined[0][0]], key[p.joined[1][0]]
                    z = z0 + sign * 0.5 * h * k / (len(mine) + 1)
                    loop_of[side][ra] = _bridge(b, loop_of[side][ra], loop_of[side][rb], z, side == "upper")
                    for j, r in key.items():
                        if r == rb:
                            key[j] = ra
                comps[side][members[0]] = key[members[0]]
            lo = loop_of["lower"][comps["lower"][lower[0]]]
            up = loop_of["upper"][comps["upper"][upper[0]]]
            rebuild = None
            if joins == "morph" and len(lower) == 1 and len(upper) == 1:
                void = depths[i][lower[0]] % 2 == 0
                rebuild = (lambda lo=lo, up=up, zl=zl, zu=zu, void=void:
                           _morph(b, [lo], [up], zl, zu, void=void, align=True))
            band_jobs.append((lo, up, b.xyz(lo), b.xyz(up), rebuild))
        # vanishing contours
        for side, e0, z0, sgn, dep in (("lower", cand.lower_e0, zl, 1.0, depths[i]),
                                        ("upper", cand.upper_e0, zu, -1.0, depths[i + 1])):
            if not e0:
                continue
            top = min(dep[j] for j in e0)
            for j in e0:
                f = 1.0 / (1 + dep[j] - top)
                z_apex = z0 + sgn * 0.5 * h * f
                if joins == "morph" and _morph(b, [loop_of[side][j]], [], z0, z_apex, dome=True, void=dep[j] % 2 == 0):
                    continue
                _cone(b, loop_of[side][j], z_apex, upward=(sgn > 0))
    _tile_bands(b, band_jobs)
    if end_caps == "flat" and stack.slices:
        _flat_cap(b, stack.slices[0], loops[0], depths[0], top=False)
        if len(stack.slices) > 1:
            _flat_cap(b, stack.slices[-1], loops[-1], depths[-1], top=True)
    if end_caps == "smooth" and stack.slices and joins == "morph":
        # a dome over each material region, half a spacing high (flat where the dome fails)
        first_h = its[0].spacing if its else 1.0
        last_h = its[-1].spacing if its else 1.0
        for idx, sgn, hh in ((0, -1.0, first_h), (len(stack.slices) - 1, 1.0, last_h)):
            s = stack.slices[idx]
            for region in s.regions():
                if not _morph(b, [loops[idx][j] for j in region], [], s.z, s.z + sgn * 0.5 * hh, dome=True):
                    _flat_cap(b, s, loops[idx], depths[idx], top=sgn > 0, only=region)
            if len(stack.slices) == 1:
                break
    elif end_caps == "smooth" and stack.slices:
        first_h = its[0].spacing if its else 1.0
        last_h = its[-1].spacing if its else 1.0
        for idx, sgn, hh in ((0, -1.0, first_h), (len(stack.slices) - 1, 1.0, last_h)):
            s = stack.slices[idx]
            for j, dep in enumerate(depths[idx]):
                _cone(b, loops[idx][j], s.z + sgn * 0.5 * hh / dep, upward=(sgn > 0))
            if len(stack.slices) == 1:
                break
    if progress is not None:
        progress(len(its), total, "checking")
    v = np.array(b.verts, dtype=np.float64).reshape(-1, 3)
    f = np.array(b.faces, dtype=np.int64).reshape(-1, 3)
    from .check import self_intersections

    pairs = self_intersections(v, f, limit=100000) if len(f) else []
    if pairs and b.parts:
        v, f, pairs = _repair(b, pairs)
    rep = check_mesh(v, f, crossings=min(len(pairs), 1000))
    if end_caps != "none" and its:
        # the mesh must be the surface the chosen Reeb graph predicts: fail loudly if not
        from ..errors import InternalError
        from ..topology.stack_topology import surface_summary

        regions = None
        if end_caps == "flat" or joins == "morph":
            regions = (stack.slices[0].regions(), stack.slices[-1].regions())
        k, _, g = surface_summary([len(s) for s in stack.slices], [c.components for c in choices], regions)
        if not rep.ok or (rep.components, rep.genus) != (k, g):
            raise InternalError(
                f"the reconstructed mesh is not the predicted surface (closed={rep.closed}, oriented="
                f"{rep.oriented}, manifold={rep.vertex_manifold}, components {rep.components} vs {k}, "
                f"genus {rep.genus} vs {g}); please report this input")
    if smoothing != "none":
        from .smoothing import _smooth

        if progress is not None:
            progress(len(its) + 1, total, "smoothing")
        fixed = np.zeros(len(v), dtype=bool)
        fixed[:n_contour_vertices] = True
        v, f, crossings = _smooth(v, f, fixed, smoothing, base_pairs=pairs)
        if crossings is None:
            crossings = len(self_intersections(v, f, limit=1000))
        crossings = min(crossings, 1000)
        if end_caps == "none":  # subdivision keeps the topology; only an open mesh's boundary grows
            rep = check_mesh(v, f, crossings=crossings)
        else:  # the topology is kept; the crossings are counted anew
            from dataclasses import replace

            rep = replace(rep, self_intersections=crossings)
    if progress is not None:
        progress(total, total, "done")
    return Reconstruction(vertices=v, faces=f, choices=choices, report=rep, smoothing=smoothing)
