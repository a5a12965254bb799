"""The whole-stack topology on the real structure sets (issue 13): what the per-interspace
choice and the priced whole-stack choice make of each structure, and the surface
``reconstruct`` builds with its defaults.

For each structure: components, significant pieces (``stack_topology.significant_pieces``),
genus and short handles (``StackTopology.short_handles``) of the local choice (every price 0)
and of the whole-stack choice (the shipped ``PRICES``); then the built surface's components
(how many are solid pieces and how many the walls of cavities, ``MeshReport.cavities``),
genus, crossing pairs and seconds, and whether it was chosen again (a warning that the cheapest
choice's surface crossed itself).

    .venv/bin/python benchmarks/whole_stack_real.py
"""

from __future__ import annotations

import pathlib
import time

import toposlice
from toposlice.topology.stack_topology import PRICES, best_priced, significant_pieces

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct"
CASES = [
    ("dicompyler-breast-rtss.dcm", "Lt Lung"),
    ("dicompyler-breast-rtss.dcm", "Heart"),
    ("mirp-nsclc-lung1-001-rs.dcm", "Lung-Left"),
    ("mirp-nsclc-lung1-001-rs.dcm", "Lung-Right"),
    ("dicompyler-breast-rtss.dcm", "BODY"),
]
FREE = {k: 0.0 for k in PRICES}


def describe(stack, topo) -> str:
    return f"{topo.components} / {significant_pieces(stack, topo.choices)} / {topo.genus} ({topo.short_handles})"


def main() -> int:
    print(f"prices {PRICES}")
    print(f"{'structure':11s} {'local: comp / pieces / genus (short)':>38s} {'whole stack':>20s}   built")
    for name, structure in CASES:
        path = DATA / name
        if not path.exists():
            print(f"{structure}: {path} is missing")
            continue
        stack = toposlice.load(path, structure=structure)
        local = best_priced(stack, prices=FREE).topology
        auto = best_priced(stack).topology
        t0 = time.perf_counter()
        r = toposlice.reconstruct(stack)
        dt = time.perf_counter() - t0
        again = any("crossed itself" in w for w in r.warnings)
        print(f"{structure:11s} {describe(stack, local):>38s} {describe(stack, auto):>20s}   "
              f"{r.report.components} ({r.report.pieces} solid, {r.report.cavities} cavities) / {r.report.genus}, "
              f"{r.report.self_intersections} crossing pairs, {dt:.2f} s"
              + (", chosen again" if again else ""))
    print("command: .venv/bin/python benchmarks/whole_stack_real.py")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
