"""Issue 10 item 4: inputs that used to hang. Each must end in under 60 s with a result or exit 2;
the three speckled prostate labels must reconstruct in under 30 s each.

Run: .venv/bin/python benchmarks/hostile.py   (prints one row per input: seconds, exit code)
Each command runs once, cold (a fresh process: what a user waits for).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DATA = os.path.join(ROOT, "..", "shared", "data")
EXE = os.path.join(os.path.dirname(sys.executable), "toposlice")


def ring(cx, cy, r, n=24):
    return [[cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)] for k in range(n)]


def write_stack(path, slices):
    with open(path, "w") as f:
        json.dump({"format": "toposlice-contours", "version": 1, "units": "mm",
                   "slices": [{"z": z, "contours": cs} for z, cs in slices]}, f)


def inputs(tmp):
    grid = lambda n, dx=0.0: [ring(10 * (k % 6) + dx, 10 * (k // 6), 3.0) for k in range(n)]  # noqa: E731
    p30 = os.path.join(tmp, "thirty.json")
    write_stack(p30, [(0.0, grid(30)), (2.0, grid(30, 1.0))])
    nested = os.path.join(tmp, "nested.json")
    write_stack(nested, [(0.0, [ring(0, 0, 5 + 3 * k, 48) for k in range(12)]),
                         (2.0, [ring(0.5, 0, 5 + 3 * k, 48) for k in range(12)])])
    big = os.path.join(tmp, "million.json")
    write_stack(big, [(0.0, [ring(0, 0, 50, 1_000_000)]), (2.0, [ring(0, 0, 50, 64)])])
    many = os.path.join(tmp, "many.json")
    write_stack(many, [(0.0, [ring(3 * (k % 50), 3 * (k // 50), 1.0, 8) for k in range(2000)]),
                       (2.0, [ring(3 * (k % 50), 3 * (k // 50), 1.1, 8) for k in range(2000)])])
    bowel = os.path.join(tmp, "tangle.json")  # a bowel-like stack: loops that split and merge
    sl = []
    for i in range(40):
        n = 3 + (i * 7) % 6
        sl.append((2.0 * i, [ring(12 * k + 3 * math.sin(i + k), 4 * math.cos(0.3 * i + k), 3.5, 32) for k in range(n)]))
    write_stack(bowel, sl)
    out = os.path.join(tmp, "out.stl")
    prostate = os.path.join(DATA, "labels", "pyradiomics-prostate-phantom-label.nrrd")
    rows = [
        ("enumerate 30 vs 30 contours --top 1000000", ["enumerate", p30, "--top", "1000000"], 60),
        ("enumerate 30 vs 30 contours --top 100000", ["enumerate", p30, "--top", "100000"], 60),
        ("12 nested rings: enumerate", ["enumerate", nested], 60),
        ("12 nested rings: reconstruct", ["reconstruct", nested, "-o", out], 60),
        ("a contour of 10^6 points", ["reconstruct", big, "-o", out], 60),
        ("a slice of 2,000 contours", ["reconstruct", many, "-o", out], 60),
        ("--genus 0 on a 40-slice tangle", ["enumerate", bowel, "--genus", "0", "--components", "1"], 60),
        ("prostate info (no label)", ["info", prostate], 60),
        ("prostate info --label 8", ["info", prostate, "--label", "8"], 60),
    ]
    rows += [(f"prostate label {lab}: reconstruct", ["reconstruct", prostate, "--label", str(lab), "-o", out], 30)
             for lab in (1, 7, 8)]
    return rows


def main():
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'input':45s} {'seconds':>8s} {'exit':>4s} {'target':>7s}  last line")
        bad = 0
        for name, args, target in inputs(tmp):
            t = time.perf_counter()
            p = subprocess.run([EXE, *args], capture_output=True, text=True, timeout=600)
            dt = time.perf_counter() - t
            ok = dt < target and p.returncode in (0, 2)
            bad += not ok
            last = (p.stderr.strip().splitlines() or p.stdout.strip().splitlines() or [""])[-1][:90]
            print(f"{name:45s} {dt:8.2f} {p.returncode:>4d} {('<' + str(target)):>7s}  {'' if ok else 'MISSED '}{last}")
        print(f"command: {sys.executable} benchmarks/hostile.py")
        return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
