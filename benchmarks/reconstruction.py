"""Benchmark of the reconstruction against VTK's voxel-contour filter, in the same run.

For each structure: load + automatic topology + build + checks (``toposlice.load`` and
``toposlice.reconstruct`` with the defaults) and VTK's ``vtkVoxelContoursToSurfaceFilter`` on
the same contours, both warm (VTK's first call costs far more), then ``--repeat`` rounds (3) of
one call of each, alternating, the best of each kept. VTK needs integer slice indices and samples the plane on a grid of its
own: the contours are given in units of ``--vtk-xy`` mm (default 0.5 mm, finer than the
contours' own point spacing) and slice indices, and the output is scaled back
(``SetSpacing``). Also: the volumes against the planning system's, the incremental rebuild
(one interspace's choice changed on Lt Lung, median over the interspaces that have a second
candidate), peak RSS, and the analytic sphere cut by 20 planes.

    .venv/bin/python benchmarks/reconstruction.py [--json] [--vtk-xy MM] [--repeat N]

Needs ``vtk`` for the peer (``make bench`` installs ``benchmarks/requirements.txt``); without it
the peer columns are empty.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import resource
import time

import numpy as np

import toposlice
from toposlice.stack import ContourStack

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct"
CASES = [  # file, structure, planning volume (cc) where known
    ("dicompyler-breast-rtss.dcm", "Lt Lung", 2008.95),
    ("dicompyler-breast-rtss.dcm", "Heart", 437.46),
    ("mirp-nsclc-lung1-001-rs.dcm", "Lung-Left", None),
]


def vtk_surface(stack, xy: float):
    """VTK's vtkVoxelContoursToSurfaceFilter on the stack's contours (see the module notes)."""
    import vtk

    z = stack.z
    dz = float(np.median(np.diff(z))) if len(z) > 1 else 1.0
    x0 = min(float(c[:, 0].min()) for s in stack.slices for c in s.contours)
    y0 = min(float(c[:, 1].min()) for s in stack.slices for c in s.contours)
    pts, polys = vtk.vtkPoints(), vtk.vtkCellArray()
    n = 0
    for s in stack.slices:  # lowest plane first, as the filter requires
        k = round((s.z - z[0]) / dz)
        for c in s.contours:
            polys.InsertNextCell(len(c))
            for p in c:
                pts.InsertNextPoint((p[0] - x0) / xy, (p[1] - y0) / xy, k)
                polys.InsertCellPoint(n)
                n += 1
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetPolys(polys)
    f = vtk.vtkVoxelContoursToSurfaceFilter()
    f.SetInputData(pd)
    f.SetSpacing(xy, xy, dz)
    f.Update()
    return f.GetOutput()


def vtk_volume(poly) -> float:
    import vtk

    mp = vtk.vtkMassProperties()
    mp.SetInputData(poly)
    mp.Update()
    return mp.GetVolume()


RSS_PROBE = """
import sys, toposlice
toposlice.reconstruct(toposlice.load(sys.argv[1], structure=sys.argv[2]))
# VmHWM: this process's own peak (getrusage's maxrss would include the forked parent's)
print(next(int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM")) / 1024)
"""


def peak_rss_mb(path, name) -> float:
    """Peak RSS (MB) of a fresh interpreter that loads and reconstructs one structure."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", RSS_PROBE, str(path), name], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def interleaved(ours, peer, n):
    """``((best seconds, result) of ours, (best seconds, result) of peer)``: one warm call of
    each, then ``n`` rounds of one timed call of each, so that a machine whose speed drifts
    moves both alike (``peer`` may be None)."""
    ours()
    if peer is not None:
        peer()
    best = [(float("inf"), None), (float("inf"), None)]
    for _ in range(n):
        for k, fn in enumerate((ours, peer)):
            if fn is None:
                continue
            t0 = time.perf_counter()
            out = fn()
            dt = time.perf_counter() - t0
            if dt < best[k][0]:
                best[k] = (dt, out)
    return best[0], best[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--vtk-xy", type=float, default=0.5, help="VTK's in-plane sampling, mm (default 0.5)")
    ap.add_argument("--changes", type=int, default=40, help="interspace changes timed for the rebuild (default 40)")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds of toposlice and VTK, alternating (default 3)")
    args = ap.parse_args()
    try:
        import vtk  # noqa: F401

        have_vtk = True
    except ImportError:
        have_vtk = False
    rows = {}
    for fname, name, ref in CASES:
        path = SHARED / fname
        if not path.exists():
            continue
        st = toposlice.load(path, structure=name)
        ours = lambda: toposlice.reconstruct(toposlice.load(path, structure=name))  # noqa: E731
        peer = (lambda: vtk_surface(st, args.vtk_xy)) if have_vtk else None
        (t, r), (tv, poly) = interleaved(ours, peer, args.repeat)
        row = {"seconds": t, "volume_cc": r.volume / 1000, "planning_cc": ref,
               "error_pct": None if ref is None else 100 * (r.volume / 1000 / ref - 1), "closed_manifold": r.report.ok,
               "components": r.report.components, "genus": r.report.genus, "faces": len(r.faces),
               "self_intersections": r.report.self_intersections, "peak_rss_mb": peak_rss_mb(path, name)}
        if have_vtk:
            row.update(vtk_seconds=tv, vtk_volume_cc=vtk_volume(poly) / 1000, vtk_faces=poly.GetNumberOfCells(),
                       ratio=t / tv)
        rows[name] = row
    zs = np.linspace(-0.95, 0.95, 20)
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    sphere = ContourStack.from_slices([(z, [np.sqrt(1 - z * z) * np.c_[np.cos(t), np.sin(t)]]) for z in zs])
    for sm in ("none", "interpolating", "loop"):
        r = toposlice.reconstruct(sphere, smoothing=sm)  # smooth end caps: domes
        rows[f"sphere_{sm}"] = {"volume_error_pct": 100 * (r.volume / (4 / 3 * np.pi) - 1),
                                "area_error_pct": 100 * (r.area / (4 * np.pi) - 1), "closed_manifold": r.report.ok}
    # the incremental rebuild: one interspace's choice changed, on Lt Lung
    path = SHARED / "dicompyler-breast-rtss.dcm"
    if path.exists():
        import statistics

        st = toposlice.load(path, structure="Lt Lung")
        r = toposlice.reconstruct(st)
        changes = [(it.index, it.ranked(2).candidates[1]) for it in st.interspaces if len(it.ranked(2).candidates) > 1]
        times = []
        for i, cand in changes[:args.changes]:
            t0 = time.perf_counter()
            r.rechoose(i, cand)
            times.append(time.perf_counter() - t0)
        rows["rechoose"] = {"changes": len(times), "median_ms": 1e3 * statistics.median(times),
                            "max_ms": 1e3 * max(times), "full_ms": 1e3 * rows.get("Lt Lung", {}).get("seconds", float("nan"))}
    rows["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    command = "python benchmarks/reconstruction.py" + (f" --vtk-xy {args.vtk_xy}" if args.vtk_xy != 0.5 else "") \
        + (f" --repeat {args.repeat}" if args.repeat != 3 else "")
    if args.json:
        print(json.dumps(dict(rows, command=command)))
        return
    for _, name, _ in CASES:
        x = rows.get(name)
        if x is None:
            continue
        ref = "" if x["planning_cc"] is None else f" vs {x['planning_cc']} ({x['error_pct']:+.2f}%)"
        print(f"{name:10s} toposlice {x['seconds'] * 1e3:7.0f} ms, {x['volume_cc']:8.2f} cc{ref}; closed manifold "
              f"{x['closed_manifold']}, {x['components']} component(s), genus {x['genus']}, {x['faces']} faces, "
              f"{x['self_intersections']} crossing face pairs; peak RSS {x['peak_rss_mb']:.0f} MB (alone)")
        if "vtk_seconds" in x:
            print(f"{'':10s} VTK voxel contours {x['vtk_seconds'] * 1e3:6.0f} ms, {x['vtk_volume_cc']:8.2f} cc, "
                  f"{x['vtk_faces']} faces; toposlice / VTK = {x['ratio']:.2f}x")
    for sm in ("none", "interpolating", "loop"):
        x = rows[f"sphere_{sm}"]
        print(f"sphere, 20 planes, smoothing {sm:13s}: volume {x['volume_error_pct']:+.2f}%, area {x['area_error_pct']:+.2f}%, "
              f"closed manifold {x['closed_manifold']}")
    if "rechoose" in rows:
        x = rows["rechoose"]
        print(f"Lt Lung, one interspace's choice changed (Reconstruction.rechoose, {x['changes']} changes): median "
              f"{x['median_ms']:.0f} ms, max {x['max_ms']:.0f} ms (full build {x['full_ms']:.0f} ms)")
    print(f"peak RSS of this whole run (toposlice and VTK, every structure) {rows['peak_rss_mb']:.0f} MB")
    print(f"command: {command}")


if __name__ == "__main__":
    main()
