"""A brute-force reference for the combinatorics, written independently of the Rust core.

Every E0 set closed under descendants, every set partition of the survivors, the joins of
SPEC §3 replayed literally (E1_SI and E1_PC on neighbouring contours of one block, in random
orders), and every bijection between reduced trees checked for being an isomorphism.
"""

from __future__ import annotations

import itertools
import random
from collections import Counter
from functools import lru_cache


def set_partitions(items):
    items = list(items)
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for part in set_partitions(rest):
        for k in range(len(part)):
            yield part[:k] + [[first] + part[k]] + part[k + 1:]
        yield [[first]] + part


def e0_sets(parents):
    n = len(parents)
    children = [[c for c in range(n) if parents[c] == j] for j in range(n)]
    for mask in range(1 << n):
        marked = {j for j in range(n) if mask >> j & 1}
        if all(all(c in marked for c in children[j]) for j in marked):
            yield frozenset(marked)


def replay(parents, block_of, rng=None):
    """Apply joins until no two neighbours share a block.

    Returns (valid, reduced) where reduced maps each remaining contour (frozenset of input
    contours) to its parent (frozenset, or None for the VHC).
    """
    nodes = {frozenset([j]): (None if parents[j] < 0 else frozenset([parents[j]]))
             for j in block_of}
    block = {frozenset([j]): b for j, b in block_of.items()}
    while True:
        avail = []
        keys = sorted(nodes, key=min)
        for u, v in itertools.combinations(keys, 2):
            if block[u] != block[v]:
                continue
            if nodes[u] == nodes[v]:
                avail.append(("si", u, v))
            elif nodes[v] == u:
                avail.append(("pc", u, v))  # u parent, v child
            elif nodes[u] == v:
                avail.append(("pc", v, u))
        if not avail:
            break
        kind, a, b = avail[0] if rng is None else rng.choice(avail)
        joined = a | b
        if kind == "si":
            parent = nodes[a]
            new_parent_of_children = joined
        else:  # a is the parent, b the child: b's children move to a's parent
            parent = nodes[a]
        merged_block = block[a]
        a_children = [k for k, p in nodes.items() if p == a and k != b]
        b_children = [k for k, p in nodes.items() if p == b]
        del nodes[a], nodes[b]
        del block[a], block[b]
        nodes[joined] = parent
        block[joined] = merged_block
        for k in a_children:
            nodes[k] = joined
        for k in b_children:
            nodes[k] = joined if kind == "si" else parent
        # any other node pointing at a or b (none besides the above) would be stale
    valid = len(set(block.values())) == len(block)
    return valid, dict(nodes)


def transforms(parents, rng=None):
    """All valid transforms: list of (e0 frozenset, blocks tuple (sorted), reduced parent tuple)."""
    n = len(parents)
    out = []
    for e0 in e0_sets(parents):
        surv = [j for j in range(n) if j not in e0]
        for part in set_partitions(surv):
            block_of = {j: k for k, blk in enumerate(part) for j in blk}
            valid, reduced = replay(parents, block_of)
            if rng is not None:
                v2, r2 = replay(parents, block_of, rng)
                assert (v2, r2) == (valid, reduced), "join order changed the outcome"
            if not valid:
                continue
            blocks = sorted(reduced, key=min)
            index = {b: i for i, b in enumerate(blocks)}
            tree = tuple(-1 if reduced[b] is None else index[reduced[b]] for b in blocks)
            out.append((e0, tuple(tuple(sorted(b)) for b in blocks), tree))
    return out


@lru_cache(maxsize=None)
def isomorphic_bijections(a: tuple, b: tuple) -> tuple:
    """All bijections p (a tuple: block i of a -> p[i] of b) that are rooted-tree isomorphisms."""
    if len(a) != len(b):
        return ()
    good = []
    for p in itertools.permutations(range(len(a))):
        if all((a[i] < 0 and b[p[i]] < 0) or (a[i] >= 0 and b[p[i]] == p[a[i]]) for i in range(len(a))):
            good.append(p)
    return tuple(good)


def census(lower, upper, seed=0):
    """{s: count} by brute force, and the per-side transforms."""
    rng = random.Random(seed)
    lt, ut = transforms(lower, rng), transforms(upper, rng)
    m, n = len(lower), len(upper)
    lc = Counter((len(t[2]), t[2]) for t in lt)
    uc = Counter((len(t[2]), t[2]) for t in ut)
    out = Counter()
    for (c, a), ka in lc.items():
        for (d, b), kb in uc.items():
            if c == d:
                k = len(isomorphic_bijections(a, b))
                if k:
                    out[m + n - 2 * c] += ka * kb * k
    return dict(sorted(out.items())), lt, ut


def candidates(lt, ut, c):
    """Every candidate with c blocks, as a hashable key."""
    for e0l, bl, tl in (t for t in lt if len(t[2]) == c):
        for e0u, bu, tu in (t for t in ut if len(t[2]) == c):
            for p in isomorphic_bijections(tl, tu):
                yield key(e0l, bl, e0u, bu, p)


def key(e0l, bl, e0u, bu, matching):
    return (tuple(sorted(e0l)), tuple(sorted(e0u)),
            frozenset((bl[i], bu[matching[i]]) for i in range(len(bl))))


def random_tree(rng: random.Random, max_contours: int) -> list[int]:
    """A random parent list: random forest, labels shuffled."""
    n = rng.randint(0, max_contours)
    raw = [rng.randrange(-1, j) if j else -1 for j in range(n)]
    if rng.random() < 0.3:  # bias some towards deeper trees
        raw = [j - 1 if rng.random() < 0.6 else raw[j] for j in range(n)]
    perm = list(range(n))
    rng.shuffle(perm)
    out = [-1] * n
    for j, p in enumerate(raw):
        out[perm[j]] = -1 if p < 0 else perm[p]
    return out


# -- marching tetrahedra: the numpy reference of the core's extractor ---------------------------
import numpy as np  # noqa: E402

_PERMS = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def _tets() -> np.ndarray:
    out = []
    for p in _PERMS:
        c = [0, 0, 0]
        t = [tuple(c)]
        for ax in p:
            c[ax] = 1
            t.append(tuple(c))
        out.append(t)
    return np.array(out)  # (6, 4, 3)


_TETS = _tets()


def marching_tetrahedra_reference(phi: np.ndarray, xs, ys, zs):
    """Zero set of ``phi (nx, ny, nz)`` (positive inside), sampled at ``(xs[i], ys[j], zs[k])``,
    as ``(vertices (V, 3), faces (F, 3))``, faces oriented from positive to negative
    (outward). The numpy implementation the core's (``marching.rs``) is checked against."""
    xs, ys, zs = (np.asarray(a, dtype=np.float64) for a in (xs, ys, zs))
    nx, ny, nz = phi.shape
    scale = max(float(np.abs(phi).max()), 1e-300)
    z = 1e-9 * scale  # TOLERANCES.field_zero_rel
    phi = np.where(np.abs(phi) < z, -z, phi)  # no vertex exactly on the set
    N = nx * ny * nz
    ii, jj, kk = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(nz - 1), indexing="ij")
    base = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1)  # (C, 3)
    flat = phi.ravel()
    inside_node = flat > 0
    # keep only cubes with a sign change
    corner = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    cidx = ((base[:, None, 0] + corner[None, :, 0]) * ny + base[:, None, 1] + corner[None, :, 1]) * nz + base[:, None, 2] + corner[None, :, 2]
    ins = inside_node[cidx]
    mixed = ins.any(axis=1) & ~ins.all(axis=1)
    base = base[mixed]
    if len(base) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    tv = base[:, None, None, :] + _TETS[None, :, :, :]  # (C, 6, 4, 3)
    tv = tv.reshape(-1, 4, 3)
    nid = (tv[..., 0] * ny + tv[..., 1]) * nz + tv[..., 2]  # (T, 4)
    val = flat[nid]
    inside = val > 0
    cnt = inside.sum(axis=1)
    tris = []  # (T', 3, 2) node pairs per triangle vertex, plus the reference direction
    refs = []
    pos = np.stack([xs[tv[..., 0]], ys[tv[..., 1]], zs[tv[..., 2]]], axis=-1)  # (T, 4, 3)
    # one vertex apart (1 or 3 inside)
    for c in (1, 3):
        m = cnt == c
        if not m.any():
            continue
        odd = np.argmax(inside[m] if c == 1 else ~inside[m], axis=1)
        others = np.array([[k for k in range(4) if k != o] for o in range(4)])[odd]  # (n, 3)
        n_ = nid[m]
        a = n_[np.arange(len(odd)), odd]
        e = np.stack([np.stack([a, n_[np.arange(len(odd)), others[:, q]]], axis=1) for q in range(3)], axis=1)
        tris.append(e)
        ins_c = np.where(inside[m][..., None], pos[m], 0).sum(1) / c
        out_c = np.where(~inside[m][..., None], pos[m], 0).sum(1) / (4 - c)
        refs.append(out_c - ins_c)
    m = cnt == 2
    if m.any():
        order = np.argsort(~inside[m], axis=1, kind="stable")  # inside first
        n_ = nid[m][np.arange(m.sum())[:, None], order]
        a, b, c_, d = n_[:, 0], n_[:, 1], n_[:, 2], n_[:, 3]
        ac, ad, bd, bc = (np.stack(x, axis=1) for x in ((a, c_), (a, d), (b, d), (b, c_)))
        ins_c = np.where(inside[m][..., None], pos[m], 0).sum(1) / 2
        out_c = np.where(~inside[m][..., None], pos[m], 0).sum(1) / 2
        r = out_c - ins_c
        tris.append(np.stack([ac, ad, bd], axis=1))
        refs.append(r)
        tris.append(np.stack([ac, bd, bc], axis=1))
        refs.append(r)
    E = np.concatenate(tris)  # (F, 3, 2) node pairs
    R = np.concatenate(refs)
    lo = np.minimum(E[..., 0], E[..., 1])
    hi = np.maximum(E[..., 0], E[..., 1])
    key = lo.astype(np.int64) * N + hi
    ukey, inv = np.unique(key.ravel(), return_inverse=True)
    p, q = ukey // N, ukey % N
    fp, fq = flat[p], flat[q]
    t = fp / (fp - fq)

    def xyz(n):
        i = n // (ny * nz)
        j = (n // nz) % ny
        k = n % nz
        return np.stack([xs[i], ys[j], zs[k]], axis=1)

    verts = xyz(p) + t[:, None] * (xyz(q) - xyz(p))
    faces = inv.reshape(-1, 3).astype(np.int64)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    nrm = np.cross(b - a, c - a)
    flip = (nrm * R).sum(axis=1) < 0
    faces[flip] = faces[flip][:, ::-1]
    return verts, faces


# -- the morph: the numpy reference of the core's dome, straight and Hermite parts ------------
def morph_part_reference(lower, upper, z0, z1, *, dome=False, neighbours=None, extractor="auto",
                         resolution=64, max_levels=10, max_nodes=2_000_000):
    """``toposlice.mesh.morph.morph_part`` for a dome, the straight or the Hermite morph, in
    numpy (what the core's ``morph::morph_part`` replaced, operation for operation; the grid
    and the junction's levels are the package's numpy helpers, which its aligned and corridor
    variants still use; the extraction is :func:`numpy_extract` below)."""
    from toposlice.geometry.predicates import TOLERANCES
    from toposlice.mesh.morph import _field, hermite_levels, junction_levels, level_count, numpy_grid

    lower = [np.asarray(c, dtype=np.float64) for c in lower]
    upper = [np.asarray(c, dtype=np.float64) for c in (upper or [])]
    allc = lower + upper
    grid = numpy_grid(allc, resolution, max_nodes)
    if grid is None:
        return None
    xs, ys, step = grid

    def field(cs):
        return _field(cs, xs, ys)

    dA = field(lower)
    H = abs(z1 - z0)
    K = level_count(H, step, max_levels)
    if dome:
        r = float(dA.max())
        if r <= 0:
            return None
        ts = np.concatenate([[0.2 / K], (np.arange(K) + 0.5) / K])
        levels = [dA - r * t * t for t in ts]
        levels.append(np.minimum(dA - r, -TOLERANCES.dome_close_rel * r))
        ts = np.append(ts, 1.0)
    else:
        dB = field(upper)
        ts = junction_levels(lower, upper, dA, dB, K)
        levels = hermite_levels(ts, dA, dB, neighbours, H, field) if neighbours is not None else \
            [(1 - t) * dA + t * dB for t in ts]
    return numpy_extract(levels, ts, xs, ys, step, allc, lower, upper, z0, z1, extractor, dome)


def onto_contours_reference(v, f, loops):
    """``toposlice.mesh.morph.onto_contours`` in numpy (what the core's
    ``morph::onto_contours`` replaced)."""
    from toposlice.geometry.predicates import nearest_on_polygon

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


def numpy_extract(levels, ts, xs, ys, step, allc, lower, upper, z0, z1, extractor: str, dome: bool):
    """The part from its levels in numpy (what the core's ``morph::extract_part`` and the tail
    of ``morph::morph_part`` replaced, operation for operation): the zero set kept off the grid
    nodes, extracted (marching cubes, then tetrahedra for ``"auto"``), mapped from ``t`` to
    heights and checked (:func:`_checked`); None when no extraction has the asked topology."""
    from toposlice.mesh.morph import EXTRACTORS, off_node_delta

    phi = np.stack(levels, axis=2)
    # keep the zero set off the grid nodes: a node very close to it is moved outside, so that
    # no triangle degenerates (and folds) at a node; never more than a thin contour can spare
    delta = off_node_delta(step, allc)
    phi = np.where(np.abs(phi) < delta, -delta, phi)
    zs = z0 + ts * (z1 - z0)
    for extract in (EXTRACTORS.values() if extractor == "auto" else (EXTRACTORS[extractor],)):
        got = extract(phi, xs, ys, ts)
        if len(got[1]) == 0:
            continue
        v, f = got[0], got[1]
        v[:, 2] = z0 + v[:, 2] * (z1 - z0)  # levels were in t
        if z1 < z0:  # levels run downward: the map reversed the orientation
            f = f[:, ::-1]
        res = _checked(v, f, zs, lower, upper, dome)
        if res is not None:
            return res
    return None




def _checked(v, f, zs, lower, upper, dome):
    """The part with its loops matched to the contours, or None when its topology is not the
    one asked (the core's ``morph::checked``; see ``toposlice.mesh.morph``'s notes)."""
    from toposlice.geometry.predicates import TOLERANCES, nearest_on_polygon, perimeter
    from toposlice.mesh.check import boundary_loops, euler_characteristic, vertex_components

    # the grid may cut a thin tip off as a separate small piece: keep the largest piece when
    # the others are small (the final checks still decide)
    lab = vertex_components(f)[f[:, 0]]
    ids, counts = np.unique(lab, return_counts=True)
    if len(ids) > 1:
        if counts.max() < 0.9 * len(f):
            return None
        f = f[lab == ids[np.argmax(counts)]]
        used = np.unique(f)
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        v, f = v[used], remap[f]
    loops = boundary_loops(f)
    if loops is None:
        return None
    # match loops to contours: bottom loops to `lower`, top loops to `upper`
    zb, zt = zs[0], zs[-1]
    tol = TOLERANCES.level_rel * max(1.0, abs(zb), abs(zt))
    bottom = [lp for lp in loops if abs(v[lp[0], 2] - zb) <= tol]
    top = [lp for lp in loops if abs(v[lp[0], 2] - zt) <= tol] if not dome else []
    if len(bottom) + len(top) != len(loops):
        return None

    def assign(lps, cs):
        """One loop per contour (the longest near it); the other loops near a contour are
        slivers of a thin tip that the grid cut apart: they are capped (a disc each keeps the
        surface a sphere with one hole per kept loop)."""
        near: list = [[] for _ in cs]
        for lp in lps:
            xy = v[lp, :2]
            sample = xy[:: max(1, len(xy) // 16)]
            d = [float(nearest_on_polygon(sample, c)[1].mean()) for c in cs]
            near[int(np.argmin(d))].append(lp)
        if any(not x for x in near):
            return None, []
        keep, extra = [], []
        for group, c in zip(near, cs):
            group = sorted(group, key=len, reverse=True)
            keep.append(group[0])
            # a sliver is small: a loop of a fifth of its contour's length or more is a real
            # piece of the morph that does not belong there, and the morph is refused
            limit = 0.2 * perimeter(c)
            for lp in group[1:]:
                if perimeter(v[lp, :2]) > limit:
                    return None, []
            extra.extend(group[1:])
        return keep, extra

    lb, xb = assign(bottom, lower)
    ub, xt = assign(top, upper) if upper else ([], [])
    if lb is None or ub is None:
        return None
    extra = xb + xt
    if extra:
        # a fan to the loop's centroid, using the loop's edges the other way round
        cap_v, cap_f = [], []
        for lp in extra:
            c = len(v) + len(cap_v)
            cap_v.append(v[lp].mean(axis=0))
            cap_f.extend((lp[(k + 1) % len(lp)], lp[k], c) for k in range(len(lp)))
        v = np.vstack([v, np.array(cap_v)])
        f = np.vstack([f, np.array(cap_f, dtype=np.int64)])
    chi, _ = euler_characteristic(f)
    if chi != 2 - (len(lower) + len(upper)):
        return None
    return v, f, lb, ub
