"""toposlice and its peers side by side, on the same stacks in one run (issue 14 item 5).

Methods, each from the same contour stack to a closed surface:

- ``toposlice``: ``toposlice.reconstruct(stack)`` with its defaults (automatic whole-stack
  topology, morph joins, smooth ends, interpolating refinement);
- ``vtk``: VTK's ``vtkVoxelContoursToSurfaceFilter`` (in-plane sampling ``extent / RES``);
- ``itk_mci``: ITK's ``MorphologicalContourInterpolator`` (pip
  ``itk-morphologicalcontourinterpolation``) on the contours drawn into a label volume of
  cubic voxels (``extent / RES``), then marching cubes (scikit-image);
- ``shape_based``: per-slice signed distance on the same grid, linear in z, marching cubes.

Stacks: the shared meshes cut along x, y and z by 10, 20 and 30 planes
(:func:`toposlice.evaluation.slice_mesh`), each result against the mesh itself (symmetric mean
and Hausdorff distance of area-weighted point samples, in % of the mesh's bounding-box
diagonal; components and genus against the mesh's); and the real structure sets against the
planning system's volumes (where known). Nothing is tuned to this benchmark.

Each method runs in its own fresh process (spawned), one stack after another: a first call
warms it (ITK's first call takes seconds to load), then the best of ``--runs`` is the time;
peak RSS is the largest resident size of that process sampled every 2 ms during the timed
calls (its imports included).

    .venv/bin/python benchmarks/peers.py [--planes 10,20,30] [--axes xyz] [--runs 2] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import pathlib
import sys
import tempfile
import threading
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
SHARED = HERE.parents[1] / "shared" / "data"
RES = 160
METHODS = ("toposlice", "vtk", "itk_mci", "shape_based")
REAL = [  # file, structure, planning volume (cc) where known
    ("rtstruct/dicompyler-breast-rtss.dcm", "Lt Lung", 2008.95),
    ("rtstruct/dicompyler-breast-rtss.dcm", "Heart", 437.46),
    ("rtstruct/dicompyler-breast-rtss.dcm", "BODY", 13944.42),
    ("rtstruct/mirp-nsclc-lung1-001-rs.dcm", "Lung-Left", None),
    ("rtstruct/mirp-nsclc-lung1-001-rs.dcm", "Lung-Right", None),
    ("rtstruct/mirp-nsclc-lung1-001-rs.dcm", "GTV-1", None),
]


# --- the methods (run in the child processes) -------------------------------------------------


def _grid(stack, step=None):
    pts = np.vstack([c for s in stack.slices for c in s.contours])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    step = step or (hi - lo).max() / RES
    nx, ny = int(np.ceil((hi[0] - lo[0]) / step)) + 1, int(np.ceil((hi[1] - lo[1]) / step)) + 1
    return lo, step, nx, ny


def _raster(s, lo, step, nx, ny):
    from skimage import draw

    mask = np.zeros((nx, ny), dtype=bool)
    for c in s.contours:
        rr, cc = draw.polygon((c[:, 0] - lo[0]) / step, (c[:, 1] - lo[1]) / step, shape=(nx, ny))
        m = np.zeros_like(mask)
        m[rr, cc] = True
        mask ^= m  # holes and islands alternate
    return mask


def m_toposlice(stack, step=None):
    import toposlice

    r = toposlice.reconstruct(stack)
    return r.vertices, r.faces


def m_vtk(stack, step=None):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    lo, step, _, _ = _grid(stack, step)
    z = stack.z
    dz = float(np.median(np.diff(z)))
    pts, polys = vtk.vtkPoints(), vtk.vtkCellArray()
    n = 0
    for s in stack.slices:
        k = round((s.z - z[0]) / dz)
        for c in s.contours:
            polys.InsertNextCell(len(c))
            for p in c:
                pts.InsertNextPoint((p[0] - lo[0]) / step, (p[1] - lo[1]) / step, k)
                polys.InsertCellPoint(n)
                n += 1
    out = _vtk_filter(vtk, pts, polys, (step, step, dz))
    # the filter writes s * x + b (b from where the input starts, not documented): b is
    # measured on a box that starts where the contours do, and the points are put back in
    # the stack's frame (x = lo + index * step, z = z0 + k * dz)
    lo_in = np.array(pts.GetBounds()[::2])
    bp, bc = vtk.vtkPoints(), vtk.vtkCellArray()
    n = 0
    for k in range(int(lo_in[2]), int(lo_in[2]) + 4):
        bc.InsertNextCell(4)
        for dx, dy in ((0, 0), (8, 0), (8, 8), (0, 8)):
            bp.InsertNextPoint(lo_in[0] + dx, lo_in[1] + dy, k)
            bc.InsertCellPoint(n)
            n += 1
    box = vtk_to_numpy(_vtk_filter(vtk, bp, bc, (step, step, dz)).GetPoints().GetData()).min(axis=0)
    sp = np.array([step, step, dz])
    b = box - sp * lo_in
    v = vtk_to_numpy(out.GetPoints().GetData()).astype(np.float64) - b + [lo[0], lo[1], z[0]]
    faces = vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    return v, faces


def _vtk_filter(vtk, pts, polys, spacing):
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetPolys(polys)
    f = vtk.vtkVoxelContoursToSurfaceFilter()
    f.SetInputData(pd)
    f.SetSpacing(*spacing)
    tri = vtk.vtkTriangleFilter()
    tri.SetInputConnection(f.GetOutputPort())
    tri.Update()
    return tri.GetOutput()


def _volume(stack, step):
    lo, step, nx, ny = _grid(stack, step)
    zs = stack.z
    z0 = zs[0] - step  # one empty layer below and above: closed ends
    nz = int(np.ceil((zs[-1] - zs[0]) / step)) + 3
    return lo, step, nx, ny, z0, nz


def m_itk_mci(stack, step=None):
    import itk
    from skimage import measure

    lo, step, nx, ny, z0, nz = _volume(stack, step)
    vol = np.zeros((nz, ny, nx), dtype=np.uint8)
    for s in stack.slices:  # each contour plane onto its nearest layer
        vol[int(round((s.z - z0) / step))] |= _raster(s, lo, step, nx, ny).T
    out = itk.array_from_image(itk.morphological_contour_interpolator(itk.image_from_array(vol), axis=2))
    v, f, _, _ = measure.marching_cubes(np.pad(out.transpose(2, 1, 0).astype(np.float32), 1), 0.5,
                                        spacing=(step, step, step))
    return v + [lo[0] - step, lo[1] - step, z0 - step], f[:, ::-1].astype(np.int64)


def m_shape_based(stack, step=None):
    from scipy import ndimage
    from skimage import measure

    lo, step, nx, ny, z0, nz = _volume(stack, step)
    sdfs = []
    for s in stack.slices:
        mask = _raster(s, lo, step, nx, ny)
        sdfs.append((ndimage.distance_transform_edt(mask) - ndimage.distance_transform_edt(~mask)) * step)
    zs = stack.z
    vol = np.full((nx, ny, nz), -step, dtype=np.float32)
    for k in range(nz):
        z = z0 + k * step
        if z < zs[0] or z > zs[-1]:
            continue
        j = min(np.searchsorted(zs, z, side="right") - 1, len(zs) - 2)
        t = (z - zs[j]) / (zs[j + 1] - zs[j])
        vol[:, :, k] = (1 - t) * sdfs[j] + t * sdfs[j + 1]
    v, f, _, _ = measure.marching_cubes(np.pad(vol, 1, constant_values=-step), 0.0, spacing=(step, step, step))
    return v + [lo[0] - step, lo[1] - step, z0 - step], f[:, ::-1].astype(np.int64)


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def child(method, jobs, runs, out_dir, conn):
    """Run one method on every job (stack file, grid step, result file) in this process."""
    import warnings

    warnings.simplefilter("ignore")
    from toposlice import load

    fn = globals()[f"m_{method}"]
    results = []
    for path, step, out in jobs:
        stack = load(path)
        rec = {"error": None}
        try:
            fn(stack, step)  # warm
            peak = [_rss_mb()]
            stop = threading.Event()

            def sample():
                while not stop.is_set():
                    peak[0] = max(peak[0], _rss_mb())
                    time.sleep(0.002)

            th = threading.Thread(target=sample, daemon=True)
            th.start()
            best = None
            for _ in range(runs):
                t0 = time.perf_counter()
                v, f = fn(stack, step)
                dt = time.perf_counter() - t0
                best = dt if best is None else min(best, dt)
            stop.set()
            th.join()
            np.savez(out, v=np.asarray(v, dtype=np.float64), f=np.asarray(f, dtype=np.int64))
            rec.update(seconds=best, peak_rss_mb=peak[0])
        except Exception as e:  # a peer that fails on a stack is reported, not fatal
            rec["error"] = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        results.append(rec)
    conn.send(results)
    conn.close()


def run_method(method, jobs, runs, out_dir):
    ctx = mp.get_context("spawn")
    a, b = ctx.Pipe(duplex=False)
    p = ctx.Process(target=child, args=(method, jobs, runs, out_dir, b))
    p.start()
    res = a.recv()
    p.join()
    return res


# --- measuring -----------------------------------------------------------------------------------


def measure(v, f, truth_v, truth_f, rng, diag):
    from surface_accuracy import distances

    from toposlice.mesh import check_mesh, mesh_volume

    rep = check_mesh(v, f)
    # watertight: closed, oriented, manifold once written; zero-area faces are counted apart
    out = {"watertight": bool(rep.closed and rep.oriented and rep.vertex_manifold),
           "degenerate_faces": int(rep.degenerate_faces), "components": rep.components, "genus": rep.genus,
           "volume": abs(mesh_volume(v, f)), "faces": int(len(f))}
    if truth_v is not None:
        mean, haus = distances(v, f, truth_v, truth_f, rng, n=30000, dense=300000)
        out.update(mean_pct=100 * mean / diag, hausdorff_pct=100 * haus / diag)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planes", default="10,20,30")
    ap.add_argument("--axes", default="xyz")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--no-real", action="store_true", help="skip the real structure sets")
    ap.add_argument("--json", metavar="FILE", help="also write every row as JSON")
    ap.add_argument("--reuse", metavar="DIR", help="measure again the meshes and timings an earlier run left in DIR "
                    "(its working folder, printed at the start) instead of running the methods")
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from topology_accuracy import load_meshes

    import toposlice
    from toposlice.evaluation import slice_mesh
    from toposlice.mesh import check_mesh

    methods = args.methods.split(",")
    rng = np.random.default_rng(0)
    tmp = args.reuse or tempfile.mkdtemp(prefix="peers-")
    cases = []  # (label, stack path, grid step, truth (v, f) in the stack's frame or None, truth info)
    for name, (v, f) in load_meshes().items():
        if name.endswith(".mha"):
            continue
        rep = check_mesh(v, f)
        for axis in args.axes:
            a = "xyz".index(axis)
            vf = v[:, [(a + 1) % 3, (a + 2) % 3, a]]
            for n in map(int, args.planes.split(",")):
                path = os.path.join(tmp, f"{name}-{axis}{n}.json")
                if not args.reuse:
                    slice_mesh(v, f, axis=a, planes=n).stack().save(path)
                diag = float(np.linalg.norm(vf.max(axis=0) - vf.min(axis=0)))
                cases.append({"case": f"{name} {axis} {n}", "kind": "mesh", "path": path, "step": None,
                              "truth": (vf, f), "diag": diag, "true_components": rep.components,
                              "true_genus": rep.genus})
    if not args.no_real:
        for rel, structure, planning in REAL:
            p = SHARED / rel
            if not p.exists():
                continue
            path = os.path.join(tmp, f"{structure}.json")
            if not args.reuse:
                toposlice.load(p, structure=structure).save(path)
            # voxel peers on a 1 mm grid (a CT's in-plane resolution) for the real structures
            cases.append({"case": f"{p.name.split('-')[0]} {structure}", "kind": "real", "path": path, "step": 1.0,
                          "truth": None, "planning_cc": planning})
    print(f"{len(cases)} stacks x {len(methods)} methods, in {tmp} ...", file=sys.stderr, flush=True)
    per_method = {}
    for m in methods:
        record = os.path.join(tmp, f"{m}.records.json")
        if args.reuse:
            with open(record) as fh:
                per_method[m] = json.load(fh)
            continue
        t0 = time.perf_counter()
        jobs = [(c["path"], c["step"], os.path.join(tmp, f"{k}-{m}.npz")) for k, c in enumerate(cases)]
        per_method[m] = run_method(m, jobs, args.runs, tmp)
        with open(record, "w") as fh:
            json.dump(per_method[m], fh)
        print(f"  {m}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    rows = []
    for k, c in enumerate(cases):
        row = {kk: c[kk] for kk in ("case", "kind") if kk in c}
        for m in methods:
            rec = dict(per_method[m][k])
            if rec["error"] is None:
                d = np.load(os.path.join(tmp, f"{k}-{m}.npz"))
                tv, tf = c["truth"] if c["truth"] is not None else (None, None)
                rec.update(measure(d["v"], d["f"], tv, tf, rng, c.get("diag", 1.0)))
                if c["kind"] == "mesh":
                    rec["topology_right"] = (rec["components"] == c["true_components"] and rec["genus"] == c["true_genus"])
                elif c.get("planning_cc"):
                    rec["volume_error_pct"] = 100 * (rec["volume"] / 1000 / c["planning_cc"] - 1)
            row[m] = rec
        rows.append(row)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)
    report(rows, methods, args)


def report(rows, methods, args):
    mesh_rows = [r for r in rows if r["kind"] == "mesh"]
    real_rows = [r for r in rows if r["kind"] == "real"]

    def agg(m, key, fn=np.median):
        xs = [r[m][key] for r in mesh_rows if r[m]["error"] is None and r[m].get(key) is not None]
        return fn(xs) if xs else float("nan")

    print(f"\nShared meshes cut along {args.axes} by {args.planes} planes: {len(mesh_rows)} stacks "
          "(distances in % of the mesh's bounding-box diagonal)\n")
    print("| method | median time | median peak RSS | mean distance (mean) | Hausdorff (median) | watertight | "
          "no zero-area face | components and genus right | failed |")
    print("|---|---|---|---|---|---|---|---|---|")
    for m in methods:
        ok = [r[m] for r in mesh_rows if r[m]["error"] is None]
        failed = len(mesh_rows) - len(ok)
        wt = sum(x["watertight"] for x in ok)
        topo = sum(bool(x.get("topology_right")) for x in ok)
        clean = sum(x["degenerate_faces"] == 0 for x in ok)
        print(f"| {m} | {1e3 * agg(m, 'seconds'):.0f} ms | {agg(m, 'peak_rss_mb'):.0f} MB | "
              f"{agg(m, 'mean_pct', np.mean):.3f}% | {agg(m, 'hausdorff_pct'):.2f}% | {wt}/{len(mesh_rows)} | "
              f"{clean}/{len(mesh_rows)} | {topo}/{len(mesh_rows)} | {failed} |")
    if real_rows:
        print("\nReal structure sets (voxel peers on a 1 mm grid; volume error against the planning system's "
              "where known)\n")
        print("| structure | method | time | peak RSS | volume | error | watertight | components | genus |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r in real_rows:
            for m in methods:
                x = r[m]
                if x["error"] is not None:
                    print(f"| {r['case']} | {m} | failed: {x['error']} | | | | | | |")
                    continue
                err = f"{x['volume_error_pct']:+.2f}%" if x.get("volume_error_pct") is not None else ""
                print(f"| {r['case']} | {m} | {1e3 * x['seconds']:.0f} ms | {x['peak_rss_mb']:.0f} MB | "
                      f"{x['volume'] / 1000:.2f} cc | {err} | {x['watertight']} | {x['components']} | {x['genus']} |")
    print("\nPer stack (mean distance %, Hausdorff %, topology right):")
    for r in mesh_rows:
        cells = []
        for m in methods:
            x = r[m]
            cells.append(f"{m} failed" if x["error"] else
                         f"{m} {x['mean_pct']:.3f}/{x['hausdorff_pct']:.2f}/{'T' if x['topology_right'] else 'F'}"
                         f"{'' if x['watertight'] else '/open'}")
        print(f"  {r['case']:28s} " + "  ".join(cells))
    print(f"\n      .venv/bin/python benchmarks/peers.py --planes {args.planes} --axes {args.axes} --runs {args.runs}")


if __name__ == "__main__":
    main()
