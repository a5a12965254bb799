"""Junctions and domes by an implicit morph, stitched to the input contours.

Where a component of an interspace is not a plain one-to-one band (its contours join, or a
contour vanishes, or an end slice is closed), its surface between the slices is the zero set of
a morph of signed distances, restricted to that component's contours only (so the chosen
topology decides what connects, not the geometry):

- a junction (lower block ``A``, upper block ``B``): ``φ(x, y, t) = (1 - t) d_A(x, y) + t d_B(x, y)``,
  ``t = (z - z_lower) / h``, where ``d_A`` is the signed distance to the region of ``A`` (its
  outer contours minus its holes, positive inside); given the contours the component
  continues into on the neighbouring slices, a cubic Hermite blend with Catmull–Rom slopes
  instead (``neighbours``), tried first by the reconstruction; the variants it falls back to
  are ``e1_pc`` joins opened by corridors at their SPEC §7 heights (``openings``) and each
  contour moving toward its share of the other side (``align="parts"``, branches far apart);
- a dome over a contour (or a region) ``A`` that closes within height ``H``:
  ``φ = d_A - r t²`` with ``r = max d_A`` (the inradius), so that the dome rises steeply at the rim
  and closes at ``t = 1`` over the region's deepest point.

The zero set is extracted by marching cubes (the core's; a diagonal face resolved by the
asymptotic decider, so that the surface is a closed 2-manifold inside the grid; marching
tetrahedra where that fails) between the levels
``t = (k + 1/2) / K`` and two levels close to the slices, ``t = 0.2 / K`` and
``1 - 0.2 / K``; its boundary loops at the first and last level are then tiled to the
input contours by the minimal-area band, so the surface still passes through every input
point. The part is used only when it has the topology the candidate asks for (one boundary
loop per contour, each matched to its own contour, Euler characteristic ``2 - loops``, one
piece); otherwise the caller falls back to the bridged bands (SPEC §7).
"""

from __future__ import annotations

import threading

import numpy as np

from .. import _core
from ..geometry.predicates import (
    TOLERANCES,
    _pack,
    inside_region,
    mean_width,
    nearest_on_polygon,
    signed_area,
)


__all__ = ["morph_part"]

def marching_cubes(phi: np.ndarray, xs, ys, zs):
    """Zero set of ``phi (nx, ny, nz)`` (positive inside), sampled at ``(xs[i], ys[j], zs[k])``,
    as ``(vertices (V, 3), faces (F, 3))``, faces oriented from positive to negative
    (outward): marching cubes, a diagonal face resolved by the asymptotic decider (Rust core,
    ``marching.rs``)."""
    phi = np.ascontiguousarray(phi, dtype=np.float64)
    return _core.marching_cubes(phi, [float(x) for x in xs], [float(y) for y in ys], [float(z) for z in zs],
                                TOLERANCES.field_zero_rel)


def marching_tetrahedra(phi: np.ndarray, xs, ys, zs):
    """As :func:`marching_cubes`, by marching tetrahedra: six tetrahedra a cube, the same split
    in every cube (Rust core, ``marching.rs``; ``tests/oracle.py`` holds the numpy reference it
    equals); about twice the triangles."""
    phi = np.ascontiguousarray(phi, dtype=np.float64)
    return _core.marching_tetrahedra(phi, [float(x) for x in xs], [float(y) for y in ys], [float(z) for z in zs],
                                     TOLERANCES.field_zero_rel)


#: The morph's grid: nodes across the contours' extent (finer where the contours' edges are
#: longer), levels between two slices at most, and nodes at most (the defaults of
#: :func:`morph_part`).
RESOLUTION, MAX_LEVELS, MAX_NODES = 64, 10, 2_000_000

#: The level extractions, by name, in the order ``extractor="auto"`` tries them (both in the
#: core: the mesh does not depend on what else is installed).
EXTRACTORS = {"cubes": marching_cubes, "tetrahedra": marching_tetrahedra}


#: How many signed distance fields each thread keeps (the ways of building one part, tried in
#: turn, morph the same contours on the same grid).
FIELDS_KEPT = 8
_FIELDS = threading.local()


def _field(cs, xs, ys, shift=(0.0, 0.0)) -> np.ndarray:
    """The signed distance to the region of contours ``cs`` on the grid ``xs`` × ``ys`` moved by
    ``-shift`` (Rust core), the same array again for the same contours, grid and shift (the
    last :data:`FIELDS_KEPT` of this thread; read only)."""
    key = (xs.tobytes(), ys.tobytes(), float(shift[0]), float(shift[1]),
           tuple((c.shape, np.ascontiguousarray(c, dtype=np.float64).tobytes()) for c in cs))
    kept = getattr(_FIELDS, "kept", None)
    if kept is None:
        kept = _FIELDS.kept = {}
    got = kept.pop(key, None)
    if got is None:
        p, o = _pack(cs)
        got = _core.signed_distance_grid(p, o, (xs - shift[0]).tolist(), (ys - shift[1]).tolist())
        got.flags.writeable = False
        while len(kept) >= FIELDS_KEPT:
            kept.pop(next(iter(kept)))
    kept[key] = got  # (the most recent last)
    return got


def morph_part(lower: list, upper: list | None, z0: float, z1: float, *, dome: bool = False, align: bool = False,
               openings=(), neighbours=None, extractor: str = "auto",
               resolution: int = RESOLUTION, max_levels: int = MAX_LEVELS, max_nodes: int = MAX_NODES):
    """Surface of one non-trivial component between heights ``z0`` and ``z1``.

    Parameters
    ----------
    lower : list of (n, 2) float64
        The component's contours on the slice at ``z0`` (for a dome: the contours it closes).
    upper : list of (n, 2) float64 or None
        The component's contours on the slice at ``z1`` (None for a dome).
    dome : bool
        Close ``lower`` within ``[z0, z1]`` (``z1`` may be below ``z0``).
    neighbours : (before, h_before, after, h_after), optional
        The contours that this component continues into on the slice below ``z0`` (``h_before``
        below it) and above ``z1``; then the morph is a cubic Hermite blend of the signed
        distances, ``φ = h00 d_A + h10 m_A + h01 d_B + h11 m_B``, with Catmull–Rom slopes
        ``m`` from the neighbouring slices (a side without neighbours gets the chord's slope),
        so that the surface bends between the slices as the stack does; a slope differs from
        the chord's (``d_B - d_A``) by at most the spacing, node by node.
    extractor : {"auto", "cubes", "tetrahedra"}
        How the zero set is extracted (:data:`EXTRACTORS`): ``"auto"`` tries marching cubes,
        then marching tetrahedra where the cubes' surface has not the asked topology.
    align : bool or "parts"
        Move the two sides' regions toward each other as ``t`` grows (their area centroids
        meet), ``φ = (1 - t) d_A(x - t δ) + t d_B(x + (1 - t) δ)``: a tube between two contours
        that are shifted against each other. ``"parts"``: each contour moves on its own, toward
        the deepest point of the part of the other side's region nearest to it (a join of
        branches that lie far apart; contours of one side must not be nested).
    openings : sequence of (side, child, parent, t, void)
        ``e1_pc`` joins: the contour ``child`` of ``side`` (``"lower"`` or ``"upper"``, an index
        into that list) joins its ``parent`` at height ``t`` (0 at ``z0``, 1 at ``z1``); ``void``:
        the child is a hole (a void corridor opens it through the parent's material), else an
        island (a material corridor joins it across the hole). See :func:`_corridor_levels`.

    Returns
    -------
    None when the morph does not have the asked topology, else
    ``(vertices (V, 3), faces (F, 3), lower_loops, upper_loops)``: the loops are vertex index
    lists (in the faces' edge direction), ``lower_loops[k]`` next to ``lower[k]``.

    Raises
    ------
    OutOfRangeError
        An unknown ``extractor``, or a height that is not finite (equal heights give None).

    Notes
    -----
    Domes and the straight and Hermite morphs are built in one core call
    (``toposlice_core::morph``, the same arithmetic as the numpy reference in
    ``tests/oracle.py``, which it equals bit for bit); the variants that move the contours
    (``align``) or open corridors (``openings``) are built here, with the core's fields and
    extraction.
    """
    _check_extractor(extractor)
    if _in_core(dome, align, openings):
        return core_part(lower, upper, z0, z1, dome=dome, neighbours=neighbours, extractor=extractor,
                         resolution=resolution, max_levels=max_levels, max_nodes=max_nodes)
    return _moved_or_opened(lower, upper, z0, z1, align=align, openings=openings, neighbours=neighbours,
                            extractor=extractor, resolution=resolution, max_levels=max_levels, max_nodes=max_nodes)


def _check_extractor(extractor: str) -> None:
    """An :class:`OutOfRangeError` naming the allowed extractors for another one (before any
    work; the core checks it too)."""
    if extractor != "auto" and extractor not in EXTRACTORS:
        from ..errors import OutOfRangeError

        raise OutOfRangeError(f"unknown extractor {extractor!r}; allowed: "
                              f"{', '.join(map(repr, ('auto', *EXTRACTORS)))}")


def _in_core(dome: bool, align, openings) -> bool:
    """Whether the core builds the part in one call (a dome, the straight or the Hermite
    morph), else :func:`_moved_or_opened` (a dome ignores ``align`` and ``openings``)."""
    return bool(dome or not (align or openings))


def placed_part(lower: list, upper: list, z0: float, z1: float, *, dome: bool = False, void: bool = False,
                align=False, openings=(), neighbours=None, extractor: str = "auto"):
    """:func:`morph_part` ready to stitch: its faces turned over where its outside is the
    material (``void``), and the loops traced next to the contours moved onto them (seen from
    above; the stitches are then upright ribbons, which cannot fold over; see
    :func:`onto_contours`). ``upper`` is ignored for a dome. None as :func:`morph_part`."""
    if _in_core(dome, align, openings):  # one core call
        return core_part(lower, None if dome else upper, z0, z1, dome=dome, neighbours=neighbours,
                         extractor=extractor, void=void, onto=True)
    _check_extractor(extractor)
    return _moved_or_opened(lower, upper, z0, z1, align=align, openings=openings, neighbours=neighbours,
                            extractor=extractor, resolution=RESOLUTION, max_levels=MAX_LEVELS, max_nodes=MAX_NODES, void=void,
                            onto=True)


def onto_contours(v: np.ndarray, f: np.ndarray, loops) -> np.ndarray:
    """Move each loop's vertices (``(vertex ids, contour (n, 2))``) to their nearest contour
    points in x and y, except where that would turn a face of the part over (a loop vertex
    next to a nearly flat face at the slice): those vertices stay (the core's
    ``morph::onto_contours``; ``tests/oracle.py`` holds the numpy reference it equals)."""
    loops = [(list(map(int, lp)), np.ascontiguousarray(xy, dtype=np.float64)) for lp, xy in loops]
    return _core.onto_contours(np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64),
                               [lp for lp, _ in loops], [xy for _, xy in loops])


def _packed(cs) -> tuple:
    """Contours as the core takes them: points, offsets and signed areas (numpy's, as the
    reference computes them)."""
    if not cs:
        return np.zeros((0, 2)), [0], []
    cs = [np.asarray(c, dtype=np.float64) for c in cs]
    p, o = _pack(cs)
    return p, o, [signed_area(c) for c in cs]


def core_part(lower: list, upper: list | None, z0: float, z1: float, *, dome: bool = False, neighbours=None,
              extractor: str = "auto", resolution: int = RESOLUTION, max_levels: int = MAX_LEVELS, max_nodes: int = MAX_NODES,
              void: bool = False, onto: bool = False):
    """A dome, straight or Hermite morph part (see :func:`morph_part`) in one core call;
    ``void``: the faces turned over (the part bounds a hole); ``onto``: its loops moved onto
    their contours (:func:`onto_contours`)."""
    lp, lo, la = _packed(lower)
    up, uo, ua = _packed([] if dome else (upper or []))
    nb = None
    if neighbours is not None and not dome:
        before, h_before, after, h_after = neighbours
        nb = (*_packed(before)[:2], float(h_before), *_packed(after)[:2], float(h_after))
    blend = "dome" if dome else ("hermite" if nb is not None else "linear")
    return _core.morph_part(lp, lo, la, up, uo, ua, float(z0), float(z1), blend=blend, neighbours=nb, extractor=extractor,
                            resolution=int(resolution), max_levels=int(max_levels), max_nodes=int(max_nodes),
                            void=bool(void), onto=bool(onto))


def _moved_or_opened(lower: list, upper: list, z0: float, z1: float, *, align, openings, neighbours, extractor: str,
                     resolution: int, max_levels: int, max_nodes: int, void: bool = False, onto: bool = False):
    """:func:`morph_part` with ``align`` or ``openings``: the levels made here, the part
    extracted, checked and placed by the core (``_core.extract_part``, which equals the numpy
    reference in ``tests/oracle.py`` operation for operation; ``void`` and ``onto`` as
    :func:`core_part`)."""
    got = variant_levels(lower, upper, z0, z1, align=align, openings=openings, neighbours=neighbours,
                         resolution=resolution, max_levels=max_levels, max_nodes=max_nodes)
    if got is None:
        return None
    levels, ts, xs, ys, step, lower, upper = got
    lp, lo, la = _packed(lower)
    up, uo, ua = _packed(upper)
    return _core.extract_part(np.stack(levels, axis=2), [float(x) for x in xs], [float(y) for y in ys],
                              [float(t) for t in ts], off_node_delta(step, lower + upper), lp, lo, la, up, uo, ua,
                              float(z0), float(z1), extractor=extractor, void=bool(void), onto=bool(onto))


def off_node_delta(step: float, allc) -> float:
    """How near the zero set a node may lie before it is moved outside, so that no triangle
    degenerates (and folds) at a node: never more than a thin contour can spare."""
    return TOLERANCES.field_off_node * min(step, min(mean_width(c) for c in allc))


def variant_levels(lower: list, upper: list, z0: float, z1: float, *, align, openings, neighbours, resolution: int,
                   max_levels: int, max_nodes: int):
    """The levels of :func:`morph_part` with ``align`` or ``openings``: ``(levels, ts, xs, ys,
    step, lower, upper)`` (the contours as float64 arrays), or None where the grid or the
    variant cannot be made."""
    lower = [np.asarray(c, dtype=np.float64) for c in lower]
    upper = [np.asarray(c, dtype=np.float64) for c in upper]
    allc = lower + upper
    grid = numpy_grid(allc, resolution, max_nodes)
    if grid is None:
        return None
    xs, ys, step = grid

    def field(cs, shift=(0.0, 0.0)):
        return _field(cs, xs, ys, shift)

    dA, dB = field(lower), field(upper)
    H = abs(z1 - z0)
    ts = junction_levels(lower, upper, dA, dB, level_count(H, step, max_levels))
    if align == "parts":
        levels = _displaced_levels(lower, upper, ts, dA, dB, xs, ys, field)
        if levels is None:
            return None
    elif align:
        def cen(cs):
            w = np.array([signed_area(c) for c in cs])
            cc = np.array([c.mean(axis=0) for c in cs])
            return (w[:, None] * cc).sum(0) / w.sum() if abs(w.sum()) > 0 else cc.mean(0)

        delta = cen(upper) - cen(lower)
        levels = [(1 - t) * field(lower, t * delta) + t * field(upper, -(1 - t) * delta) for t in ts]
    elif neighbours is not None:
        levels = hermite_levels(ts, dA, dB, neighbours, H, field)
    else:
        levels = [(1 - t) * dA + t * dB for t in ts]
    if openings:
        levels = _corridor_levels(levels, ts, openings, lower, upper, dA, dB, xs, ys, step, field)
        if levels is None:
            return None
    return levels, ts, xs, ys, step, lower, upper


def numpy_grid(allc, resolution: int, max_nodes: int):
    """The morph's grid over the contours ``allc`` (see :func:`morph_part`): ``(xs, ys, step)``,
    or None for contours of no extent or a grid of more than ``max_nodes`` nodes (the numpy
    arithmetic that the core's ``morph::axes`` follows)."""
    pts = np.vstack(allc)
    lo, hi = pts.min(0), pts.max(0)
    extent = float((hi - lo).max())
    if not np.isfinite(extent) or extent <= 0:
        return None
    edges = np.concatenate([np.linalg.norm(np.diff(np.vstack([c, c[:1]]), axis=0), axis=1) for c in allc])
    step = max(extent / resolution, float(np.median(edges)))
    pad = 3 * step
    lo, hi = lo - pad, hi + pad
    axes = []
    for d in range(2):
        ax = [np.arange(lo[d], hi[d] + step, step)]
        # a contour too thin for the grid (mean width 2 area / perimeter) gets its own finer
        # lines across its box, three to its width (at most 48)
        for c in allc:
            width = mean_width(c)
            if width < 3 * step:
                c_lo, c_hi = c[:, d].min(), c[:, d].max()
                n_l = int(min(48, np.ceil((c_hi - c_lo) / max(width / 3, 1e-12 * extent)) + 1))
                ax.append(np.linspace(c_lo, c_hi, max(n_l, 5)))
        ax = np.unique(np.concatenate(ax))
        keep = np.concatenate([[True], np.diff(ax) > TOLERANCES.level_rel * extent])
        axes.append(ax[keep])
    xs, ys = axes
    if len(xs) * len(ys) > max_nodes:
        return None
    return xs, ys, step


def level_count(H: float, step: float, max_levels: int) -> int:
    """How many levels between two slices ``H`` apart on a grid of ``step``: one a step, from 3
    to ``max_levels``."""
    return int(np.clip(np.ceil(H / step), 3, max_levels))


def junction_levels(lower, upper, dA, dB, K: int) -> np.ndarray:
    """The heights ``t`` of a junction's ``K + 2`` levels: the first and the last close to the
    slices (thin stitching bands, and what the morph joins or splits happens between levels,
    not before the first), close enough that the smallest contour of each side keeps its shape
    there against the other side's field; the others at ``(k + 1/2) / K``."""
    def r_min(cs):
        return min(0.5 * np.sqrt(abs(signed_area(c)) / np.pi) for c in cs)

    mid = (np.arange(K) + 0.5) / K
    e_lo = min(0.2 / K, 0.25 * r_min(lower) / (r_min(lower) + float(np.abs(dB).max())))
    e_hi = min(0.2 / K, 0.25 * r_min(upper) / (r_min(upper) + float(np.abs(dA).max())))
    return np.concatenate([[e_lo], mid, [1 - e_hi]])


def hermite_levels(ts, dA, dB, neighbours, H: float, field) -> list:
    """The levels of the cubic Hermite blend (see ``neighbours`` of :func:`morph_part`): the
    slopes from the neighbouring slices' fields (``field(contours)``), each within ``H`` (the
    interspace's height) of the chord's."""
    before, h_before, after, h_after = neighbours
    chord = dB - dA  # per unit t
    mA = 0.5 * (chord + (dA - field(before)) * (H / h_before)) if before else chord
    mB = 0.5 * (chord + (field(after) - dB) * (H / h_after)) if after else chord
    # the bend limited: a slope differs from the chord's by at most one spacing, so the
    # surface leaves the straight morph by at most about a third of the spacing
    mA = chord + np.clip(mA - chord, -H, H)
    mB = chord + np.clip(mB - chord, -H, H)
    levels = []
    for t in ts:
        t2, t3 = t * t, t * t * t
        levels.append((2 * t3 - 3 * t2 + 1) * dA + (t3 - 2 * t2 + t) * mA + (3 * t2 - 2 * t3) * dB + (t3 - t2) * mB)
    return levels


def _displaced_levels(lower, upper, ts, dA, dB, xs, ys, field):
    """Levels of a morph in which every contour moves on its own toward its share of the other
    side (see ``align="parts"``); None where a side has nested contours."""
    def nested(cs):
        return any(bool(inside_region(c[:1], [o for j, o in enumerate(cs) if j != k])[0]) for k, c in enumerate(cs)) \
            if len(cs) > 1 else False

    if nested(lower) or nested(upper):
        return None
    X, Y = np.meshgrid(xs, ys, indexing="ij")

    def shifts(mine, other_field):
        """Per contour of ``mine``: the move from its centroid to the deepest of the other
        side's region nodes that lie nearest to it."""
        own = [field([c]) for c in mine]
        inside = other_field > 0
        if not inside.any():
            return None
        nearest = np.argmax(np.stack(own), axis=0)
        out = []
        for k, c in enumerate(mine):
            share = inside & (nearest == k)
            if not share.any():
                out.append(np.zeros(2))
                continue
            # the deepest node of the share: inside the other region even where the share is
            # a thin crescent whose centroid lies outside it
            k_best = np.argmax(np.where(share, other_field, -np.inf))
            target = np.array([X.ravel()[k_best], Y.ravel()[k_best]])
            out.append(target - c.mean(axis=0))
        return out

    d_lo, d_up = shifts(lower, dB), shifts(upper, dA)
    if d_lo is None or d_up is None:
        return None
    levels = []
    for t in ts:
        a = np.max(np.stack([field([c], t * d) for c, d in zip(lower, d_lo)]), axis=0)
        b = np.max(np.stack([field([c], -(1 - t) * d) for c, d in zip(upper, d_up)]), axis=0)
        levels.append((1 - t) * a + t * b)
    return levels


def _corridor_levels(levels, ts, openings, lower, upper, dA, dB, xs, ys, step, field):
    """Open each ``e1_pc`` join by a corridor (the intermediate contour of SPEC §7: a hole
    opened to its outer contour, or an island joined to its hole).

    Without it a morph closes a small hole inside the material (a pit, not a join). The
    corridor is a polyline from the node where the child first appears in the morph, through
    the closest points of child and parent, across the parent's boundary to where both sides
    are of the parent's outer kind (void outside an outer contour). On the levels between the
    join and the far slice it is cut into the field (``min(φ, d - w)`` for a void corridor,
    ``max(φ, w - d)`` for a material one, ``d`` the distance to the polyline, ``w`` one grid
    step): there the child is one contour with its parent. The join is at the first level at
    or beyond ``t`` (counted from the child's slice), or earlier when the child (which the
    plain morph shrinks away) would be gone by the next level: the corridor must open onto an
    existing child. The corridor stays open while the child exists, never on the levels next
    to the slices. None when the child does not last two levels.
    """
    out = [lv.copy() for lv in levels]
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    nodes = np.c_[X.ravel(), Y.ravel()]
    K = len(ts)
    for side, child, parent, t_join, void in openings:
        cs = lower if side == "lower" else upper
        cc, pc = cs[child], cs[parent]
        in_child = field([cc]).ravel() > 0
        if not in_child.any():
            return None
        sgn = -1.0 if void else 1.0  # the sign of the child's kind in φ (void negative)
        seq = list(range(K)) if side == "lower" else list(range(K - 1, -1, -1))  # from the child's slice
        run = 0  # levels (from the child's slice) at which the child exists in the plain morph
        while run < K and (sgn * out[seq[run]].ravel()[in_child] > 0).any():
            run += 1
        if run < 2:
            return None
        target = next((n for n, k in enumerate(seq) if (ts[k] >= t_join if side == "lower" else ts[k] <= t_join)), K - 1)
        join = max(0, min(target - 1, run - 2))  # the last level at which the child is closed
        open_at = [seq[n] for n in range(join + 1, min(run, K - 1))]
        if not open_at:
            return None
        # the child's deepest node where it is smallest: inside it at every open level
        cand = np.flatnonzero(in_child)
        birth = nodes[cand[np.argmax(sgn * out[seq[run - 1]].ravel()[cand])]]
        q, d = nearest_on_polygon(cc, pc)
        k_min = int(np.argmin(d))
        p_child, p_parent = cc[k_min], q[k_min]
        u = p_parent - p_child
        if np.linalg.norm(u) < 1e-12 * (1 + np.abs(p_child).max()):
            return None
        u = u / np.linalg.norm(u)
        # beyond the parent: walk until both sides are of the parent's outer kind
        walk = p_parent + np.outer(np.arange(1, 4 * (len(xs) + len(ys))) * 0.5 * step, u)
        inside = (walk[:, 0] >= xs[0]) & (walk[:, 0] <= xs[-1]) & (walk[:, 1] >= ys[0]) & (walk[:, 1] <= ys[-1])
        walk = walk[inside]
        if not len(walk):
            return None
        a = _bilinear(dA, xs, ys, walk)
        bb = _bilinear(dB, xs, ys, walk)
        outer = (sgn * a > 0) & (sgn * bb > 0)
        hit = np.flatnonzero(outer)
        end = walk[min(hit[0] + 4, len(walk) - 1)] if len(hit) else walk[-1]
        poly = np.array([birth, p_child, p_parent, end])
        dist = _polyline_distance(nodes, poly).reshape(X.shape)
        for k in open_at:
            out[k] = np.minimum(out[k], dist - step) if void else np.maximum(out[k], step - dist)
    return out


def _bilinear(g, xs, ys, pts):
    i = np.clip(np.searchsorted(xs, pts[:, 0]) - 1, 0, len(xs) - 2)
    j = np.clip(np.searchsorted(ys, pts[:, 1]) - 1, 0, len(ys) - 2)
    fx = (pts[:, 0] - xs[i]) / (xs[i + 1] - xs[i])
    fy = (pts[:, 1] - ys[j]) / (ys[j + 1] - ys[j])
    return ((1 - fx) * (1 - fy) * g[i, j] + fx * (1 - fy) * g[i + 1, j]
            + (1 - fx) * fy * g[i, j + 1] + fx * fy * g[i + 1, j + 1])


def _polyline_distance(pts, poly):
    best = np.full(len(pts), np.inf)
    for a, b in zip(poly[:-1], poly[1:]):
        ab = b - a
        L = float(ab @ ab)
        t = np.clip(((pts - a) @ ab) / L, 0, 1) if L > 0 else np.zeros(len(pts))
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
    return best
