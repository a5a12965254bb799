"""Robustness sweep of the reconstruction (issue 5): the shared meshes cut along x, y and z by
many plane counts, each rebuilt with its true topology and the defaults; for every cut:
closed and manifold, genus and components right, crossing face pairs, time. A summary line
counts the cuts that meet every requirement.

    .venv/bin/python benchmarks/surface_sweep.py [--axes xyz] [--planes 10,11,...] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from toposlice import _core
from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh
from toposlice.mesh import check_mesh
from toposlice.mesh.reconstruct import reconstruct
from toposlice.topology.candidates import _wrap
from topology_accuracy import load_meshes

PLANES = "10,11,13,15,17,19,20,23,25,27,30"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--axes", default="xyz")
    ap.add_argument("--planes", default=PLANES)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for name, (v, f) in load_meshes().items():
        if name.endswith(".mha"):
            continue  # the level-set volume is the aorta again
        truth = check_mesh(v, f)
        for axis in args.axes:
            for n in map(int, args.planes.split(",")):
                ms = slice_mesh(v, f, axis="xyz".index(axis), planes=n)
                row = {"mesh": name, "axis": axis, "planes": n}
                if not all(t.in_model for t in ms.truths):
                    rows.append({**row, "error": "an interspace outside the model"})
                    continue
                st = ms.stack()
                choices = [_wrap(None, _core.candidate_from_components(it.lower_tree, it.upper_tree,
                                                                      [(list(a), list(b)) for a, b in t.components])[2:])
                           for it, t in zip(st.interspaces, ms.truths)]
                t0 = time.perf_counter()
                try:
                    r = reconstruct(st, choices)
                except ToposliceError as e:
                    rows.append({**row, "error": str(e)})
                    continue
                rep = r.report
                rows.append({**row, "seconds": time.perf_counter() - t0, "closed_manifold": rep.ok,
                             "genus_right": rep.genus == truth.genus, "components_right": rep.components == truth.components,
                             "crossings": rep.self_intersections, "faces": len(r.faces)})
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{'mesh':22s} axis planes closed+manifold genus comp crossings    time")
    for r in rows:
        if "error" in r:
            print(f"{r['mesh']:22s} {r['axis']:4s} {r['planes']:6d} error: {r['error']}")
            continue
        print(f"{r['mesh']:22s} {r['axis']:4s} {r['planes']:6d} {str(r['closed_manifold']):15s} "
              f"{'right' if r['genus_right'] else 'WRONG':5s} {'right' if r['components_right'] else 'WRONG':5s} "
              f"{r['crossings']:9d} {r['seconds']:6.2f} s")
    done = [r for r in rows if "error" not in r]
    good = [r for r in done if r["closed_manifold"] and r["genus_right"] and r["components_right"] and r["crossings"] == 0]
    print(f"{len(good)} of {len(rows)} cuts closed, manifold, with the true genus and components and no crossing "
          f"faces; {len(rows) - len(done)} not reconstructed; "
          f"{sum(r['crossings'] > 0 for r in done)} with crossings (at most {max((r['crossings'] for r in done), default=0)} pairs)")
    print(f"command: python benchmarks/surface_sweep.py --axes {args.axes} --planes {args.planes}")


if __name__ == "__main__":
    main()
