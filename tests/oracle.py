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
