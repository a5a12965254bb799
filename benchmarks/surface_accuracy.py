"""Surface accuracy (issue 5): toposlice's reconstruction with the true topology against
shape-based interpolation (per-slice signed distance, linearly interpolated between slices,
marching cubes at a comparable resolution), both measured against the original mesh.

For each mesh, cutting axis (x, y and z; the original mesh is compared in the stack's frame)
and number of planes: symmetric mean surface distance and Hausdorff
distance (60,000 area-weighted point samples of each surface against 1,000,000 of the other),
volume error, genus, components, closed manifold, crossing face pairs. toposlice runs with
its defaults (morph joins, smooth region domes, interpolating Hermite refinement) on the true
candidates.

    .venv/bin/python benchmarks/surface_accuracy.py [--axes xyz] [--planes 10,20,30] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage import draw, measure

from toposlice import _core
from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh
from toposlice.mesh import check_mesh, mesh_volume
from toposlice.mesh.reconstruct import reconstruct
from toposlice.topology.candidates import _wrap
from topology_accuracy import load_meshes


def samples(v, f, n, rng):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    k = rng.choice(len(f), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    return (1 - s)[:, None] * a[k] + (s * (1 - r2))[:, None] * b[k] + (s * r2)[:, None] * c[k]


def distances(v1, f1, v2, f2, rng, n=60000, dense=1_000_000):
    """Symmetric mean and Hausdorff distance: ``n`` area-weighted samples of each surface
    against ``dense`` samples of the other (so the sampling floor is ~4x below the distances
    measured with equal sample counts)."""
    p1, p2 = samples(v1, f1, n, rng), samples(v2, f2, n, rng)
    d12 = cKDTree(samples(v2, f2, dense, rng)).query(p1)[0]
    d21 = cKDTree(samples(v1, f1, dense, rng)).query(p2)[0]
    return 0.5 * (d12.mean() + d21.mean()), max(d12.max(), d21.max())


def shape_based(stack, axis_res: int = 160):
    """Per-slice signed distance on a grid, linear in z, marching cubes at 0 (flat ends)."""
    pts = np.vstack([c for s in stack.slices for c in s.contours])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    step = (hi - lo).max() / axis_res
    nx, ny = int(np.ceil((hi[0] - lo[0]) / step)) + 1, int(np.ceil((hi[1] - lo[1]) / step)) + 1
    sdfs = []
    for s in stack.slices:
        mask = np.zeros((nx, ny), dtype=bool)
        for c, d in zip(s.contours, s.depths()):
            rr, cc = draw.polygon((c[:, 0] - lo[0]) / step, (c[:, 1] - lo[1]) / step, shape=(nx, ny))
            m = np.zeros_like(mask)
            m[rr, cc] = True
            mask ^= m  # depth parity: holes and islands alternate
        sdf = (ndimage.distance_transform_edt(mask) - ndimage.distance_transform_edt(~mask)) * step
        sdfs.append(sdf)
    zs = stack.z
    h0, h1 = zs[1] - zs[0], zs[-1] - zs[-2]
    zgrid = np.arange(zs[0] - 0.5 * h0, zs[-1] + 0.5 * h1 + step, step)
    vol = np.full((nx, ny, len(zgrid)), -1.0)
    for k, z in enumerate(zgrid):
        if z < zs[0] or z > zs[-1]:
            continue
        j = min(np.searchsorted(zs, z, side="right") - 1, len(zs) - 2)
        t = (z - zs[j]) / (zs[j + 1] - zs[j])
        vol[:, :, k] = (1 - t) * sdfs[j] + t * sdfs[j + 1]
    v, f, _, _ = measure.marching_cubes(vol, 0.0, spacing=(step, step, step))
    v = v + [lo[0], lo[1], zgrid[0]]
    return v, f[:, ::-1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planes", default="10,20,30")
    ap.add_argument("--axes", default="xyz", help="cutting axes, e.g. xyz or z")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for name, (v, f) in load_meshes().items():
        if name.endswith(".mha"):
            continue
        true_rep = check_mesh(v, f)
        true_genus, true_components = true_rep.genus, true_rep.components
        for axis, n in [(a, int(x)) for a in args.axes for x in args.planes.split(",")]:
            ms = slice_mesh(v, f, axis="xyz".index(axis), planes=n)
            if not all(t.in_model for t in ms.truths):
                rows.append({"mesh": name, "planes": n, "axis": axis, "error": "an interspace outside the model"})
                continue
            st = ms.stack()
            try:
                choices = [_wrap(None, _core.candidate_from_components(it.lower_tree, it.upper_tree,
                                 [(list(a), list(b)) for a, b in t.components])[2:])
                           for it, t in zip(st.interspaces, ms.truths)]
                ours = reconstruct(st, choices)
            except ToposliceError as e:
                rows.append({"mesh": name, "planes": n, "axis": axis, "error": str(e)})
                continue
            sv, sf = shape_based(st)
            # the stack's frame: in-plane axes (axis + 1, axis + 2), then the cutting axis (a
            # cyclic permutation, which keeps the orientation)
            a = "xyz".index(axis)
            v_frame = v[:, [(a + 1) % 3, (a + 2) % 3, a]]
            vol = abs(mesh_volume(v, f))
            row = {"mesh": name, "planes": n, "axis": axis, "true_genus": true_genus, "true_components": true_components}
            for label, (mv, mf) in (("toposlice", (ours.vertices, ours.faces)), ("shape_based", (sv, sf))):
                mean, haus = distances(mv, mf, v_frame, f, rng)
                rep = check_mesh(mv, mf)
                row[label] = {"mean": mean, "hausdorff": haus, "volume_error_pct": 100 * (abs(mesh_volume(mv, mf)) / vol - 1),
                              "genus": rep.genus, "components": rep.components, "closed_manifold": rep.ok,
                              "self_intersections": rep.self_intersections}
            row["ratio_mean"] = row["toposlice"]["mean"] / row["shape_based"]["mean"]
            rows.append(row)
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{'mesh':22s} {'axis':>1s} {'planes':>6s} {'method':12s} {'mean':>8s} {'hausdorff':>9s} {'vol err':>8s} "
          f"{'genus':>5s} {'comp':>4s} {'manifold':>8s} {'crossings':>9s}")
    for r in rows:
        if "error" in r:
            print(f"{r['mesh']:22s} {r['axis']} {r['planes']:6d} error: {r['error']}")
            continue
        for label in ("toposlice", "shape_based"):
            x = r[label]
            print(f"{r['mesh']:22s} {r['axis']} {r['planes']:6d} {label:12s} {x['mean']:8.4g} {x['hausdorff']:9.4g} "
                  f"{x['volume_error_pct']:+7.2f}% {str(x['genus']):>5s} {x['components']:4d} {str(x['closed_manifold']):>8s} "
                  f"{x['self_intersections']:9d}")
        print(f"{'':22s} {'':1s} {'':6s} true genus {r['true_genus']}, components {r['true_components']}; "
              f"ratio of mean distances (toposlice / shape-based): {r['ratio_mean']:.3f}")
    print("command: python benchmarks/surface_accuracy.py" + (f" --planes {args.planes}" if args.planes != "10,20,30" else "")
          + (f" --axes {args.axes}" if args.axes != "xyz" else ""))
    done = [r for r in rows if "error" not in r]
    if done:
        worst = max(done, key=lambda r: r["ratio_mean"])
        print(f"ratio of mean distances over {len(done)} cuts: {min(r['ratio_mean'] for r in done):.3f} to "
              f"{worst['ratio_mean']:.3f} (worst: {worst['mesh']} along {worst['axis']}, {worst['planes']} planes); "
              f"true genus in {sum(r['toposlice']['genus'] == r['true_genus'] for r in done)} of {len(done)} "
              f"(shape-based {sum(r['shape_based']['genus'] == r['true_genus'] for r in done)})")


if __name__ == "__main__":
    main()
