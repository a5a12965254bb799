"""Benchmark of the constrained whole-stack choice (issue 4): the genus-4 fertility and the
genus-3 3holes meshes cut by 10, 15, 20 and 30 planes along each axis. For each cut: the
unconstrained best topology's components and genus, the constrained one (one component, the
mesh's genus): its time, whether it is certified exact, and how many interspaces match the
ground truth with and without the constraint. Then the breast RTSTRUCT's structures with
several contours a slice, asked for one component (no ground truth there: the time and the
proof are the figures).

    .venv/bin/python benchmarks/constraints.py [--json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh
from topology_accuracy import load_meshes

GENUS = {"fertility.off": 4, "3holes.off": 3}
RTSS = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    meshes = load_meshes()
    rows = []
    for name, g in GENUS.items():
        v, f = meshes[name]
        for axis in range(3):
            for n in (10, 15, 20, 30):
                ms = slice_mesh(v, f, axis=axis, planes=n)
                st = ms.stack()
                free = st.best_topology().topology
                t0 = time.perf_counter()
                try:
                    res = st.best_topology(components=1, genus=g)
                    dt = time.perf_counter() - t0
                    topo, exact, err = res.topology, res.exact, None
                except ToposliceError as e:
                    dt, topo, exact, err = time.perf_counter() - t0, None, False, str(e)
                hit = lambda t: sum(frozenset(c.components) == tr.components for c, tr in zip(t.choices, ms.truths))  # noqa: E731
                rows.append({"mesh": name, "axis": "xyz"[axis], "planes": n, "interspaces": len(ms.truths),
                             "free": [free.components, free.genus], "free_hits": hit(free),
                             "constrained": None if topo is None else [topo.components, topo.genus],
                             "constrained_hits": None if topo is None else hit(topo),
                             "exact": exact, "seconds": dt, "error": err})
    rt_rows = []
    if RTSS.exists():
        import toposlice

        for name in ("Lt Lung", "Heart", "BODY"):
            st = toposlice.load(RTSS, structure=name)
            free = st.best_topology().topology
            t0 = time.perf_counter()
            try:
                res = st.best_topology(components=1)
                topo, exact, err = res.topology, res.exact, None
            except ToposliceError as e:
                topo, exact, err = None, False, str(e)
            rt_rows.append({"structure": name, "interspaces": len(st.interspaces),
                            "max_contours": max(len(s) for s in st.slices),
                            "free": [free.components, free.genus],
                            "constrained": None if topo is None else [topo.components, topo.genus],
                            "exact": exact, "seconds": time.perf_counter() - t0, "error": err})
    if args.json:
        print(json.dumps({"meshes": rows, "rtstruct": rt_rows}))
        return
    print(f"{'mesh':14s} {'axis':>4s} {'planes':>6s} {'free (k,g)':>10s} {'hits':>6s} {'constrained':>11s} {'hits':>6s} {'exact':>5s} {'time':>8s}")
    for r in rows:
        n = r["interspaces"]
        c = "error" if r["constrained"] is None else f"({r['constrained'][0]},{r['constrained'][1]})"
        ch = "-" if r["constrained_hits"] is None else f"{r['constrained_hits']}/{n}"
        print(f"{r['mesh']:14s} {r['axis']:>4s} {r['planes']:6d} {'(%d,%d)' % tuple(r['free']):>10s} "
              f"{r['free_hits']:>3d}/{n:<2d} {c:>11s} {ch:>6s} {str(r['exact']):>5s} {r['seconds'] * 1e3:7.0f}ms"
              + (f"  {r['error']}" if r["error"] else ""))
    for r in rt_rows:
        c = "error" if r["constrained"] is None else f"({r['constrained'][0]},{r['constrained'][1]})"
        print(f"breast {r['structure']:8s} {r['interspaces']:3d} interspaces, up to {r['max_contours']} contours: "
              f"free {tuple(r['free'])}, components=1 -> {c} exact={r['exact']} in {r['seconds'] * 1e3:.0f} ms"
              + (f"  {r['error']}" if r["error"] else ""))
    print("command: python benchmarks/constraints.py")


if __name__ == "__main__":
    main()
