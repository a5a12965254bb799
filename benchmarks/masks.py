"""Masks on a CT's grid (issue 14 item 3: under 1 s at the CT's own grid).

- The IBSI sarcoma (``ibsi-sts013-ct-rs.dcm``) on the grid of its reference mask, which is the
  CT's grid (252 x 215 x 114 voxels of 0.98 x 0.98 x 3.27 mm): time of the mask alone and of
  ``reconstruct --mask --reference`` as a whole, and agreement with the reference mask.
- The breast Lt Lung, Heart and BODY on a planning CT's grid (no CT comes with the plan: 512 x
  512 over a 50 cm field, one image on each contour plane, 10 more): time and volume against
  the planning system's.

Best of 5, warm.

    .venv/bin/python benchmarks/masks.py
"""

from __future__ import annotations

import pathlib

import numpy as np

import toposlice
from _timing import best_with_result
from toposlice.io.reference import read_grid
from toposlice.mesh.voxelize import ImageGrid

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct"


def best(fn, n=5):
    return best_with_result(n, fn)


def main():
    import nibabel as nib

    ref_path = SHARED / "ibsi-sts013-ct-mask.nii.gz"
    grid = read_grid(ref_path)
    st = toposlice.load(SHARED / "ibsi-sts013-ct-rs.dcm", structure="GTV_Mass_CT")
    r = toposlice.reconstruct(st)
    t, m = best(lambda: r.mask_on(grid))
    ref = np.asarray(nib.load(ref_path).dataobj) > 0
    dice = 2 * (m & ref).sum() / (m.sum() + ref.sum())
    print(f"IBSI GTV on its CT grid {grid.shape}: mask {1e3 * t:.1f} ms; {int((m != ref).sum())} voxels differ from "
          f"the reference mask of {int(ref.sum())} (Dice {dice:.6f}); volume {m.sum() * grid.voxel_volume / 1000:.2f} cc "
          f"vs {ref.sum() * grid.voxel_volume / 1000:.2f} cc")
    for name, planning in (("Lt Lung", 2008.95), ("Heart", 437.46), ("BODY", 13944.42)):
        st = toposlice.load(SHARED / "dicompyler-breast-rtss.dcm", structure=name)
        r = toposlice.reconstruct(st)
        z = st.z
        dz = float(np.median(np.diff(z)))
        c = 0.5 * (r.vertices.min(axis=0) + r.vertices.max(axis=0))
        g = ImageGrid(origin=(c[0] - 250, c[1] - 250, z[0] - 5 * dz), spacing=(500 / 512, 500 / 512, dz),
                      direction=np.eye(3), shape=(512, 512, len(z) + 10))
        t, m = best(lambda: r.mask_on(g))
        vol = m.sum() * g.voxel_volume / 1000
        print(f"{name} on a 512 x 512 x {g.shape[2]} CT grid: mask {1e3 * t:.1f} ms; {vol:.2f} cc vs planning "
              f"{planning} cc ({100 * (vol / planning - 1):+.2f}%); mesh {r.volume / 1000:.2f} cc")
    print("      .venv/bin/python benchmarks/masks.py")


if __name__ == "__main__":
    main()
