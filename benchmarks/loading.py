"""Benchmark of the readers (issue 3): load every structure of the breast RTSTRUCT and build
all its contour trees (validation included).

Prints the time to read the file once and build every structure (`io.rtstruct.load_all`),
the time to load each structure by name with `toposlice.load` (one read per structure), and
the time of `toposlice info` on "Lt Lung" (load + minimum singular points and counts of all
79 interspaces). Each time is the best of --repeat runs. Usage:

    .venv/bin/python benchmarks/loading.py [--repeat N] [--json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import toposlice
from toposlice.io import rtstruct

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def best_of(repeat, fn):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def all_once():
    stacks = rtstruct.load_all(DATA)
    for st in stacks.values():
        st.trees()
    return stacks


def each_by_name():
    for info in toposlice.list_structures(DATA):
        if info.contours:
            toposlice.load(DATA, structure=info.name).trees()


def lung_info():
    st = toposlice.load(DATA, structure="Lt Lung")
    return [(it.minimum_singularities(), it.count()) for it in st.interspaces]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not DATA.exists():
        raise SystemExit(f"{DATA} not found (the shared data must be beside the repository)")
    stacks = all_once()
    n_struct = len(stacks)
    n_contours = sum(len(s) for st in stacks.values() for s in st)
    figures = {
        "load_all_structures_s": best_of(args.repeat, all_once),
        "load_each_structure_s": best_of(args.repeat, each_by_name),
        "lt_lung_info_s": best_of(args.repeat, lung_info),
        "structures": n_struct,
        "contours": n_contours,
    }
    if args.json:
        print(json.dumps(figures))
        return
    print(f"breast RTSTRUCT: {n_struct} structures with contours, {n_contours} contours; best of {args.repeat}")
    print(f"read once, build and validate every structure and tree  {figures['load_all_structures_s'] * 1e3:8.1f} ms  (target < 1000 ms)")
    print(f"load each structure by name (one read each)             {figures['load_each_structure_s'] * 1e3:8.1f} ms")
    print(f"Lt Lung: load + minimum s and count of 79 interspaces   {figures['lt_lung_info_s'] * 1e3:8.1f} ms")
    print("command: python benchmarks/loading.py" + (f" --repeat {args.repeat}" if args.repeat != 5 else ""))


if __name__ == "__main__":
    main()
