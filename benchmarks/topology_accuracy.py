"""Accuracy of the topology choice on meshes with known ground truth (issue 4, SPEC §8).

Cuts each mesh of ../shared/data/meshes (the level-set volume through marching cubes at 0) by
10, 15, 20 and 30 parallel planes along each of the three axes, computes the true components
of every interspace, and prints for each objective: interspaces in the model (and outside),
top-1 and top-5 hit rates with the number of singular points given (as the paper) and chosen
automatically. A hit: the candidate's components equal the true ones.

    .venv/bin/python benchmarks/topology_accuracy.py [--planes 10,15,20,30] [--json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh

MESHES = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes"
OBJECTIVES = ("overlap", "paper")


def load_meshes():
    import trimesh

    out = {}
    for p in sorted(MESHES.glob("*")):
        if p.suffix in (".off", ".stl", ".obj", ".ply"):
            m = trimesh.load(p, force="mesh")
            out[p.name] = (np.asarray(m.vertices), np.asarray(m.faces))
        elif p.suffix == ".mha":
            import SimpleITK as sitk
            from skimage import measure

            img = sitk.ReadImage(str(p))
            a = np.transpose(sitk.GetArrayFromImage(img), (2, 1, 0)).astype(np.float64)
            v, f, _, _ = measure.marching_cubes(a, 0.0, spacing=img.GetSpacing())
            out[p.name] = (v + np.asarray(img.GetOrigin()), f[:, ::-1])
    return out


def evaluate(meshes, plane_counts):
    rows = {o: dict(in_model=0, out=0, given1=0, given5=0, auto1=0, auto5=0) for o in OBJECTIVES}
    skipped = []
    for name, (v, f) in meshes.items():
        for axis in range(3):
            for n in plane_counts:
                ms = slice_mesh(v, f, axis=axis, planes=n)
                try:
                    st = ms.stack()
                except ToposliceError as e:
                    skipped.append(f"{name} axis {axis} {n} planes: {e}")
                    continue
                for t, it in zip(ms.truths, st.interspaces):
                    for o in OBJECTIVES:
                        if not t.in_model:
                            rows[o]["out"] += 1
                            continue
                        rows[o]["in_model"] += 1
                        truth = t.components
                        for mode, s in (("given", t.singularities), ("auto", None)):
                            r = it.ranked(5, singularities=s, objective=o)
                            hits = [frozenset(c.components) == truth for c in r]
                            rows[o][mode + "1"] += bool(hits and hits[0])
                            rows[o][mode + "5"] += any(hits)
    return rows, skipped


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planes", default="10,15,20,30")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    counts = [int(x) for x in args.planes.split(",")]
    t0 = time.perf_counter()
    meshes = load_meshes()
    rows, skipped = evaluate(meshes, counts)
    dt = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"rows": rows, "skipped": skipped, "seconds": dt}))
        return
    print(f"meshes: {', '.join(meshes)}; planes {counts} along x, y, z; {dt:.1f} s")
    print(f"{'objective':10s} {'in model':>8s} {'outside':>8s} {'top-1 s given':>14s} {'top-5 s given':>14s} {'top-1 auto':>11s} {'top-5 auto':>11s}")
    for o, r in rows.items():
        n = max(r["in_model"], 1)
        print(f"{o:10s} {r['in_model']:8d} {r['out']:8d} {100 * r['given1'] / n:13.1f}% {100 * r['given5'] / n:13.1f}% "
              f"{100 * r['auto1'] / n:10.1f}% {100 * r['auto5'] / n:10.1f}%")
    if skipped:
        print(f"{len(skipped)} configurations skipped (invalid sections):")
        for s in skipped[:10]:
            print("  " + s)
    print("command: python benchmarks/topology_accuracy.py" + (f" --planes {args.planes}" if args.planes != "10,15,20,30" else ""))


if __name__ == "__main__":
    main()
