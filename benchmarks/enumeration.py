"""Benchmark of the topology engine (issue 2).

Prints, in one run:
- the time to count all 39 rows of the paper's Tables 1 and 2 (public API, exact integers);
- the time to stream every candidate of the 7-6, s=3 interspace (670,320) through the Rust
  iterator (no Python object per candidate);
- as a yardstick in the same run, numpy's argsort of 670,320 random float64;
- the peak resident memory of a fresh process that does only the streaming.

Each time is the best of --repeat runs. Usage:

    .venv/bin/python benchmarks/enumeration.py [--repeat N] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys

import numpy as np

import toposlice
from _timing import best_of
from toposlice import _core
from toposlice.topology.paper import TABLES

N_STREAM = 670_320
LOWER, UPPER, S = [-1] * 7, [-1] * 6, 3




def count_all_rows() -> None:
    rows = [r for t in TABLES.values() for r in t]
    assert len(rows) == 39
    for _, upper, lower, s, paper, _ in rows:
        if toposlice.count_candidates(lower, upper, singularities=s) != paper:
            raise SystemExit(f"wrong count for {upper}-{lower} s={s}")


def stream() -> None:
    n, _ = _core.stream_count(LOWER, UPPER, S)
    if n != N_STREAM:
        raise SystemExit(f"streamed {n} candidates, expected {N_STREAM}")


def peak_rss_of_streaming_process() -> float:
    code = (
        "import resource; from toposlice import _core; "
        f"n, _ = _core.stream_count({LOWER}, {UPPER}, {S}); assert n == {N_STREAM}; "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.strip()) / 1024.0  # ru_maxrss is in KiB on Linux


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()

    count_all_rows()  # warm-up (imports, first calls)
    stream()
    t_count = best_of(args.repeat, count_all_rows)
    t_stream = best_of(args.repeat, stream)
    rng = np.random.default_rng(0)
    data = rng.random(N_STREAM)
    t_argsort = best_of(args.repeat, lambda: np.argsort(data))
    rss = peak_rss_of_streaming_process()

    figures = {
        "count_all_rows_s": t_count,
        "stream_670320_s": t_stream,
        "argsort_670320_s": t_argsort,
        "peak_rss_mb": rss,
    }
    command = "python benchmarks/enumeration.py" + (f" --repeat {args.repeat}" if args.repeat != 7 else "")
    if args.json:
        print(json.dumps(figures))
        return
    print(f"toposlice {toposlice.__version__}, numpy {np.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}, best of {args.repeat}")
    print(f"count all 39 table rows          {t_count * 1e3:9.3f} ms   (target < 10 ms)")
    print(f"stream 670,320 candidates (7-6)  {t_stream * 1e3:9.3f} ms   (target < 50 ms)")
    print(f"numpy argsort of 670,320 float64 {t_argsort * 1e3:9.3f} ms")
    print(f"stream / argsort                 {t_stream / t_argsort:9.3f}      (target <= 1.0)")
    print(f"peak RSS of the streaming process {rss:8.1f} MB   (target < 100 MB)")
    print(f"command: {command}")


if __name__ == "__main__":
    main()
