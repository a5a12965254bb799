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
  contours are its level sets, shaped by both sides (and bent as the neighbouring slices go);
  where no variant of the morph has the topology the candidate asks for, that part is built
  as with ``"bridge"``. The morph places a join where the two sides' shapes meet; ``e1_pc``
  joins it cannot make by itself are opened by corridors at their SPEC §7 heights.
- ``joins="bridge"``: SPEC §7 literally. The contours of a block are merged in the candidate's
  join order into one composite contour, bridged at their closest points through two new
  vertices over the bridge (the e1 singular point, lifted into the interspace, the side's
  joins spaced evenly between the slice and the middle) and a four-triangle saddle patch; a
  vanishing contour is closed by a cone to its centroid; smooth end caps are cones contour by
  contour.
- ``end_caps="flat"`` closes each material region of the end slices in its plane (ear
  clipping, mapbox-earcut), so that a ring stays a ring; ``"none"`` leaves them open.
- Parts whose faces cross the rest are rebuilt each other way in turn, kept only when they
  cross less (a stitch by minimal area; a one-to-one band sheared onto its centroids or by a
  morph whose two sides move toward each other; a bridged component with the other bridge
  choice or lower saddles; lower domes, cones or a flat cap). What still crosses is untangled
  in the core by edge flips and by moving built vertices (never an input point or a contour
  edge). Then the mesh is checked (closed, oriented, manifold, crossings) and its components
  and genus must be the chosen Reeb graph's, else ``InternalError``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core
from ..errors import OutOfRangeError
from ..geometry.frame import stack_frame, to_patient
from ..geometry.predicates import inside_region, nearest_on_polygon, signed_area
from ..io._common import require
from ..topology.ranking import inexact_note
from .check import MeshReport, check_mesh, mesh_area, mesh_volume

__all__ = ["Reconstruction", "PlacedSingularPoint", "reconstruct", "singular_point_places", "END_CAPS", "JOINS"]

END_CAPS = ("smooth", "flat", "none")
JOINS = ("morph", "bridge")
GAPS = ("split", "bridge", "error")


@dataclass(frozen=True)
class PlacedSingularPoint:
    """A singular point of the chosen topology where SPEC §7 places it.

    Attributes
    ----------
    interspace : int
        Index of the interspace (between slices ``interspace`` and ``interspace + 1``).
    kind : {"e0", "e1_si", "e1_pc"}
    side : {"lower", "upper"}
        The slice whose contours it concerns.
    contours : tuple of int
        The input contours involved (of that slice).
    position : (3,) float64
        ``x, y``: for e0 the area centroid of the vanishing contour, for e1 the midpoint of the
        closest points of the two joining contours; ``z``: the side's singular points of one
        component spaced evenly from the slice toward the middle of the interspace, in
        operator order (a vanishing contour inside another one lower). These are the
        planes' own coordinates; the position is then mapped to patient coordinates when the
        stack has a frame (planes that are not axial, :mod:`toposlice.geometry.frame`).
    """

    interspace: int
    kind: str
    side: str
    contours: tuple
    position: np.ndarray


def _e1_height(z0: float, sign: float, h: float, k: int, m: int) -> float:
    """SPEC §7: the k-th of a component's m joins on a side, spaced evenly from the slice at
    ``z0`` toward the middle of the interspace (``sign`` +1 upward, spacing ``h``)."""
    return z0 + sign * 0.5 * h * k / (m + 1)


def _e0_height(z0: float, sign: float, h: float, below: int) -> float:
    """SPEC §7: a vanishing contour closes half the spacing from its slice; one nested
    ``below`` levels inside another vanishing contour closes nearer (E0 in operator order)."""
    return z0 + sign * 0.5 * h / (1 + below)


def singular_point_places(stack, choices) -> tuple:
    """SPEC §7 places of every singular point of ``choices`` (one candidate per interspace):
    a tuple of :class:`PlacedSingularPoint`. ``joins="bridge"`` builds its saddles and cones
    there; the default morph makes the same topology with its joins where the shapes meet.

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> square, diamond = [[0, 0], [2, 0], [2, 2], [0, 2]], [[3, 1], [4, 0], [5, 1], [4, 2]]
    >>> st = ContourStack.from_slices([(0.0, [square, diamond]), (4.0, [[[0, 0], [5, 0], [5, 2], [0, 2]]])])
    >>> p, = singular_point_places(st, [st.interspaces[0].ranked(1).best])
    >>> p.kind, p.side, p.position.tolist()
    ('e1_si', 'lower', [2.5, 1.0, 1.0])
    """
    out = []
    for it, cand in zip(stack.interspaces, choices):
        h = it.spacing
        for side, sl, z0, sgn, e0 in (("lower", it.lower, it.lower.z, 1.0, cand.lower_e0),
                                      ("upper", it.upper, it.upper.z, -1.0, cand.upper_e0)):
            dep = sl.depths()
            if e0:
                top = min(dep[j] for j in e0)
                for j in e0:
                    c = _centroid(np.asarray(sl.contours[j]))
                    z = _e0_height(z0, sgn, h, dep[j] - top)
                    out.append(PlacedSingularPoint(it.index, "e0", side, (j,), np.array([c[0], c[1], z])))
            joins = [p for p in cand.singular_points if p.side == side and p.kind != "e0"]
            for lower, upper in cand.components:
                members = lower if side == "lower" else upper
                mine = [p for p in joins if p.joined[0][0] in members]
                for k, p in enumerate(mine, start=1):
                    best = None
                    for a in p.joined[0]:
                        for b in p.joined[1]:
                            for x, y in ((a, b), (b, a)):  # the closest pair, from either side
                                q, d = nearest_on_polygon(sl.contours[x], sl.contours[y])
                                m = int(np.argmin(d))
                                if best is None or d[m] < best[0]:
                                    best = (float(d[m]), 0.5 * (np.asarray(sl.contours[x])[m] + q[m]))
                    z = _e1_height(z0, sgn, h, k, len(mine))
                    out.append(PlacedSingularPoint(it.index, p.kind, side, p.contours,
                                                   np.array([best[1][0], best[1][1], z])))
    return tuple(out)


@dataclass(frozen=True)
class Reconstruction:
    """A reconstructed surface.

    Attributes
    ----------
    vertices : (V, 3) float64
        In the stack's units, patient coordinates (a stack with ``source["frame"]``, built in
        the planes' own frame, is mapped back by it).
    faces : (F, 3) int64
        Outward oriented (for ``end_caps="smooth"``, a closed surface).
    choices : tuple of Candidate
        The candidate used for every interspace.
    report : MeshReport
        Closed, oriented, manifold, components and genus of the mesh.
    smoothing : str
        The smoothing applied.
    singular_points : tuple of PlacedSingularPoint
        The chosen topology's singular points where SPEC §7 places them (see
        :func:`singular_point_places`).
    joins, end_caps : str
        How the surface was built (another way than asked when the asked one could not make
        the chosen topology; ``warnings`` says so).
    warnings : tuple of str
        What the user should know of this result (a ranking that was not exact, a gap between
        planes, smoothing left out); the CLI prints each on standard error.
    """

    vertices: np.ndarray
    faces: np.ndarray
    choices: tuple
    report: MeshReport
    smoothing: str = "none"
    singular_points: tuple = ()
    warnings: tuple = ()
    joins: str = "morph"
    end_caps: str = "smooth"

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


class _Part:
    """Faces ``[start, end)`` of the builder that can be built another way when they cross
    the surface: ``alts`` are callables that append the part anew and return True (False:
    nothing added). ``parent``: the part being rebuilt when this one was made (removing a
    part removes what was rebuilt inside it)."""

    __slots__ = ("start", "end", "alts", "parent", "alive")

    def __init__(self, start, end, alts, parent):
        self.start, self.end, self.alts, self.parent, self.alive = start, end, list(alts), parent, True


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


class _Builder:
    def __init__(self):
        self.verts = _Grow(np.float64)
        self.faces = _Grow(np.int64)
        self.parts: list[_Part] = []
        self._parent = None  # the part whose rebuild is running

    def part(self, start: int, alts) -> None:
        """Register faces ``[start, end)`` as a part with alternatives; the parts registered
        inside it become its children (rebuilding it removes them)."""
        if alts:
            new = _Part(start, len(self.faces), alts, self._parent)
            for q in reversed(self.parts):
                if q.start < start:
                    break
                if q.parent is self._parent:
                    q.parent = new
            self.parts.append(new)

    def add(self, pts3) -> list[int]:
        start = len(self.verts)
        self.verts.push(pts3)
        return list(range(start, len(self.verts)))

    def xyz(self, ids) -> np.ndarray:
        return self.verts.view()[np.asarray(ids, dtype=np.int64)]


def _bridge(b: _Builder, lx: list, ly: list, z: float, upper_side: bool, slices=None) -> list:
    """Merge two loops at their closest points into one composite loop, with a small saddle
    patch: the loops' edges (x_i, x_i+1) and (y_j, y_j+1) are replaced by the bridge
    x_i → S → y_j+1 ... y_j → S' → x_i+1, where S and S' are new vertices over the bridge
    (the e1 singular point), and four triangles close the gap between the old and new edges.
    No vertex appears twice in the composite, so its band is a manifold.

    ``slices``: ``(this slice's contours, the other slice's contours)``; then the bridge is
    the one among the 64 closest pairs that runs most where the other slice already has what
    the join makes (material between two joining siblings, void where a hole opens), plus a
    twentieth of its length: the junction follows the other slice instead of cutting across
    it."""
    px, py = b.xyz(lx)[:, :2], b.xyz(ly)[:, :2]
    d = ((px[:, None, :] - py[None, :, :]) ** 2).sum(-1)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if slices is not None:
        order = np.argsort(d, axis=None)[:64]
        ii, jj = np.unravel_index(order, d.shape)
        s = (np.arange(8) + 0.5) / 8
        pts = px[ii, None, :] + s[None, :, None] * (py[jj] - px[ii])[:, None, :]  # (k, 8, 2)
        here = inside_region(pts.reshape(-1, 2), slices[0]).reshape(pts.shape[:2])
        there = inside_region(pts.reshape(-1, 2), slices[1]).reshape(pts.shape[:2])
        length = np.sqrt(d[ii, jj])
        score = (here == there).mean(axis=1) * length + 0.05 * length
        k = int(np.argmin(score))
        i, j = int(ii[k]), int(jj[k])
    nx, ny = len(lx), len(ly)
    xi, xi1 = lx[i], lx[(i + 1) % nx]
    yj, yj1 = ly[j], ly[(j + 1) % ny]
    pa, pb = b.xyz([xi, yj1])[:, :2], b.xyz([yj, xi1])[:, :2]
    s, s2 = b.add([[*(0.5 * (pa[0] + pa[1])), z], [*(0.5 * (pb[0] + pb[1])), z]])
    patch = [(xi, xi1, s2), (xi, s2, s), (yj, yj1, s), (yj, s, s2)]
    if upper_side:  # the band uses the upper composite's edges the other way round
        patch = [(a, c, b_) for a, b_, c in patch]
    b.faces.push(patch)
    x_run = [lx[(i + 1 + k) % nx] for k in range(nx)]  # x_i+1 ... x_i
    y_run = [ly[(j + 1 + k) % ny] for k in range(ny)]  # y_j+1 ... y_j
    return x_run + [s] + y_run + [s2]


_BRIDGE_WAYS = tuple((pick, how, lift) for lift in (1.0, 0.25) for pick in ("free", "closest")
                     for how in ("area", "sheared"))


def _bridged(b: _Builder, lower: list, upper: list, loops_lo: list, loops_up: list, join_pts: dict, zl: float,
             zu: float, slice_xy: tuple, pick: str = "free", how: str = "area", lift: float = 1.0) -> bool:
    """A component with joins, SPEC §7: on each side its contours are merged in the
    candidate's join order into one composite loop (:func:`_bridge`, at the closest points
    with ``pick="closest"``, else where the other slice agrees; the side's singular points
    spaced evenly from the slice toward the middle, ``lift`` times as far), and the two
    composites are tiled as a band (``how``, see :func:`_band`). The other ways are the
    repair's alternatives."""
    start = len(b.faces)
    h = zu - zl
    composite = {}
    for side, members, loops_row, z0, sign in (("lower", lower, loops_lo, zl, 1.0), ("upper", upper, loops_up, zu, -1.0)):
        mine = [p for p in join_pts[side] if p.joined[0][0] in members]
        loop_of = {j: list(loops_row[j]) for j in members}
        key = {j: j for j in members}  # contour -> representative
        here, there = slice_xy if side == "lower" else slice_xy[::-1]
        for k, p in enumerate(mine, start=1):
            ra, rb = key[p.joined[0][0]], key[p.joined[1][0]]
            z = z0 + lift * (_e1_height(z0, sign, h, k, len(mine)) - z0)
            loop_of[ra] = _bridge(b, loop_of[ra], loop_of[rb], z, side == "upper",
                                  slices=(here, there) if pick == "free" else None)
            for j, r in key.items():
                if r == rb:
                    key[j] = ra
        composite[side] = loop_of[key[members[0]]]
    _band(b, composite["lower"], composite["upper"], how)
    if b._parent is None:  # the first build: the other ways are its alternatives
        b.part(start, [(lambda w=w: _bridged(b, lower, upper, loops_lo, loops_up, join_pts, zl, zu, slice_xy, *w))
                       for w in _BRIDGE_WAYS if w != (pick, how, lift)])
    return True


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
    a = np.asarray(loop, dtype=np.int64)
    c2 = np.roll(a, -1)
    tip = np.full(len(a), apex, dtype=np.int64)
    b.faces.push(np.c_[a, c2, tip] if upward else np.c_[tip, c2, a])


def _oriented_like(b: _Builder, loop: list, ref_ids: list) -> list:
    """``loop`` turned to run the same way round as the contour ``ref_ids``."""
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


def _band(b: _Builder, lo: list, up: list, how: str = "area", alts=()) -> bool:
    """A band between two loops that run round the material the same way: ``"area"`` the
    minimal-area band (Fuchs, Kedem, Uselton), ``"sheared"`` the same tiled with the loops'
    centroids aligned, ``"stitch"`` the fast arc-length band for two loops close to each other.
    ``alts``: the other ways to build it when it crosses the surface."""
    start = len(b.faces)
    lo_xyz, up_xyz = b.xyz(lo), b.xyz(up)
    if how == "stitch":
        faces = _core.stitch3(lo_xyz, up_xyz)
    else:
        faces = _core.tile3(lo_xyz, _sheared(lo_xyz, up_xyz) if how == "sheared" else up_xyz)[1]
    b.faces.push(np.asarray(lo + up, dtype=np.int64)[np.asarray(faces, dtype=np.int64)])
    b.part(start, alts)
    return True


def _band_alts(b: _Builder, lo: list, up: list, hows) -> list:
    return [(lambda how=how: _band(b, lo, up, how)) for how in hows]


def _morph(b: _Builder, lower_loops: list, upper_loops: list, z0: float, z1: float, dome: bool = False,
           void: bool = False, align: bool = False, openings=(), neighbours=None, extractor: str = "auto") -> bool:
    """Add a morph part (see :mod:`toposlice.mesh.morph`) stitched to the given contour loops
    (vertex ids in material orientation; ``void``: the part bounds a hole, whose inside is
    not material); False (nothing added) when the morph does not have the asked topology."""
    from .morph import morph_part

    lo_xy = [b.xyz(lp)[:, :2] for lp in lower_loops]
    up_xy = [b.xyz(lp)[:, :2] for lp in upper_loops]
    res = morph_part(lo_xy, None if dome else up_xy, z0, z1, dome=dome, align=align, openings=openings,
                     neighbours=neighbours, extractor=extractor)
    if res is None:
        return False
    v, f, lb, ub = res
    v = v.copy()
    if void:  # the morph's outside is the material
        f = f[:, ::-1]
    # the loops traced next to the contours move onto them (seen from above): the stitches
    # are then upright ribbons, which cannot fold over
    v = _onto_contours(v, f, [(lp, xy) for lps, xys in ((lb, lo_xy), (ub, up_xy)) for lp, xy in zip(lps, xys)])
    ids = np.asarray(b.add(v))
    b.faces.push(ids[f])
    down = z1 < z0  # the part lies below the contours it starts from
    for lp, contour in zip(lb, lower_loops):
        mt = _oriented_like(b, ids[lp].tolist(), contour)
        lo, up = (mt, contour) if down else (contour, mt)
        _band(b, lo, up, "stitch", _band_alts(b, lo, up, ("area", "sheared")))
    for lp, contour in zip(ub, upper_loops):
        mt = _oriented_like(b, ids[lp].tolist(), contour)
        _band(b, mt, contour, "stitch", _band_alts(b, mt, contour, ("area", "sheared")))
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
        b.part(start, [(lambda w=w: _vanish(b, loop, z0, z_apex, upward, void, morph, w)) for w in ways[1:]])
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
        b.part(start, [(lambda w=w: _end_dome(b, s, region, loops_row, depths, sgn, height, w)) for w in ways[1:]])
    return True


def _contour_edges(loops: list) -> np.ndarray:
    """The input contours' edges as vertex id pairs ``(E, 2)`` (the mesh keeps them)."""
    out = [np.c_[np.asarray(lp), np.roll(np.asarray(lp), -1)] for row in loops for lp in row]
    return np.ascontiguousarray(np.vstack(out) if out else np.zeros((0, 2), np.int64), dtype=np.int64)


def _neighbours(stack, choices, i: int, lower: list, upper: list):
    """For the component ``(lower, upper)`` of interspace ``i``: the contours it continues into
    on the slices below and above (through the neighbouring interspaces' candidates), with the
    spacings, for :func:`toposlice.mesh.morph.morph_part`; None when neither exists."""
    sl = stack.slices
    before, after = [], []
    if i > 0:
        for lo, up in choices[i - 1].components:
            if set(up) & set(lower):
                before.extend(sl[i - 1].contours[j] for j in lo)
    if i + 2 < len(sl):
        for lo, up in choices[i + 1].components:
            if set(lo) & set(upper):
                after.extend(sl[i + 2].contours[j] for j in up)
    if not before and not after:
        return None
    h_before = sl[i].z - sl[i - 1].z if i > 0 else 1.0
    h_after = sl[i + 2].z - sl[i + 1].z if i + 2 < len(sl) else 1.0
    return before, h_before, after, h_after


def _openings(it, lower: list, upper: list, join_pts: dict, depths_lo: list, depths_up: list) -> list:
    """The ``e1_pc`` joins of one component for :func:`toposlice.mesh.morph.morph_part`:
    ``(side, child, parent, t, void)`` with indices into the component's contour lists and
    ``t`` the SPEC §7 height (the side's joins spaced evenly from its slice to the middle)."""
    out = []
    for side, members, sl, dep in (("lower", lower, it.lower, depths_lo), ("upper", upper, it.upper, depths_up)):
        mine = [p for p in join_pts[side] if p.joined[0][0] in members]
        parents = sl.contour_tree()
        for k, p in enumerate(mine, start=1):
            if p.kind != "e1_pc":
                continue
            x, y = p.joined
            pair = next(((a, c) for xs, ys in ((x, y), (y, x)) for a in xs for c in ys
                         if parents[a] == c and a in members and c in members), None)
            if pair is None:
                continue
            t = 0.5 * k / (len(mine) + 1)
            out.append((side, members.index(pair[0]), members.index(pair[1]), t if side == "lower" else 1 - t,
                        dep[pair[0]] % 2 == 0))
    return out


def _onto_contours(v: np.ndarray, f: np.ndarray, loops) -> np.ndarray:
    """Move each loop's vertices (``(vertex ids, contour (n, 2))``) to their nearest contour
    points in x and y, except where that would turn a face of the part over (a loop vertex
    next to a nearly flat face at the slice): those vertices stay."""
    out = v.copy()
    moved = []
    for lp, xy in loops:
        out[lp, :2] = nearest_on_polygon(v[lp, :2], xy)[0]
        moved.extend(lp)
    if not moved:
        return out
    is_moved = np.zeros(len(v), dtype=bool)
    is_moved[moved] = True
    inc = f[is_moved[f].any(axis=1)]
    n0 = np.cross(v[inc[:, 1]] - v[inc[:, 0]], v[inc[:, 2]] - v[inc[:, 0]])
    for _ in range(8):
        n1 = np.cross(out[inc[:, 1]] - out[inc[:, 0]], out[inc[:, 2]] - out[inc[:, 0]])
        dot = (n0 * n1).sum(axis=1)
        turned = dot <= 0.2 * np.linalg.norm(n0, axis=1) * np.linalg.norm(n1, axis=1)
        if not turned.any():
            break
        back = np.unique(inc[turned])
        back = back[is_moved[back]]
        if not len(back):
            break
        out[back] = v[back]
        is_moved[back] = False
    return out


def _tile_bands(b: _Builder, jobs) -> None:
    """Minimal-area bands for ``(lo ids, up ids, lo xyz, up xyz, alts)`` jobs; the core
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
    for (lo, up, _, _, alts), faces in zip(jobs, results):
        start = len(b.faces)
        b.faces.push(np.asarray(lo + up, dtype=np.int64)[np.asarray(faces, dtype=np.int64)])
        b.part(start, alts)


def _repair(b: _Builder, pairs, rounds: int = 4):
    """Rebuild the parts whose faces cross the surface another way, each alternative in turn
    (see :class:`_Part`): a rebuilt part is kept only when it crosses less than the part it
    replaces. Returns the vertices, the kept faces and their crossing pairs."""
    from .check import self_intersections

    removed = np.zeros(len(b.faces), dtype=bool)

    def grow():
        nonlocal removed
        if len(removed) < len(b.faces):
            removed = np.concatenate([removed, np.zeros(len(b.faces) - len(removed), dtype=bool)])

    def owned(p, mask):
        """Mark the live faces of part ``p``: its own range and what was rebuilt inside it."""
        mask[p.start:p.end] = True
        for q in b.parts:
            if q.alive and q.parent is p:
                owned(q, mask)

    def kill(p):
        p.alive = False
        for q in b.parts:
            if q.alive and q.parent is p:
                kill(q)

    def crossings(active):
        keep = ~removed
        v, f = b.verts.view(), b.faces.view()
        kept = np.flatnonzero(keep)
        sub = self_intersections(v, f[keep], limit=1_000_000, active=active[keep])
        return [(int(kept[x]), int(kept[y])) for x, y in sub]

    for _ in range(rounds):
        grow()
        bad = np.zeros(len(b.faces), dtype=bool)
        bad[np.asarray(pairs, dtype=np.int64).ravel()] = True
        todo = [p for p in b.parts if p.alive and p.alts and bad[p.start:p.end].any()]
        # the outermost parts only (a part rebuilt inside one that is rebuilt goes with it)
        ids = {id(p) for p in todo}
        todo = [p for p in todo if not any(id(a) in ids for a in _ancestors(p))]
        if not todo:
            break
        n_before = len(b.faces)
        tried = []  # (old part, its faces mask, new range, new part records)
        for p in todo:
            alt = p.alts.pop(0)
            start, n_parts = len(b.faces), len(b.parts)
            b._parent = new = _Part(start, start, p.alts, p.parent)
            try:
                ok = alt()
            finally:
                b._parent = None
            if not ok:
                b.faces.truncate(start)
                del b.parts[n_parts:]
                continue
            new.end = len(b.faces)
            tried.append((p, new, n_parts))
        if not tried:
            continue
        grow()
        old_mask = np.zeros(len(b.faces), dtype=bool)
        for p, _, _ in tried:
            owned(p, old_mask)
        active = np.zeros(len(b.faces), dtype=bool)
        active[n_before:] = True
        removed |= old_mask  # for the trial
        sub = crossings(active)
        removed &= ~old_mask
        hits = np.zeros(len(b.faces), dtype=np.int64)
        for x, y in sub:
            hits[x] += 1
            hits[y] += 1
        old_hits = np.zeros(len(b.faces), dtype=np.int64)
        for x, y in pairs:
            old_hits[x] += 1
            old_hits[y] += 1
        accepted = np.zeros(len(b.faces), dtype=bool)
        for p, new, n_parts in tried:
            mask = np.zeros(len(b.faces), dtype=bool)
            owned(p, mask)
            if hits[new.start:new.end].sum() < old_hits[mask].sum():
                removed |= mask
                kill(p)
                b.parts.append(new)
                accepted[new.start:new.end] = True
            else:
                removed[new.start:new.end] = True
                for q in b.parts[n_parts:]:
                    q.alive = False
        pairs = [(x, y) for x, y in pairs if not removed[x] and not removed[y]]
        if accepted.any():
            pairs = sorted(set(pairs) | set(crossings(accepted)))
        if not pairs:
            break
    grow()
    keep = ~removed
    v = b.verts.view().copy()
    f = b.faces.view()[keep]
    pos = np.cumsum(keep) - 1
    return v, f, [(int(pos[x]), int(pos[y])) for x, y in pairs if keep[x] and keep[y]]


def _ancestors(p):
    out = []
    while p.parent is not None:
        p = p.parent
        out.append(p)
    return out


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
                genus: int | None = None, progress=None, thickness: float | None = None,
                gaps: str = "split", search_time: float | None = None, _warnings=()) -> Reconstruction:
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
    thickness : float, optional
        For a stack of a single plane only: the thickness of the slab it stands for
        (default: ``stack.source["slice_spacing"]``, which the label-volume reader sets to the
        voxel size and the RTSTRUCT reader to the plane spacing of the file's other
        structures). The slab is centred on the plane: ``end_caps="flat"`` closes it by two
        copies of the contours ``thickness / 2`` above and below; ``"smooth"`` puts the copies
        at ``thickness / 4`` and its domes reach ``thickness / 2``.
    gaps : {"split", "bridge", "error"}
        What to do at a gap, an interspace far wider than the stack's usual spacing
        (:meth:`ContourStack.gaps`: planes left out). ``"split"`` (default): with
        ``topology="auto"`` every contour of both sides closes there (the surface stops on both
        sides of the gap, as a planning system's volume does), with a warning; ``"bridge"``:
        ranked and joined like any interspace, with a warning; ``"error"``: refused
        (:class:`~toposlice.errors.ContourError`).
    search_time : float, optional
        Seconds for the exact ranking of one interspace (default
        :data:`toposlice.topology.ranking.SEARCH_TIME_LIMIT`); an interspace not ranked
        exactly in that time is ranked by its clusters of nearby contours, with a warning.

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
    ways = [(joins, end_caps)]
    if joins == "morph":
        ways.append(("bridge", end_caps))
    if end_caps == "smooth":
        ways += [(j, "flat") for j in ("morph", "bridge") if (j, "flat") not in ways]
    from ..errors import InternalError

    first = None
    for n, (j, caps) in enumerate(ways):
        try:
            r = _reconstruct(stack, topology, objective=objective, end_caps=caps, smoothing=smoothing, joins=j,
                             components=components, genus=genus, progress=progress, thickness=thickness,
                             gaps=gaps, search_time=search_time, _warnings=_warnings)
        except InternalError as e:
            if first is None:
                first = e
            if getattr(e, "choices", None) is None:
                raise
            topology = e.choices  # the same topology, built another way
            continue
        if n:
            r = _with_warning(r, f"built with joins={j!r} and end_caps={caps!r}: with joins={joins!r} and "
                                 f"end_caps={end_caps!r} the mesh was not the chosen topology's ({first})")
        return r
    raise first


def _with_warning(r: Reconstruction, text: str) -> Reconstruction:
    from dataclasses import replace

    return replace(r, warnings=r.warnings + (text,))


def _reconstruct(stack, topology="auto", *, objective: str = "overlap", end_caps: str = "smooth",
                smoothing: str = "interpolating", joins: str = "morph", components: int | None = None,
                genus: int | None = None, progress=None, thickness: float | None = None,
                gaps: str = "split", search_time: float | None = None, _warnings=()) -> Reconstruction:
    """One build (see :func:`reconstruct`)."""
    from ..errors import ContourError

    if len(stack.slices) == 0:
        raise ContourError(f"{_name(stack)}: the stack is empty (no slice has a contour); nothing to reconstruct",
                           path=stack.source.get("path"))
    if len(stack.slices) == 1:
        return _slab(stack, thickness, objective=objective, end_caps=end_caps, smoothing=smoothing, joins=joins,
                     progress=progress)
    if gaps not in GAPS:
        raise OutOfRangeError(f"unknown gaps {gaps!r}; allowed: {', '.join(map(repr, GAPS))}")
    notes: list = list(_warnings)
    gap_at = stack.gaps()
    if gap_at:
        said = stack.describe_gaps()
        if gaps == "error":
            raise ContourError(f"{_name(stack)}: {said} (gaps='split' or 'bridge' to go on)",
                               path=stack.source.get("path"), slice=gap_at[0], z=stack.slices[gap_at[0]].z)
        notes.append(f"{said}; " + ("the surface is closed on both sides of it (gaps='split'; 'bridge' joins "
                                    "across it)" if gaps == "split" else "joined across it (gaps='bridge')"))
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
    split = {g: len(its[g].lower) + len(its[g].upper) for g in gap_at} if gaps == "split" else {}
    if choices is None:
        if components is not None or genus is not None:
            caps = "contours" if (end_caps == "smooth" and joins == "bridge") else "regions"
            choices = stack.best_topology(components=components, genus=genus, objective=objective,
                                          caps=caps, singularities=split or None,
                                          time_limit=search_time).topology.choices
        else:
            choices = []
            for it in its:
                if progress is not None:
                    progress(it.index, len(its) + 2, "ranking")
                r = it.ranked(1, objective=objective, singularities=split.get(it.index), time_limit=search_time)
                if not r.exhaustive:
                    notes.append(inexact_note(it, r, search_time))
                choices.append(r.best)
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
        loop_of = {"lower": loops[i], "upper": loops[i + 1]}
        join_pts = {"lower": [p for p in cand.singular_points if p.side == "lower" and p.kind != "e0"],
                 "upper": [p for p in cand.singular_points if p.side == "upper" and p.kind != "e0"]}
        # per matched part: merge its joins in order
        for lower, upper in cand.components:
            if not lower or not upper:
                continue
            if (len(lower) > 1 or len(upper) > 1) and joins == "morph":
                void = min(depths[i][j] for j in lower) % 2 == 0
                lo_loops, up_loops = [loops[i][j] for j in lower], [loops[i + 1][j] for j in upper]
                # the morph bent as the neighbouring slices go (cubic), else straight: it often
                # has the asked topology already (a hole near the outer contour opens by
                # itself); else the e1_pc joins are opened by corridors
                nb = _neighbours(stack, choices, i, lower, upper)
                if nb is not None and _morph(b, lo_loops, up_loops, zl, zu, void=void, neighbours=nb):
                    continue
                if _morph(b, lo_loops, up_loops, zl, zu, void=void):
                    continue
                openings = _openings(it, lower, upper, join_pts, depths[i], depths[i + 1])
                if openings and _morph(b, lo_loops, up_loops, zl, zu, void=void, openings=openings):
                    continue
                # branches far apart: each contour moves toward its share of the other side
                if _morph(b, lo_loops, up_loops, zl, zu, void=void, align="parts"):
                    continue
            if len(lower) > 1 or len(upper) > 1:
                _bridged(b, lower, upper, loops[i], loops[i + 1], join_pts, zl, zu,
                         (it.lower.contours, it.upper.contours), "free" if joins == "morph" else "closest")
                continue
            lo, up = loops[i][lower[0]], loops[i + 1][upper[0]]
            alts = _band_alts(b, lo, up, ("sheared",))
            if joins == "morph":
                void = depths[i][lower[0]] % 2 == 0
                alts.append(lambda lo=lo, up=up, zl=zl, zu=zu, void=void:
                            _morph(b, [lo], [up], zl, zu, void=void, align=True))
            band_jobs.append((lo, up, b.xyz(lo), b.xyz(up), alts))
        # vanishing contours
        for side, e0, z0, sgn, dep in (("lower", cand.lower_e0, zl, 1.0, depths[i]),
                                        ("upper", cand.upper_e0, zu, -1.0, depths[i + 1])):
            if not e0:
                continue
            top = min(dep[j] for j in e0)
            for j in e0:
                z_apex = _e0_height(z0, sgn, h, dep[j] - top)
                _vanish(b, loop_of[side][j], z0, z_apex, sgn > 0, dep[j] % 2 == 0, joins == "morph")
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
                _end_dome(b, s, region, loops[idx], depths[idx], sgn, 0.5 * hh)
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
    v, f = b.verts.view().copy(), b.faces.view().copy()
    from .check import self_intersections

    pairs = self_intersections(v, f, limit=100000) if len(f) else []
    if pairs and b.parts:
        v, f, pairs = _repair(b, pairs)
    if pairs:  # what is left: edge flips, and built vertices moved (contour points and edges stay)
        movable = np.zeros(len(v), dtype=bool)
        movable[n_contour_vertices:] = True  # built vertices may move, input points never
        v, f, left = _core.untangle_by_flips(v, np.ascontiguousarray(f), _contour_edges(loops), movable, 32,
                                             [(int(x), int(y)) for x, y in pairs])
        pairs = self_intersections(v, f, limit=100000) if left else []
    # drop the vertices of parts that were rebuilt (the input points, all used, keep their ids)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        used[:n_contour_vertices] = True
        v, f = v[used], (np.cumsum(used) - 1)[f]
    v = _apart(v, f, n_contour_vertices)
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
            err = InternalError(
                f"the reconstructed mesh is not the predicted surface (closed={rep.closed}, oriented="
                f"{rep.oriented}, manifold={rep.vertex_manifold}, components {rep.components} vs {k}, "
                f"genus {rep.genus} vs {g}); please report this input")
            err.choices = choices
            raise err
    if smoothing != "none":
        from .smoothing import _smooth

        if progress is not None:
            progress(len(its) + 1, total, "smoothing")
        fixed = np.zeros(len(v), dtype=bool)
        fixed[:n_contour_vertices] = True
        sv, sf, crossings = _smooth(v, f, fixed, smoothing, base_pairs=pairs)
        if crossings is None:
            crossings = len(self_intersections(sv, sf, limit=1000))
        sv = _apart(sv, sf, n_contour_vertices)
        srep = check_mesh(sv, sf, crossings=min(crossings, 1000))
        if srep.ok or not rep.ok:
            v, f, rep = sv, sf, srep
        else:  # smoothing must not break what a file reader sees: keep the unsmoothed mesh
            notes.append(f"{smoothing} smoothing was not applied: the smoothed mesh would not be closed and manifold "
                         f"once written ({srep.merged_vertices} merged vertices, {srep.degenerate_faces} zero-area faces)")
            smoothing = "none"
    places = singular_point_places(stack, choices)
    frame = stack_frame(stack)
    if frame is not None:  # planes that are not axial: back to patient coordinates (a rotation)
        from dataclasses import replace

        v = to_patient(v, frame)
        places = tuple(replace(s, position=to_patient(s.position[None], frame)[0]) for s in places)
        rep = check_mesh(v, f, crossings=rep.self_intersections)  # of what is written
    if progress is not None:
        progress(total, total, "done")
    return Reconstruction(vertices=v, faces=f, choices=choices, report=rep, smoothing=smoothing,
                          singular_points=places, warnings=tuple(notes), joins=joins, end_caps=end_caps)


def _name(stack) -> str:
    src = stack.source
    where = str(src.get("path") or "stack")
    if src.get("structure"):
        where += f", structure {src['structure']!r}"
    elif src.get("label") is not None:
        where += f", label {src['label']}"
    return where


def _slab(stack, thickness, **options) -> Reconstruction:
    """A single plane as a closed slab (see :func:`reconstruct`, ``thickness``)."""
    import math

    from ..errors import ContourError
    from ..stack import ContourStack, Slice
    from ..topology.candidates import _wrap

    s = stack.slices[0]
    t = thickness if thickness is not None else stack.source.get("slice_spacing")
    if t is None:
        raise ContourError(f"{_name(stack)}: the structure lies on a single plane (z = {s.z:.6g} {stack.units}) and "
                           "its thickness is unknown; give it (--thickness MM, thickness=...)",
                           path=stack.source.get("path"), slice=0, z=s.z)
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t) or t <= 0:
        raise OutOfRangeError(f"thickness must be a positive number ({stack.units}), got {t!r}")
    half = 0.5 * float(t) * (0.5 if options["end_caps"] == "smooth" else 1.0)
    par = s.contour_tree()
    both = [Slice(z=s.z + d, contours=s.contours, origin=s.origin, _parents=tuple(par)) for d in (-half, half)]
    slab = ContourStack(both, units=stack.units, source=stack.source)
    raw = _core.candidate_from_components(par, par, [([j], [j]) for j in range(len(par))])
    from dataclasses import replace

    r = reconstruct(slab, [_wrap(None, raw[2:])], **options)
    return replace(r, choices=(), singular_points=())  # the input stack has no interspace


def _apart(v: np.ndarray, f: np.ndarray, n_fixed: int) -> np.ndarray:
    """Move built vertices (ids from ``n_fixed`` on) that share a float32 position with another
    vertex a little toward the centroid of their neighbours, so that a file reader that
    merges vertices by position sees the same mesh (input points never move)."""
    from .check import coincident_vertices

    groups = coincident_vertices(v)
    if not groups:
        return v
    v = v.copy()
    for _ in range(4):
        nbr: dict = {}
        todo = {int(i) for g in groups for i in g[1:] if i >= n_fixed}
        if not todo:
            break
        mask = np.isin(f, list(todo)).any(axis=1)
        for a, b_, c in f[mask].tolist():
            for x, y, z in ((a, b_, c), (b_, c, a), (c, a, b_)):
                if x in todo:
                    nbr.setdefault(x, set()).update((y, z))
        for x in todo:
            ns = list(nbr.get(x, ()))
            if not ns:
                continue
            d = v[ns].mean(axis=0) - v[x]
            v[x] = v[x] + 0.01 * d
        groups = coincident_vertices(v)
        if not groups:
            break
    return v
