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

import toposlice
from _timing import best_of
from toposlice.io import rtstruct

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"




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


def big_slice(grid: int) -> int:
    """One slice of grid*grid rings (a 64-gon with a 64-gon hole each): build + validate + tree."""
    import numpy as np

    from toposlice.stack import ContourStack

    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    unit = np.c_[np.cos(t), np.sin(t)]
    cs = []
    for i in range(grid):
        for j in range(grid):
            cs.append(unit * 4 + [10 * i, 10 * j])
            cs.append(unit * 2 + [10 * i, 10 * j])
    st = ContourStack.from_slices([(0.0, cs)])
    assert st.slices[0].contour_tree()[1] == 0
    return len(cs)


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
        "big_slice_1800_s": best_of(args.repeat, lambda: big_slice(30)),
        # (5,000 contours: a slice's limit, toposlice.limits.MAX_SLICE_CONTOURS)
        "big_slice_5000_s": best_of(args.repeat, lambda: big_slice(50)),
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
    print(f"one slice of 1,800 contours (64-gons): validate + tree  {figures['big_slice_1800_s'] * 1e3:8.1f} ms")
    print(f"one slice of 5,000 contours (64-gons): validate + tree  {figures['big_slice_5000_s'] * 1e3:8.1f} ms  (linear: spatial grids)")
    print("command: python benchmarks/loading.py" + (f" --repeat {args.repeat}" if args.repeat != 5 else ""))


if __name__ == "__main__":
    main()
