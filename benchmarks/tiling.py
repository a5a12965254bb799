"""Benchmark of the optimal band tiling (issue 5): two contours of m and n points (noisy
circles, offset; and a star against a turned ellipse), the exact minimal-area band by the
Rust core, best of --repeat, with the time per span (m n): constant when the cost grows as
m n. Also every band the build of the breast Lt Lung tiles (the bands and the repair's
alternatives, recorded during one build), all of them, best of --repeat.

    .venv/bin/python benchmarks/tiling.py [--repeat N] [--json] [--dump FILE]

``--dump FILE`` also writes those Lt Lung bands for the core's example (two lines a band, the
x y z values of each loop): ``cargo run --release -p toposlice-core --example tile_pairs -- FILE``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from _timing import best_of
from toposlice.mesh import tile


def contour(n, r, rng, shift=0.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rr = r * (1 + 0.05 * rng.standard_normal(n))
    return np.c_[shift + rr * np.cos(t), rr * np.sin(t)]


def lt_lung_bands() -> list:
    """The (lower, upper) point arrays of every band one build of the breast Lt Lung tiles
    (empty without the shared data)."""
    import pathlib

    import toposlice
    from toposlice import _core

    path = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"
    if not path.exists():
        return []
    seen = []
    real = _core.tile3

    class Recording:  # the build reaches the core through the module, so a stand-in records
        def __getattr__(self, name):
            return getattr(_core, name)

        @staticmethod
        def tile3(a, b):
            seen.append((np.array(a), np.array(b)))
            return real(a, b)

    import toposlice.mesh.parts as parts

    saved = parts._core
    parts._core = Recording()
    try:
        toposlice.reconstruct(toposlice.load(path, structure="Lt Lung"))
    finally:
        parts._core = saved
    return seen


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--dump", help="write the Lt Lung bands to this file (for examples/tile_pairs)")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    figures = {}
    sizes = {}
    for m, n in ((100, 100), (500, 500), (500, 2000), (2000, 2000)):
        p, q = contour(m, 50, rng), contour(n, 45, rng, 3.0)
        figures[f"tile_{m}x{n}_s"] = best_of(args.repeat, lambda: tile(p, 0.0, q, 2.5))
        sizes[f"tile_{m}x{n}_s"] = m * n
    # unlike shapes: a five-pointed star against an ellipse turned by 90 degrees
    for m, n in ((500, 500), (2000, 2000)):
        t = np.linspace(0, 2 * np.pi, m, endpoint=False)
        star = np.c_[np.cos(t), np.sin(t)] * (40 + 15 * np.cos(5 * t))[:, None]
        u = np.linspace(0, 2 * np.pi, n, endpoint=False) + np.pi / 2
        ell = np.c_[50 * np.cos(u), 20 * np.sin(u)]
        figures[f"tile_star{m}xellipse{n}_s"] = best_of(args.repeat, lambda: tile(star, 0.0, ell, 10.0))
        sizes[f"tile_star{m}xellipse{n}_s"] = m * n
    bands = lt_lung_bands()
    if bands and args.dump:
        with open(args.dump, "w") as fh:
            for a, b in bands:
                fh.write(" ".join(map(repr, a.ravel().tolist())) + "\n" + " ".join(map(repr, b.ravel().tolist())) + "\n")
    if bands:
        from toposlice import _core

        figures["lt_lung_bands_s"] = best_of(args.repeat, lambda: [_core.tile3(a, b) for a, b in bands])
        sizes["lt_lung_bands_s"] = sum(len(a) * len(b) for a, b in bands)
    if args.json:
        print(json.dumps(figures))
        return
    for k, v in figures.items():
        what = f"Lt Lung's {len(bands)} bands" if k == "lt_lung_bands_s" else f"{k[5:-2]} points"
        print(f"{what:>27s}: {v * 1e3:8.2f} ms, {v * 1e9 / sizes[k]:6.1f} ns per span")
    print("command: python benchmarks/tiling.py" + (f" --repeat {args.repeat}" if args.repeat != 5 else ""))


if __name__ == "__main__":
    main()
