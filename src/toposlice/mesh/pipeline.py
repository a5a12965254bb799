"""The surface pipeline, stage by stage, and its incremental rebuild.

Stages, in this order (the first and the last are run by
:func:`toposlice.mesh.reconstruct.reconstruct`, the others are functions of this module):

1. Choose the topology: the candidate of every interspace (automatic, constrained, or
   given), with the warnings the user should see.
2. :func:`lay_out`: the input contours' points become the first vertices; each contour's
   loop of vertex ids in material orientation (holes reversed); the depths.
3. :func:`build_interspace`: the parts of one interspace (:mod:`toposlice.mesh.parts`), then
   their repair and untangling (:mod:`toposlice.mesh.repair`), in a :class:`Block` of its
   own. Faces of one interspace lie between its two planes, so blocks meet only along the
   input contours and each is repaired on its own.
4. :func:`build_end`: the end caps (domes or flat caps) below the first slice and above the
   last, one block each.
5. :func:`assemble` the blocks (input points, then each block's built vertices in order)
   and verify the mesh against the chosen Reeb graph.
6. Smoothing (:func:`smooth_blocks`, interpolating): each block refined on its own, with the
   vertical tangents of the input points summed over the blocks.
7. The last touches: vertices a file reader would merge are moved apart, the mesh report (on
   what a file reader sees) and the crossings (:func:`final_crossings`).

Block ``i`` depends on the candidates of interspaces ``i - 1``, ``i`` and ``i + 1`` (the morph
bends as the neighbouring slices go); its smoothing on blocks ``i - 1 .. i + 1`` (the
tangents). :class:`State` keeps every block with what it was built from, so that a rebuild
after a change of choices (``Reconstruction.rechoose``) builds only the blocks whose inputs
changed; the result equals a full build with the same choices, vertex for vertex.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _core
from .check import used_ids
from .frames import component_frames, e0_height, openings
from .parts import (
    _Builder,
    _Loop,
    Way,
    _band_ways,
    _bridged,
    _cone,
    _end_dome,
    _flat_cap,
    _morph,
    _neighbours,
    _tile_bands,
    _vanish,
    neighbour_ids,
)
from ..parallel import in_parallel
from .repair import _apart, contour_edges, repair_parts, untangle

__all__ = ["Layout", "Block", "State", "lay_out", "build_interspace", "build_end", "build_blocks", "assemble",
           "smooth_block", "smooth_blocks", "block_tangent_sums", "final_crossings", "block_slabs",
           "local_crossings"]


@dataclass(frozen=True)
class Layout:
    """The input contours as the first vertices of the mesh.

    Attributes
    ----------
    points : (N, 3) float64
        Every contour's points, slice by slice, contour by contour (ids ``0 .. N-1``).
    loops : list of list of list of int
        Per slice, per contour: its vertex ids in material orientation (holes reversed).
    depths : list of list of int
        Per slice, the nesting depth of each contour (1: outermost).
    protected : (E, 2) int64
        The contours' edges (no flip or move may change them).
    """

    points: np.ndarray
    loops: list
    depths: list
    protected: np.ndarray

    @property
    def n(self) -> int:
        return len(self.points)


def lay_out(stack) -> Layout:
    """Stage 2: the input contours' points and loops."""
    loops, depths = [], []
    points = np.empty((sum(len(c) for s in stack.slices for c in s.contours), 3))
    n = 0
    for s in stack.slices:
        d = s.depths()
        depths.append(d)
        row = []
        for c, dep in zip(s.contours, d):
            ids = list(range(n, n + len(c)))
            points[n:n + len(c), :2] = c
            points[n:n + len(c), 2] = s.z
            n += len(c)
            row.append(_Loop(ids if dep % 2 == 1 else ids[::-1]))
        loops.append(row)
    return Layout(points=points, loops=loops, depths=depths, protected=contour_edges(loops))


@dataclass
class Block:
    """The faces of one interspace (or one end) of the surface.

    ``verts`` are the block's own vertices; face ids below ``Layout.n`` are input points, ids
    from ``Layout.n`` on are ``verts`` (``Layout.n + k`` is ``verts[k]``). ``pairs``: crossing
    face pairs left inside the block (its own face indices). ``key``: what it was built from.
    """

    key: tuple
    verts: np.ndarray
    faces: np.ndarray
    pairs: list = field(default_factory=list)
    #: pairs of input points its bridges join (frozensets); two blocks must not share one
    bridged: frozenset = frozenset()
    _fixed: np.ndarray | None = field(default=None, repr=False)
    _compact: tuple | None = field(default=None, repr=False, compare=False)

    def fixed_ids(self, n: int) -> np.ndarray:
        """The input points (ids below ``n``) the block's faces use, ascending."""
        if self._fixed is None:
            self._fixed = np.unique(self.faces[self.faces < n]) if len(self.faces) else np.zeros(0, np.int64)
        return self._fixed


#: At most this many crossing pairs are listed per check of a block.
CROSSING_LIMIT = 100000


def local_crossings(v: np.ndarray, f: np.ndarray, active=None, limit: int = CROSSING_LIMIT) -> list:
    """Crossing face pairs of ``f`` as a file holds them (see
    :func:`toposlice.mesh.check.written_crossings`), as ints."""
    from .check import written_crossings

    if len(f) == 0:
        return []
    return [(int(a), int(c)) for a, c in written_crossings(v, f, limit=limit, active=active)]


def _finish(b: _Builder, lay: Layout, key) -> Block:
    """Repair and untangle a block's parts, drop the vertices of rebuilt parts."""
    from .check import written_degenerate

    f = b.faces.view()
    pairs, flat = [], []
    if len(f):  # built vertices a file reader would merge move apart first, so the repair sees that
        # (the checks on the vertices the faces use, the same faces; in one core call where no
        # two of them share a float32 position, as in most blocks)
        ids, fc, vc, coincident, pairs, flat = _core.block_checks(b.verts.base, b.verts.own.view(), f, CROSSING_LIMIT)
        n_fixed = int(np.searchsorted(ids, lay.n))
        if coincident:
            vc = _apart(vc, fc, n_fixed)
            pairs = local_crossings(vc, fc)
            # a face that a file makes degenerate is rebuilt like a crossing one: a pair with itself
            flat = written_degenerate(vc, fc)
        else:
            pairs = [(int(a), int(c)) for a, c in pairs]
        if not pairs and not len(flat):
            # nothing to repair (most blocks): the block is the used vertices, renumbered (the
            # input points keep their ids, the block's own follow in order)
            faces = np.where(fc < n_fixed, ids[fc], lay.n + fc - n_fixed)
            return Block(key=key, verts=vc[n_fixed:], faces=faces, pairs=[], bridged=frozenset(b.bridged))
        pairs += [(int(x), int(x)) for x in flat]
    v, f = b.verts.view(), f.copy()
    if len(f):
        v[ids] = vc
    changed = False
    if pairs and b.parts:
        v, f, pairs = repair_parts(b, pairs)
        changed = True
    pairs = [(x, y) for x, y in pairs if x != y]  # the crossings left (degenerate faces: the report)
    if pairs:
        v, f, pairs = untangle(v, f, pairs, lay.n, lay.protected)
        changed = True
    if changed:
        flat = written_degenerate(v, f)
    if len(flat):  # what the repair left: a built corner in line with the other two moves off the line
        v, moved = _off_the_line(v, f, flat, lay.n)
        if moved:
            pairs = local_crossings(v, f)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    used[:lay.n] = True
    remap = np.cumsum(used) - 1
    return Block(key=key, verts=v[lay.n:][used[lay.n:]], faces=remap[f], pairs=[(int(a), int(c)) for a, c in pairs],
                 bridged=frozenset(b.bridged))


#: How far a built vertex in line with the other two corners of its face moves off the line,
#: in units of that face's longest edge (enough to survive float32 rounding, far below the
#: surface's accuracy).
OFF_THE_LINE = 1e-3


def _off_the_line(v, f, flat, n_fixed):
    """Move, for each zero-area face in ``flat``, a built corner (id >= ``n_fixed``) off the
    line of the other two, toward the mean of its neighbours across the line; returns the
    vertices and whether any moved (faces whose corners are all input points stay)."""
    v = v.copy()
    moved = False
    for x in flat:
        ids = f[int(x)]
        free = [k for k in range(3) if ids[k] >= n_fixed]
        if not free:
            continue
        k = free[0]
        p, a, b = v[ids[k]], v[ids[(k + 1) % 3]], v[ids[(k + 2) % 3]]
        ab = b - a
        L = float(np.linalg.norm(ab))
        if L == 0.0:
            continue
        u = ab / L
        ring = np.unique(f[np.any(f == ids[k], axis=1)])
        ring = ring[ring != ids[k]]
        d = v[ring].mean(axis=0) - p if len(ring) else np.zeros(3)
        d = d - np.dot(d, u) * u
        if np.linalg.norm(d) < 1e-12 * L:
            d = np.cross(u, [0.0, 0.0, 1.0])
            if np.linalg.norm(d) < 1e-12:
                d = np.cross(u, [1.0, 0.0, 0.0])
        v[ids[k]] = p + OFF_THE_LINE * L * d / np.linalg.norm(d)
        moved = True
    return v, moved


def candidate_key(c) -> tuple:
    """What a block takes from a candidate (two candidates with one key build alike)."""
    return (c.components, c.lower_e0, c.upper_e0, tuple((p.kind, p.side, p.joined) for p in c.singular_points))


def _interspace_key(choices, i: int, joins: str, avoid=frozenset()) -> tuple:
    """What block ``i`` is built from: its candidate and, for the morph of each component with
    joins, the contours it continues into on the slices below and above
    (:func:`toposlice.mesh.parts.neighbour_ids`)."""
    cand = choices[i]
    bends = ()
    if joins == "morph":
        n_slices = len(choices) + 1
        bends = tuple(tuple(map(tuple, neighbour_ids(choices, i, lower, upper, n_slices)))
                      for lower, upper in cand.components if len(lower) > 1 or len(upper) > 1)
    return ("interspace", i, joins, candidate_key(cand), bends, avoid)


def build_interspace(stack, lay: Layout, choices, i: int, joins: str, avoid=frozenset()) -> Block:
    """Stage 3: the parts of interspace ``i`` for its candidate (SPEC §7), repaired; its
    bridges do not take the pairs of input points in ``avoid`` (those of the block below)."""
    it, cand = stack.interspace(i), choices[i]
    loops, depths = lay.loops, lay.depths
    b = _Builder(lay.points)
    h, zl, zu = it.spacing, it.lower.z, it.upper.z
    loop_of = {"lower": loops[i], "upper": loops[i + 1]}
    band_jobs: list = []  # the minimal-area bands, tiled together
    for fr in component_frames(it, cand, loops, depths):
        lower, upper = list(fr.lower.members), list(fr.upper.members)
        lo_loops, up_loops = list(fr.lower.loops), list(fr.upper.loops)
        if not fr.is_band and joins == "morph":
            # the morph bent as the neighbouring slices go (cubic), else straight: it often has
            # the asked topology already (a hole near the outer contour opens by itself); else
            # the e1_pc joins are opened by corridors
            nb = _neighbours(stack, choices, i, lower, upper)
            if nb is not None and _morph(b, lo_loops, up_loops, zl, zu, void=fr.void, neighbours=nb):
                continue
            if _morph(b, lo_loops, up_loops, zl, zu, void=fr.void):
                continue
            corridors = openings(it, fr)
            if corridors and _morph(b, lo_loops, up_loops, zl, zu, void=fr.void, openings=corridors):
                continue
            # branches far apart: each contour moves toward its share of the other side
            if _morph(b, lo_loops, up_loops, zl, zu, void=fr.void, align="parts"):
                continue
        if not fr.is_band:
            _bridged(b, fr, (it.lower.contours, it.upper.contours), "free" if joins == "morph" else "closest",
                     avoid=avoid)
            continue
        lo, up = lo_loops[0], up_loops[0]
        ways = _band_ways(b, lo, up, ("sheared",))
        if joins == "morph":
            ways.append(Way("morph aligned", lambda lo=lo, up=up, zl=zl, zu=zu, void=fr.void:
                            _morph(b, [lo], [up], zl, zu, void=void, align=True)))
        band_jobs.append((lo, up, b.xyz(lo), b.xyz(up), ways))
    for side, e0, z0, sgn, dep in (("lower", cand.lower_e0, zl, 1.0, depths[i]),
                                    ("upper", cand.upper_e0, zu, -1.0, depths[i + 1])):
        if not e0:
            continue
        top = min(dep[j] for j in e0)
        for j in e0:
            _vanish(b, loop_of[side][j], z0, e0_height(z0, sgn, h, dep[j] - top), sgn > 0, dep[j] % 2 == 0,
                    joins == "morph")
    _tile_bands(b, band_jobs)
    return _finish(b, lay, _interspace_key(choices, i, joins, avoid))


def build_end(stack, lay: Layout, top: bool, end_caps: str, joins: str) -> Block:
    """Stage 4: the cap below the first slice (``top=False``) or above the last."""
    key = ("end", top, end_caps, joins)
    b = _Builder(lay.points)
    its = stack.interspaces
    idx = len(stack.slices) - 1 if top else 0
    s, sgn = stack.slices[idx], (1.0 if top else -1.0)
    if end_caps == "flat":
        _flat_cap(b, s, lay.loops[idx], lay.depths[idx], top=top)
    elif end_caps == "smooth":
        hh = 0.5 * ((its[-1] if top else its[0]).spacing if its else 1.0)
        if joins == "morph":  # a dome over each material region (flat where the dome fails)
            for region in s.regions():
                _end_dome(b, s, region, lay.loops[idx], lay.depths[idx], sgn, hh)
        else:  # SPEC §7 contour by contour: a cone over each
            for j, dep in enumerate(lay.depths[idx]):
                _cone(b, lay.loops[idx][j], s.z + sgn * hh / dep, upward=top)
    return _finish(b, lay, key)


def assemble(lay: Layout, blocks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 5: ``(vertices, faces, face offsets)``: the input points, then each block's own
    vertices in order; ``offsets[k]`` is the first face of block ``k`` (and the last entry
    the number of faces)."""
    verts = [lay.points]
    faces = []
    nv = lay.n
    for blk in blocks:
        f = blk.faces.copy()
        f[f >= lay.n] += nv - lay.n
        faces.append(f)
        verts.append(blk.verts)
        nv += len(blk.verts)
    offsets = np.cumsum([0] + [len(f) for f in faces])
    v = np.vstack(verts) if verts else np.zeros((0, 3))
    f = np.vstack(faces) if faces else np.zeros((0, 3), np.int64)
    return v, np.ascontiguousarray(f, dtype=np.int64), offsets


def compact(lay: Layout, blk: Block):
    """The vertices a block uses, input points first: ``(ids, n_fixed, vertices, faces)``
    with ``ids`` their ids in the block's numbering (ascending), ``n_fixed`` how many are
    input points, and the faces in the compact numbering."""
    if blk._compact is not None and blk._compact[0] is lay:  # (the tangents and the smoothing both ask)
        return blk._compact[1]
    ids, f = used_ids(blk.faces, lay.n + len(blk.verts))
    n_fixed = int(np.searchsorted(ids, lay.n))
    v = np.empty((len(ids), 3))
    v[:n_fixed] = lay.points[ids[:n_fixed]]
    v[n_fixed:] = blk.verts[ids[n_fixed:] - lay.n]
    out = (ids, n_fixed, v, f)
    blk._compact = (lay, out)
    return out


def block_tangent_sums(lay: Layout, blk: Block):
    """:func:`toposlice.mesh.smoothing.tangent_sums` of a block, by input point id."""
    from .smoothing import tangent_sums

    ids, n_fixed, v, f = compact(lay, blk)
    if len(f) == 0:
        return tangent_sums(np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0)
    local, *sums = tangent_sums(v, f, n_fixed)
    return (ids[local], *sums)


def smooth_block(lay: Layout, blk: Block, T: np.ndarray) -> Block:
    """Stage 6: a block refined through Hermite midpoints of its band edges (interpolating
    smoothing, :mod:`toposlice.mesh.smoothing`) with the input points' tangents ``T``, on
    the vertices the block uses only."""
    from .smoothing import _hermite_bands

    if len(blk.faces) == 0:
        return blk
    ids, n_fixed, v, f = compact(lay, blk)
    fixed = np.zeros(len(v), dtype=bool)
    fixed[:n_fixed] = True
    sv, sf, pairs = _hermite_bands(v, f, fixed, base_pairs=blk.pairs, T=T[ids[:n_fixed]])
    pairs = blk.pairs if pairs is None else [(int(a), int(c)) for a, c in pairs]
    own = sv[n_fixed:].copy()  # the block's own vertices (in their order), then the midpoints kept
    back = np.concatenate([ids[:n_fixed], lay.n + np.arange(len(own))])
    return Block(key=blk.key, verts=own, faces=back[sf], pairs=pairs)


def smooth_blocks(lay: Layout, blocks: list, rebuilt: list, old: "State | None"):
    """Stage 6 for every block: ``(smoothed blocks, tangent sums, tangents)``. A block's sums
    are reused when the block is; its smoothing when, besides, the tangents of the input
    points it uses are unchanged."""
    from .smoothing import tangents

    reuse = old is not None and old.sums is not None
    sums = [old.sums[k] if reuse and not rebuilt[k] else None for k in range(len(blocks))]
    todo = [k for k, x in enumerate(sums) if x is None]
    for k, x in zip(todo, in_parallel([lambda blk=blocks[k]: block_tangent_sums(lay, blk) for k in todo])):
        sums[k] = x
    T = tangents(lay.points, lay.n, sums)
    smoothed = [old.smoothed[k] if reuse and not rebuilt[k] and np.array_equal(T[blk.fixed_ids(lay.n)],
                                                                              old.T[blk.fixed_ids(lay.n)])
                else None for k, blk in enumerate(blocks)]
    todo = [k for k, sb in enumerate(smoothed) if sb is None]
    for k, sb in zip(todo, in_parallel([lambda blk=blocks[k]: smooth_block(lay, blk, T) for k in todo])):
        smoothed[k] = sb
    return smoothed, sums, T


@dataclass
class State:
    """Everything a rebuild reuses: the layout, the blocks (interspaces in order, then the
    bottom and top ends) unsmoothed and smoothed, their tangent sums and the tangents."""

    options: dict
    layout: Layout
    blocks: list
    sums: list | None
    smoothed: list | None
    T: np.ndarray | None = None
    places: dict = field(default_factory=dict)


def build_blocks(stack, lay: Layout, choices, options: dict, old: State | None = None, progress=None):
    """Stages 3 and 4 for every block, reusing the blocks of ``old`` built from the same
    inputs; the others are built on every core (they share nothing but the read-only layout,
    and the core releases the interpreter). Returns the blocks and which were rebuilt."""
    n_its = len(stack.interspaces)
    joins, end_caps = options["joins"], options["end_caps"]
    blocks: list = [None] * (n_its + 2)
    jobs = []
    for i in range(n_its):
        key = _interspace_key(choices, i, joins)
        if old is not None and old.blocks[i].key == key:
            blocks[i] = old.blocks[i]
        else:
            jobs.append((i, lambda i=i: build_interspace(stack, lay, choices, i, joins)))
    for k, top in enumerate((False, True)):
        key = ("end", top, end_caps, joins)
        if old is not None and old.blocks[n_its + k].key == key:
            blocks[n_its + k] = old.blocks[n_its + k]
        elif end_caps == "none":
            blocks[n_its + k] = Block(key=key, verts=np.zeros((0, 3)), faces=np.zeros((0, 3), np.int64))
        else:
            jobs.append((n_its + k, lambda top=top: build_end(stack, lay, top, end_caps, joins)))
    rebuilt = [b is None for b in blocks]

    def done(n):
        if progress is not None:
            progress(n, len(jobs) + 2, "interspaces")

    for (k, _), blk in zip(jobs, in_parallel([job for _, job in jobs], done=done)):
        blocks[k] = blk
    # two blocks that bridge the same pair of input points on their common slice would both
    # hold the edge between them: the upper block is built again without those pairs
    for i in range(1, n_its):
        avoid = blocks[i - 1].bridged
        if not blocks[i].bridged & avoid:
            continue
        key = _interspace_key(choices, i, joins, avoid)
        if old is not None and old.blocks[i].key == key:
            blocks[i] = old.blocks[i]
        else:
            blocks[i] = build_interspace(stack, lay, choices, i, joins, avoid)
            rebuilt[i] = True
    return blocks, rebuilt


def block_slabs(stack, n_blocks: int) -> list:
    """The z range each block's faces must keep to: interspace ``i`` between its planes, the
    bottom end below the first plane, the top end above the last."""
    z = stack.z
    out = [(float(z[i]), float(z[i + 1])) for i in range(len(z) - 1)]
    out += [(-np.inf, float(z[0])), (float(z[-1]), np.inf)]
    return out[:n_blocks]


def final_crossings(v, f, offsets, blocks, slabs, touched) -> list:
    """The crossing face pairs of the final mesh as a file reader sees it (float32
    coordinates), from the blocks' own.

    Faces of different blocks lie on the two sides of a plane (each block keeps to its slab,
    ``slabs``) and meet only along the input contours, which is contact, not a crossing; so the
    pairs are each block's own, plus those of the faces the last touch moved (``touched``) and
    of any block whose vertices left its slab, found in the whole mesh."""
    out = set()
    check = touched.copy()
    for k, blk in enumerate(blocks):
        off = int(offsets[k])
        out.update((a + off, c + off) for a, c in blk.pairs)
        if len(blk.verts) and k < len(slabs):
            lo, hi = slabs[k]
            z = blk.verts[:, 2]
            if z.min() < lo or z.max() > hi:
                check[off:int(offsets[k + 1])] = True
    if check.any():
        out.update(local_crossings(v, f, active=check))
    return sorted(out)
