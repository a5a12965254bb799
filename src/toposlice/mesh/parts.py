"""The parts of a surface and the ways to build each (SPEC §7), on a :class:`_Builder`.

A part is a group of faces built for one piece of the chosen topology: a one-to-one band
between two contours, a component with joins (a morph, or contours bridged at their closest
points), a vanishing contour (a dome or a cone), an end region (a dome or a flat cap). Each
builder appends its faces to the builder and registers the other ways to build the same part
(:class:`Way`, named, in order), which the repair (:mod:`toposlice.mesh.repair`) walks when the
part crosses the surface.

Vertex ids: the builder starts with the input contours' points (the stack's layout,
:mod:`toposlice.mesh.pipeline`); every id below that count is an input point, which never
moves.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np

from .. import _core
from ..geometry.predicates import inside_region, signed_area, successors
from ..io._common import require
from ..parallel import on_pool_thread, thread_pool

class Way(NamedTuple):
    """One way to build a part: ``build()`` appends the part to the builder and returns True,
    or adds nothing and returns False (that way cannot make it)."""

    name: str
    build: Callable[[], bool]


class _Part:
    """Faces ``[start, end)`` of the builder that make one part of kind ``kind`` (``"band"``,
    ``"stitch"``, ``"join"``, ``"vanish"``, ``"end"``), with the other ``ways`` to build it,
    in the order the repair tries them when the part crosses the surface. ``parent``: the part
    being rebuilt when this one was made (removing a part removes what was rebuilt inside it)."""

    __slots__ = ("kind", "start", "end", "ways", "parent", "alive")

    def __init__(self, kind, start, end, ways, parent):
        self.kind, self.start, self.end, self.ways = kind, start, end, list(ways)
        self.parent, self.alive = parent, True


class _Grow:
    """A growing (n, 3) array: rows pushed at the end, dropped from the end."""

    def __init__(self, dtype):
        self._a = np.empty((4096, 3), dtype=dtype)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def push(self, rows) -> None:
        rows = np.asarray(rows, dtype=self._a.dtype).reshape(-1, 3)
        need = self._n + len(rows)
        if need > len(self._a):
            grown = np.empty((max(need, 2 * len(self._a)), 3), dtype=self._a.dtype)
            grown[:self._n] = self._a[:self._n]
            self._a = grown
        self._a[self._n:need] = rows
        self._n = need

    def truncate(self, n: int) -> None:
        self._n = min(self._n, n)

    def view(self) -> np.ndarray:
        return self._a[:self._n]


class _Verts:
    """A block's vertices: the input points ``base`` (ids 0 .. N-1, shared with every block and
    not copied), then the block's own rows (ids N on), pushed at the end."""

    def __init__(self, base=None):
        self.base = np.zeros((0, 3)) if base is None else np.asarray(base, dtype=np.float64).reshape(-1, 3)
        self.own = _Grow(np.float64)

    def __len__(self) -> int:
        return len(self.base) + len(self.own)

    def push(self, rows) -> None:
        self.own.push(rows)

    def view(self) -> np.ndarray:
        """All of them, as one (N + own, 3) array (a copy)."""
        return np.concatenate([self.base, self.own.view()])

    def take(self, ids) -> np.ndarray:
        """The rows ``ids`` (int64 array), as ``view()[ids]``."""
        n = len(self.base)
        if not len(ids):
            return self.base[ids]
        if ids[0] < n:
            try:  # (most are input points)
                return self.base.take(ids, axis=0)
            except IndexError:  # some of the block's own
                pass
        elif int(ids.min()) >= n:
            return self.own.view().take(ids - n, axis=0)
        mine = ids >= n
        out = np.empty((len(ids), 3))
        out[~mine] = self.base[ids[~mine]]
        out[mine] = self.own.view()[ids[mine] - n]
        return out


class _Loop(list):
    """A contour's vertex ids in the layout: a list, with the same ids as an int64 array
    (``ids``, read-only) made once, which the builders read instead of converting the list
    each time. A list made from it (a slice, a sum) is a plain list."""

    __slots__ = ("ids",)

    def __init__(self, ids):
        super().__init__(ids)
        self.ids = np.asarray(self, dtype=np.int64)
        self.ids.setflags(write=False)


def _ids(loop) -> np.ndarray:
    """A loop's vertex ids as an int64 array."""
    return loop.ids if type(loop) is _Loop else np.asarray(loop, dtype=np.int64)


def _joined_ids(lo, up) -> np.ndarray:
    """The ids of loop ``lo`` then those of loop ``up`` (lists or arrays), as an int64 array."""
    return np.concatenate((_ids(lo), _ids(up)))


class _Builder:
    """Vertices and faces of one block of the surface, with its parts. ``base`` (N, 3): the
    input contours' points, which come first (ids 0 .. N-1)."""

    def __init__(self, base=None):
        self.verts = _Verts(base)
        self.faces = _Grow(np.int64)
        self.parts: list[_Part] = []
        self.bridged: set = set()  # pairs of input points joined by a bridge (see _bridge)
        self._inside = None  # the part whose rebuild is running (see inside())

    def part(self, kind: str, start: int, ways) -> None:
        """Register faces ``[start, end)`` as a part of ``kind`` with its other ``ways``; the
        parts registered while it was built become its children (rebuilding it removes
        them)."""
        if ways:
            new = _Part(kind, start, len(self.faces), ways, self._inside)
            for q in reversed(self.parts):
                if q.start < start:
                    break
                if q.parent is self._inside:
                    q.parent = new
            self.parts.append(new)

    @contextmanager
    def inside(self, part: _Part):
        """While a part is rebuilt (by the repair): the parts registered meanwhile are its
        children."""
        outer, self._inside = self._inside, part
        try:
            yield part
        finally:
            self._inside = outer

    def add_rows(self, pts3) -> np.ndarray:
        """Append vertices; their ids (int64)."""
        start = len(self.verts)
        self.verts.push(pts3)
        return np.arange(start, len(self.verts), dtype=np.int64)

    def add(self, pts3) -> list[int]:
        """Append vertices; their ids (ints)."""
        return self.add_rows(pts3).tolist()

    def xyz(self, ids) -> np.ndarray:
        return self.verts.take(_ids(ids))


def _bridge(b: _Builder, lx: list, ly: list, z: float, upper_side: bool, slices=None, avoid=frozenset()) -> list:
    """Merge two loops at their closest points into one composite loop, with a small saddle
    patch: the loops' edges (x_i, x_i+1) and (y_j, y_j+1) are replaced by the bridge
    x_i → S → y_j+1 ... y_j → S' → x_i+1, where S and S' are new vertices over the bridge
    (the e1 singular point), and four triangles close the gap between the old and new edges.
    No vertex appears twice in the composite, so its band is a manifold.

    ``slices``: ``(this slice's contours, the other slice's contours)``; then the bridge is
    the one among the 64 closest pairs that runs most where the other slice already has what
    the join makes (material between two joining siblings, void where a hole opens), plus a
    twentieth of its length: the junction follows the other slice instead of cutting across
    it.

    ``avoid``: pairs of input points (frozensets) that the block on the other side of this
    slice bridges already; a bridge through the same pair would give both blocks the edge
    between them (not a manifold), so such pairs are not taken. The pairs this bridge uses are
    added to ``b.bridged``."""
    px, py = b.xyz(lx)[:, :2], b.xyz(ly)[:, :2]
    d = ((px[:, None, :] - py[None, :, :]) ** 2).sum(-1)
    nx, ny = len(lx), len(ly)
    if avoid:
        for i in range(nx):
            for j in range(ny):
                if frozenset((lx[i], ly[(j + 1) % ny])) in avoid or frozenset((ly[j], lx[(i + 1) % nx])) in avoid:
                    d[i, j] = np.inf
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if slices is not None:
        order = np.argsort(d, axis=None)[:64]
        order = order[np.isfinite(d.ravel()[order])]
        ii, jj = np.unravel_index(order, d.shape)
        s = (np.arange(8) + 0.5) / 8
        pts = px[ii, None, :] + s[None, :, None] * (py[jj] - px[ii])[:, None, :]  # (k, 8, 2)
        here = inside_region(pts.reshape(-1, 2), slices[0]).reshape(pts.shape[:2])
        there = inside_region(pts.reshape(-1, 2), slices[1]).reshape(pts.shape[:2])
        length = np.sqrt(d[ii, jj])
        score = (here == there).mean(axis=1) * length + 0.05 * length
        k = int(np.argmin(score))
        i, j = int(ii[k]), int(jj[k])
    xi, xi1 = lx[i], lx[(i + 1) % nx]
    yj, yj1 = ly[j], ly[(j + 1) % ny]
    pa, pb = b.xyz([xi, yj1])[:, :2], b.xyz([yj, xi1])[:, :2]
    s, s2 = b.add([[*(0.5 * (pa[0] + pa[1])), z], [*(0.5 * (pb[0] + pb[1])), z]])
    b.bridged.update((frozenset((xi, yj1)), frozenset((yj, xi1))))
    patch = [(xi, xi1, s2), (xi, s2, s), (yj, yj1, s), (yj, s, s2)]
    if upper_side:  # the band uses the upper composite's edges the other way round
        patch = [(a, c, b_) for a, b_, c in patch]
    b.faces.push(patch)
    x_run = [lx[(i + 1 + k) % nx] for k in range(nx)]  # x_i+1 ... x_i
    y_run = [ly[(j + 1 + k) % ny] for k in range(ny)]  # y_j+1 ... y_j
    return x_run + [s] + y_run + [s2]


_BRIDGE_WAYS = tuple((pick, how, lift) for lift in (1.0, 0.25) for pick in ("free", "closest")
                     for how in ("area", "sheared"))


def _bridged(b: _Builder, frame, slice_xy: tuple, pick: str = "free", how: str = "area", lift: float = 1.0,
             first: bool = True, avoid=frozenset()) -> bool:
    """A component with joins, SPEC §7 (``frame``: its :class:`~toposlice.mesh.frames.ComponentFrame`):
    on each side its contours are merged in the candidate's join order into one composite loop
    (:func:`_bridge`, at the closest points with ``pick="closest"``, else where the other slice
    agrees; the side's singular points at their SPEC §7 heights, ``lift`` times as far from
    the slice), and the two composites are tiled as a band (``how``, see :func:`_band`). The
    first build registers the other ways (:data:`_BRIDGE_WAYS`) as the repair's
    alternatives. ``avoid``: see :func:`_bridge`."""
    start = len(b.faces)
    composite = {}
    for sf in (frame.lower, frame.upper):
        loop_of = {j: list(lp) for j, lp in zip(sf.members, sf.loops)}
        key = {j: j for j in sf.members}  # contour -> representative
        here, there = slice_xy if sf.side == "lower" else slice_xy[::-1]
        for k, p in enumerate(sf.joins, start=1):
            ra, rb = key[p.joined[0][0]], key[p.joined[1][0]]
            z = sf.z + lift * (sf.join_height(k, frame.h) - sf.z)
            loop_of[ra] = _bridge(b, loop_of[ra], loop_of[rb], z, sf.side == "upper",
                                  slices=(here, there) if pick == "free" else None, avoid=avoid)
            for j, r in key.items():
                if r == rb:
                    key[j] = ra
        composite[sf.side] = loop_of[key[sf.members[0]]]
    _band(b, composite["lower"], composite["upper"], how)
    if first:
        b.part("join", start, [Way(f"bridge {'/'.join(map(str, w))}",
                                   lambda w=w: _bridged(b, frame, slice_xy, *w, first=False, avoid=avoid))
                               for w in _BRIDGE_WAYS if w != (pick, how, lift)])
    return True


def _centroid(xy: np.ndarray) -> np.ndarray:
    """Area centroid of a polygon (the e0 singular point's position, SPEC §7)."""
    q = xy - xy[0]
    x, y = q[:, 0], q[:, 1]
    x1, y1 = successors(x), successors(y)
    w = x * y1 - x1 * y
    a = w.sum()
    if abs(a) < 1e-300:
        return xy.mean(axis=0)
    return xy[0] + np.array([((x + x1) * w).sum(), ((y + y1) * w).sum()]) / (3 * a)


def _cone(b: _Builder, loop: list, z_apex: float, upward: bool) -> None:
    pts = b.xyz(loop)
    c = _centroid(pts[:, :2])
    (apex,) = b.add([[c[0], c[1], z_apex]])
    a = _ids(loop)
    c2 = successors(a)
    tip = np.full(len(a), apex, dtype=np.int64)
    b.faces.push(np.c_[a, c2, tip] if upward else np.c_[tip, c2, a])


def _oriented_like(b: _Builder, loop, ref_ids):
    """``loop`` (a list or an array of vertex ids) turned to run the same way round as the
    contour ``ref_ids``."""
    a = signed_area(b.xyz(loop)[:, :2])
    r = signed_area(b.xyz(ref_ids)[:, :2])
    return loop if (a > 0) == (r > 0) else loop[::-1]


def _sheared(lo_xyz: np.ndarray, up_xyz: np.ndarray) -> np.ndarray:
    """The upper loop moved so that the two loops' area centroids are one above the other: a
    band tiled there and sheared back (an affine map, which keeps faces apart) follows a
    slanted tube instead of folding across it."""
    shift = _centroid(lo_xyz[:, :2]) - _centroid(up_xyz[:, :2])
    out = up_xyz.copy()
    out[:, :2] += shift
    return out


def _band(b: _Builder, lo: list, up: list, how: str = "area", ways=(), kind: str = "band") -> bool:
    """A band between two loops that run round the material the same way: ``"area"`` the
    minimal-area band (Fuchs, Kedem, Uselton), ``"sheared"`` the same tiled with the loops'
    centroids aligned, ``"stitch"`` the fast arc-length band for two loops close to each other.
    ``ways``: the other ways to build it when it crosses the surface."""
    start = len(b.faces)
    lo_xyz, up_xyz = b.xyz(lo), b.xyz(up)
    if how == "stitch":
        faces = _core.stitch3(lo_xyz, up_xyz)
    else:
        faces = _core.tile3(lo_xyz, _sheared(lo_xyz, up_xyz) if how == "sheared" else up_xyz)[1]
    b.faces.push(_joined_ids(lo, up)[faces])
    b.part(kind, start, ways)
    return True


def _band_ways(b: _Builder, lo: list, up: list, hows) -> list:
    """The band between ``lo`` and ``up`` built each of ``hows`` (see :func:`_band`)."""
    return [Way(f"band {how}", lambda how=how: _band(b, lo, up, how)) for how in hows]


def _morph(b: _Builder, lower_loops: list, upper_loops: list, z0: float, z1: float, dome: bool = False,
           void: bool = False, align: bool = False, openings=(), neighbours=None, extractor: str = "auto") -> bool:
    """Add a morph part (see :mod:`toposlice.mesh.morph`) stitched to the given contour loops
    (vertex ids in material orientation; ``void``: the part bounds a hole, whose inside is
    not material); False (nothing added) when the morph does not have the asked topology."""
    from .morph import placed_part

    lo_xy = [b.xyz(lp)[:, :2] for lp in lower_loops]
    up_xy = [b.xyz(lp)[:, :2] for lp in upper_loops]
    res = placed_part(lo_xy, up_xy, z0, z1, dome=dome, void=void, align=align, openings=openings, neighbours=neighbours,
                      extractor=extractor)
    if res is None:
        return False
    v, f, lb, ub = res
    ids = b.add_rows(v)
    b.faces.push(ids[f])
    down = z1 < z0  # the part lies below the contours it starts from
    for lp, contour in zip(lb, lower_loops):
        mt = _oriented_like(b, ids[lp], contour)
        lo, up = (mt, contour) if down else (contour, mt)
        _band(b, lo, up, "stitch", _band_ways(b, lo, up, ("area", "sheared")), kind="stitch")
    for lp, contour in zip(ub, upper_loops):
        mt = _oriented_like(b, ids[lp], contour)
        _band(b, mt, contour, "stitch", _band_ways(b, mt, contour, ("area", "sheared")), kind="stitch")
    return True


def _vanish(b: _Builder, loop: list, z0: float, z_apex: float, upward: bool, void: bool, morph: bool,
            way: tuple | None = None) -> bool:
    """Close a vanishing contour: a dome (the morph, ``morph``) or else a cone, up to
    ``z_apex``. Lower domes and cones are the repair's alternatives (a dome that runs into a
    neighbouring part)."""
    ways = (("dome", 1.0), ("dome", 0.5), ("cone", 0.5), ("dome", 0.2), ("cone", 0.2)) if morph else \
        (("cone", 1.0), ("cone", 0.5), ("cone", 0.2))
    start = len(b.faces)
    kind, frac = way or ways[0]
    z = z0 + frac * (z_apex - z0)
    if kind == "cone" or not _morph(b, [loop], [], z0, z, dome=True, void=void):
        if kind == "dome" and way is not None:
            return False  # the alternative dome does not exist; the next way is tried
        _cone(b, loop, z, upward=upward)
    if way is None:
        b.part("vanish", start, [Way(f"{w[0]} {w[1]}", lambda w=w: _vanish(b, loop, z0, z_apex, upward, void, morph, w))
                                 for w in ways[1:]])
    return True


def _end_dome(b: _Builder, s, region: list, loops_row: list, depths: list, sgn: float, height: float,
              way: float | None = None) -> bool:
    """A smooth end cap over one material region of an end slice: a dome ``height`` high
    (lower domes, then the flat cap, are the repair's alternatives)."""
    ways = (1.0, 0.5, 0.2, 0.0)
    start = len(b.faces)
    frac = ways[0] if way is None else way
    ok = frac > 0 and _morph(b, [loops_row[j] for j in region], [], s.z, s.z + sgn * frac * height, dome=True)
    if not ok:
        if way is not None and frac > 0:
            return False
        _flat_cap(b, s, loops_row, depths, top=sgn > 0, only=region)
    if way is None:
        b.part("end", start, [Way(f"dome {w}" if w else "flat", lambda w=w: _end_dome(b, s, region, loops_row, depths, sgn,
                                                                                  height, w)) for w in ways[1:]])
    return True


def neighbour_ids(choices, i: int, lower, upper, n_slices: int) -> tuple[list, list]:
    """For the component ``(lower, upper)`` of interspace ``i``: the contours it continues into
    on slice ``i - 1`` and on slice ``i + 2`` (indices, through the neighbouring interspaces'
    candidates)."""
    before, after = [], []
    if i > 0:
        for lo, up in choices[i - 1].components:
            if set(up) & set(lower):
                before.extend(lo)
    if i + 2 < n_slices:
        for lo, up in choices[i + 1].components:
            if set(lo) & set(upper):
                after.extend(up)
    return before, after


def _neighbours(stack, choices, i: int, lower: list, upper: list):
    """For the component ``(lower, upper)`` of interspace ``i``: the contours it continues into
    on the slices below and above (:func:`neighbour_ids`), with the spacings, for
    :func:`toposlice.mesh.morph.morph_part`; None when neither exists."""
    sl = stack.slices
    before_ids, after_ids = neighbour_ids(choices, i, lower, upper, len(sl))
    if not before_ids and not after_ids:
        return None
    before = [sl[i - 1].contours[j] for j in before_ids]
    after = [sl[i + 2].contours[j] for j in after_ids]
    h_before = sl[i].z - sl[i - 1].z if i > 0 else 1.0
    h_after = sl[i + 2].z - sl[i + 1].z if i + 2 < len(sl) else 1.0
    return before, h_before, after, h_after


#: Fewer bands than this are tiled in the calling thread (a pool costs more than it saves).
PARALLEL_BANDS = 2
def _tile_bands(b: _Builder, jobs) -> None:
    """Minimal-area bands for ``(lo ids, up ids, lo xyz, up xyz, ways)`` jobs; the core
    releases the interpreter, so the bands are tiled on every core."""
    def tile(job):
        return _core.tile3(job[2], job[3])[1]

    pool = thread_pool("bands") if len(jobs) >= PARALLEL_BANDS and not on_pool_thread("blocks") else None
    results = list(pool.map(tile, jobs)) if pool is not None else [tile(j) for j in jobs]
    for (lo, up, _, _, ways), faces in zip(jobs, results):
        start = len(b.faces)
        b.faces.push(_joined_ids(lo, up)[faces])
        b.part("band", start, ways)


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
        a, c, d = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
        up = (c[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (c[:, 1] - a[:, 1]) * (d[:, 0] - a[:, 0]) > 0
        faces = ids[tri]
        b.faces.push(np.where((up == top)[:, None], faces, faces[:, ::-1]))


def _restore_skipped(tri: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Earcut drops collinear ring vertices; fan them back into the triangle whose edge skips
    them, so that every ring edge of the cap is an edge of the mesh."""
    n = int(ends[-1])
    starts = np.concatenate([[0], ends[:-1]]).astype(np.int64)
    nxt = np.empty(n, dtype=np.int64)
    for a, e in zip(starts, ends):
        idx = np.arange(a, e)
        nxt[idx] = successors(idx)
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
