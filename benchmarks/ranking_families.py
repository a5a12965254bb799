"""The exact top-20 on several layout families, several seeds each (issue 13, item 5).

Families (circles of 32 points, slices 5 apart unless said):
- ``random``: 12 (or 7 / 6) disjoint circles placed at random in a 100 × 100 field on each
  slice, independently (partners need not overlap);
- ``jittered``: the upper slice a jittered copy of the lower (``benchmarks/ranking.py``'s
  geometry, spacing 3);
- ``clustered``: circles around three random centres on each slice;
- ``mixed``: radii from 1 to 15;
- ``nested``: concentric rings (each contour inside the previous), shifted a little between
  the slices;
- ``holes``: random circles as in ``random``, about half of them with a hole (the contours
  counted include the holes): nested, with far more candidates than ``nested``, the worst
  family known;
- ``lung``: the breast Lt Lung's interspaces with the most contours (its real geometry).

With ``--context`` each synthetic interspace gets a slice beyond each of its slices: every
circle moved by a random step (each coordinate up to its radius, circles that would overlap
left out), below the lower slice and above the upper one, so that the continuation and drift
terms, which read the slices beyond, are live (without it they are 0). The interspace itself
is the same.

For each case: the time of ``ranked(20, singularities=s)`` (s = 4 for 12-12, 3 for 7-6) with the
default objective, best of ``--repeat`` runs, with a budget of ``--budget`` seconds (past it
the result is not exact and the time is reported as "> budget"). A search of 10 contours or
more runs on several threads from its first node (``RAYON_NUM_THREADS``, else the machine's
cores, at most 8; ``RAYON_NUM_THREADS=1`` for one).

    .venv/bin/python benchmarks/ranking_families.py [--seeds 5] [--repeat 3] [--budget 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import random
import statistics
import sys
import time

import toposlice
from toposlice.stack import ContourStack

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def circle(c, r, n=32):
    return [[c[0] + r * math.cos(2 * math.pi * k / n), c[1] + r * math.sin(2 * math.pi * k / n)] for k in range(n)]


def disjoint(rng, n, centre, radius):
    out, tries = [], 0
    while len(out) < n and tries < 100_000:
        tries += 1
        c, r = centre(rng), radius(rng)
        if all(math.dist(c, d) > r + s + 0.5 for d, s in out):
            out.append((c, r))
    return out


def beyond(rng, circles):
    """The circles, each moved by a random step up to its radius per coordinate (those that
    would overlap an earlier one left out)."""
    out = []
    for (cx, cy), r in circles:
        c = (cx + r * (2 * rng.random() - 1), cy + r * (2 * rng.random() - 1))
        if all(math.dist(c, d) > r + q + 0.5 for d, q in out):
            out.append((c, r))
    return out


def layout(family: str, m: int, n: int, seed: int, context: bool = False):
    rng = random.Random(seed)
    h = 5.0
    if family == "random":
        f = lambda k: disjoint(rng, k, lambda g: (100 * g.random(), 100 * g.random()), lambda g: 3 + 4 * g.random())
        lo, up = f(m), f(n)
    elif family == "jittered":
        h = 3.0
        lo = disjoint(rng, m, lambda g: (100 * g.random(), 100 * g.random()), lambda g: 3 + 4 * g.random())
        up = []
        for k in range(n):
            if k < len(lo):
                (cx, cy), r = lo[k]
                cand = ((cx + 6 * (rng.random() - 0.5), cy + 6 * (rng.random() - 0.5)), r * (0.8 + 0.4 * rng.random()))
            else:
                cand = ((100 * rng.random(), 100 * rng.random()), 3 + 4 * rng.random())
            if all(math.dist(cand[0], d) > cand[1] + s + 0.5 for d, s in up):
                up.append(cand)
        while len(up) < n:
            up += disjoint(rng, 1, lambda g: (100 * g.random(), 100 * g.random()), lambda g: 3 + 4 * g.random())
            up = [c for i, c in enumerate(up) if all(math.dist(c[0], d[0]) > c[1] + d[1] + 0.5 for d in up[:i])]
    elif family == "clustered":
        centres = [(100 * rng.random(), 100 * rng.random()) for _ in range(3)]

        def near(g):
            cx, cy = centres[g.randrange(3)]
            return cx + 25 * (g.random() - 0.5), cy + 25 * (g.random() - 0.5)
        lo = disjoint(rng, m, near, lambda g: 2 + 3 * g.random())
        up = disjoint(rng, n, near, lambda g: 2 + 3 * g.random())
    elif family == "mixed":
        f = lambda k: disjoint(rng, k, lambda g: (140 * g.random(), 140 * g.random()), lambda g: 1 + 14 * g.random() ** 2)
        lo, up = f(m), f(n)
    elif family == "holes":
        def side(k):
            outer = disjoint(rng, k, lambda g: (100 * g.random(), 100 * g.random()), lambda g: 4 + 4 * g.random())
            out = []
            for c, r in outer:
                out.append((c, r))
                if rng.random() < 0.5 and len(out) < k:
                    out.append((c, 0.5 * r))
            return out[:k]
        lo, up = side(m), side(n)
    elif family == "nested":
        def rings(k, shift):
            c = (50 + shift * (rng.random() - 0.5), 50 + shift * (rng.random() - 0.5))
            return [(c, 4 + 3.5 * j) for j in range(k)]
        lo, up = rings(m, 0.0), rings(n, 2.0)
    else:
        raise ValueError(family)
    if len(lo) < m or len(up) < n:
        return None
    slices = [(0.0, [circle(c, r) for c, r in lo]), (h, [circle(c, r) for c, r in up])]
    if context:  # (its own random numbers: the interspace is the same as without)
        g = random.Random(seed + 1)
        slices = [(-h, [circle(c, r) for c, r in beyond(g, lo)])] + slices + [(2 * h, [circle(c, r) for c, r in beyond(g, up)])]
        return ContourStack.from_slices(slices).interspace(1)
    return ContourStack.from_slices(slices).interspace(0)


def timed(it, s, budget, repeat, weights=None):
    """The best of ``repeat`` searches of what ``it.ranked(20, ...)`` runs (the ranking itself,
    not the interspace's cache of it, which would serve the repeats)."""
    from toposlice.topology.ranking import rank_interspace

    best, exact = math.inf, True
    ctx = dict(continuation=it.continuation(), drift=it.drift())  # (computed once per interspace, as ranked does)
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = rank_interspace(it.lower, it.upper, k=20, singularities=s, time_limit=budget, weights=weights, **ctx)
        best = min(best, time.perf_counter() - t0)
        exact &= bool(r.exhaustive)
    return best, exact


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budget", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3, help="time each case this many times, keep the best")
    ap.add_argument("--weights", type=json.loads, default=None,
                    help="weights of the overlap objective as JSON (default: the shipped ones)")
    ap.add_argument("--context", action="store_true",
                    help="give each synthetic interspace a slice beyond each side (the continuation and drift terms live)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for family in ("jittered", "random", "clustered", "mixed", "nested", "holes"):
        for (m, n, s) in ((7, 6, 3), (12, 12, 4)):
            times, exact = [], 0
            for seed in range(args.seeds):
                it = layout(family, m, n, 1000 * seed + 17, args.context)
                if it is None:
                    continue
                s_use = s
                if family in ("nested", "holes"):  # nested trees: the minimum may exceed s
                    s_use = max(s, it.minimum_singularities())
                dt, ex = timed(it, s_use, args.budget, args.repeat, args.weights)
                times.append(dt)
                exact += ex
            rows.append(dict(family=family, case=f"{m}-{n} s={s}", n=len(times), exact=exact,
                             median_ms=1000 * statistics.median(times), max_ms=1000 * max(times)))
    if DATA.exists():
        st = toposlice.load(DATA, structure="Lt Lung")
        its = sorted(st.interspaces, key=lambda it: -(len(it.lower) + len(it.upper)))[:args.seeds]
        times, exact = [], 0
        for it in its:
            dt, ex = timed(it, None, args.budget, args.repeat, args.weights)
            times.append(dt)
            exact += ex
        rows.append(dict(family="lung", case=f"Lt Lung's {len(its)} largest, s chosen", n=len(times), exact=exact,
                         median_ms=1000 * statistics.median(times), max_ms=1000 * max(times)))
    if args.json:
        print(json.dumps(rows))
        return 0
    # (the search's threads: rayon's, RAYON_NUM_THREADS or the machine's cores, at most 8)
    threads = min(int(os.environ.get("RAYON_NUM_THREADS") or os.cpu_count() or 1), 8)
    print(f"exact top-20, budget {args.budget:g} s ({args.seeds} seeds a family, best of {args.repeat}"
          + (", slices beyond" if args.context else "") + f"; search on up to {threads} thread(s))")
    print(f"{'family':10s} {'case':28s} {'exact':>7s} {'median':>10s} {'max':>10s}")
    for r in rows:
        over = r["exact"] < r["n"]
        print(f"{r['family']:10s} {r['case']:28s} {r['exact']:>3d}/{r['n']:<3d} {r['median_ms']:9.1f}ms "
              f"{r['max_ms']:9.1f}ms" + ("  (some hit the budget: not exact)" if over else ""))
    print("command: python benchmarks/ranking_families.py " + " ".join(sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
