"""Benchmark of the reconstruction (issue 5, first version): end-to-end time (load, choose the
topology, build, smooth) and volumes of the breast RTSTRUCT's Lt Lung and Heart against the
planning system's; the analytic sphere cut by 20 planes.

    .venv/bin/python benchmarks/reconstruction.py [--json]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

import toposlice
from toposlice.stack import ContourStack

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"
PLANNING_CC = {"Lt Lung": 2008.95, "Heart": 437.46}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = {}
    for name, ref in PLANNING_CC.items():
        best = None
        for _ in range(3):
            t0 = time.perf_counter()
            st = toposlice.load(DATA, structure=name)
            r = toposlice.reconstruct(st)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        rep = r.report
        rows[name] = {"seconds": best, "volume_cc": r.volume / 1000, "planning_cc": ref,
                      "error_pct": 100 * (r.volume / 1000 / ref - 1), "closed_manifold": rep.ok,
                      "components": rep.components, "genus": rep.genus, "faces": len(r.faces),
                      "self_intersections": rep.self_intersections}
    zs = np.linspace(-0.95, 0.95, 20)
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    sphere = ContourStack.from_slices([(z, [np.sqrt(1 - z * z) * np.c_[np.cos(t), np.sin(t)]]) for z in zs])
    for sm in ("none", "interpolating", "loop"):
        r = toposlice.reconstruct(sphere, smoothing=sm)  # smooth end caps: domes
        rows[f"sphere_{sm}"] = {"volume_error_pct": 100 * (r.volume / (4 / 3 * np.pi) - 1),
                                "area_error_pct": 100 * (r.area / (4 * np.pi) - 1), "closed_manifold": r.report.ok}
    if args.json:
        print(json.dumps(rows))
        return
    for name in PLANNING_CC:
        x = rows[name]
        print(f"{name:8s} end to end {x['seconds'] * 1e3:7.0f} ms; volume {x['volume_cc']:8.2f} cc vs {x['planning_cc']} "
              f"({x['error_pct']:+.2f}%); closed manifold {x['closed_manifold']}, {x['components']} component(s), "
              f"genus {x['genus']}, {x['faces']} faces, {x['self_intersections']} crossing face pairs")
    for sm in ("none", "interpolating", "loop"):
        x = rows[f"sphere_{sm}"]
        print(f"sphere, 20 planes, smoothing {sm:13s}: volume {x['volume_error_pct']:+.2f}%, area {x['area_error_pct']:+.2f}%, "
              f"closed manifold {x['closed_manifold']}")
    print("command: python benchmarks/reconstruction.py")


if __name__ == "__main__":
    main()
