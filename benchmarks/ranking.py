"""Benchmark of the exact top-k ranking (issue 4).

Prints: the time of the top-20 of a 7-6 interspace at s = 3 (670,320 candidates) and of a
12-12 interspace at s = 4 (21,445,340,716,800 candidates; 5.9e16 over every s), on random geometry (disjoint random
circles, the upper slice a jittered copy of the lower), features included, for both
objectives, as the median and maximum over --seeds seeds; and the time of
`toposlice enumerate` (top 20, every interspace) on the breast RTSTRUCT's "Lt Lung".

    .venv/bin/python benchmarks/ranking.py [--seeds N] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import random
import statistics
import subprocess
import sys
import time

import toposlice
from toposlice.stack import ContourStack

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def circle(c, r, n=32):
    return [[c[0] + r * math.cos(2 * math.pi * k / n), c[1] + r * math.sin(2 * math.pi * k / n)] for k in range(n)]


def field(rng, n, around=(), jitter=0.0):
    out, k = [], 0
    while len(out) < n:
        if k < len(around):
            (cx, cy), r = around[k]
            c, r = (cx + jitter * (rng.random() - 0.5), cy + jitter * (rng.random() - 0.5)), r * (0.8 + 0.4 * rng.random())
        else:
            c, r = (100 * rng.random(), 100 * rng.random()), 3 + 4 * rng.random()
        k += 1
        if all(math.dist(c, d) > r + s + 0.5 for d, s in out):
            out.append((c, r))
    return out


def interspace(m, n, seed):
    rng = random.Random(seed)
    lo = field(rng, m)
    up = field(rng, n, lo, 6.0)
    st = ContourStack.from_slices([(0.0, [circle(c, r) for c, r in lo]), (3.0, [circle(c, r) for c, r in up])])
    return st.interspace(0)


def time_topk(m, n, s, seeds, objective):
    times, exact = [], True
    for seed in range(seeds):
        it = interspace(m, n, 977 * (seed + 1))
        t0 = time.perf_counter()
        r = it.ranked(20, singularities=s, objective=objective)
        times.append(time.perf_counter() - t0)
        exact &= r.exhaustive and len(r) == 20
    return statistics.median(times), max(times), exact


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    figures = {}
    for name, (m, n, s) in {"7-6_s3": (7, 6, 3), "12-12_s4": (12, 12, 4)}.items():
        for objective in ("overlap", "paper"):
            med, mx, exact = time_topk(m, n, s, args.seeds, objective)
            figures[f"top20_{name}_{objective}_median_s"] = med
            figures[f"top20_{name}_{objective}_max_s"] = mx
            figures[f"top20_{name}_{objective}_exact"] = exact
    figures["count_12-12_s4"] = toposlice.count_candidates(12, 12, singularities=4)
    figures["count_12-12_all_s"] = sum(toposlice.candidate_census(12, 12).values())
    if DATA.exists():
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "toposlice", "enumerate", str(DATA), "--structure", "Lt Lung",
                            "--top", "20", "--json"], check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
        figures["enumerate_lt_lung_top20_s"] = best
    if args.json:
        print(json.dumps(figures))
        return
    print(f"random geometry, median and max over {args.seeds} seeds, features included")
    for name, label, target in (("7-6_s3", "7-6, s=3 (670,320 candidates)", 0.05), ("12-12_s4", "12-12, s=4 (2.1e13 candidates)", 1.0)):
        for objective in ("overlap", "paper"):
            med = figures[f"top20_{name}_{objective}_median_s"]
            mx = figures[f"top20_{name}_{objective}_max_s"]
            ex = figures[f"top20_{name}_{objective}_exact"]
            print(f"top-20 {label:32s} {objective:8s} median {med * 1e3:8.2f} ms  max {mx * 1e3:8.2f} ms  "
                  f"exact {ex}  (target < {target * 1e3:.0f} ms)")
    print(f"exact counts: 12-12 at s=4: {figures['count_12-12_s4']:,}; over every s: {figures['count_12-12_all_s']:,}")
    if "enumerate_lt_lung_top20_s" in figures:
        print(f"toposlice enumerate Lt Lung (79 interspaces, top 20, whole process)  {figures['enumerate_lt_lung_top20_s'] * 1e3:8.1f} ms  (target < 2000 ms)")
    print("command: python benchmarks/ranking.py" + (f" --seeds {args.seeds}" if args.seeds != 5 else ""))


if __name__ == "__main__":
    main()
