"""Benchmark of ``toposlice batch`` on Dask: 8 jobs of the breast "Lt Lung" on a local cluster
of 1 worker against 2 workers, in one run (issue 14: target speed-up >= 1.8 on 2 cores).

Each cluster is started as ``--scheduler local`` starts its own (processes, one thread each,
the thread variables at 1) and warmed with one job, so that the figures are the jobs', not
the imports'; then the 8 jobs are timed with ``force=True`` (best of ``--runs``). The time
with the cluster's start, as the command pays it, is printed too.

    .venv/bin/python benchmarks/batch.py [--jobs 8] [--runs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import pathlib
import sys
import tempfile
import time

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def cluster(n):
    import dask
    import distributed

    from toposlice.batch import THREAD_VARIABLES

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        c = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                     dashboard_address=None, silence_logs=logging.ERROR,
                                     env={k: "1" for k in THREAD_VARIABLES})
    return c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=8)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not SHARED.exists():
        sys.exit(f"needs {SHARED}")
    from toposlice.batch import expand_jobs, run_batch

    jobs = expand_jobs([{"input": str(SHARED), "structure": "Lt Lung", "name": f"lung{n}"} for n in range(args.jobs)])
    warm = expand_jobs([{"input": str(SHARED), "structure": "Heart", "name": "warm"}])
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (1, 2):
            t0 = time.perf_counter()
            c = cluster(n)
            start = time.perf_counter() - t0
            try:
                for _ in range(n):  # every worker imports toposlice once
                    run_batch(warm, os.path.join(tmp, "warm"), scheduler=c.scheduler_address, force=True)
                best = None
                for _ in range(args.runs):
                    res = run_batch(jobs, os.path.join(tmp, f"w{n}"), scheduler=c.scheduler_address, force=True)
                    assert res.ok, [r.message for r in res.failed]
                    best = res.seconds if best is None else min(best, res.seconds)
                per_job = sorted(r.report["timings"]["total"] for r in res.results)
            finally:
                c.close()
            rows[n] = {"workers": n, "seconds": best, "cluster_start_seconds": start,
                       "median_job_seconds": per_job[len(per_job) // 2]}
        # the command as a user runs it, cluster start included
        for n in (1, 2):
            t0 = time.perf_counter()
            res = run_batch(jobs, os.path.join(tmp, f"cmd{n}"), scheduler="local", workers=n, force=True)
            rows[n]["with_start_seconds"] = time.perf_counter() - t0
    speedup = rows[1]["seconds"] / rows[2]["seconds"]
    cmd = "      .venv/bin/python benchmarks/batch.py" + (f" --jobs {args.jobs}" if args.jobs != 8 else "")
    if args.json:
        print(json.dumps({"rows": rows, "speedup": speedup, "jobs": args.jobs}))
        return
    print(f"{args.jobs} jobs of Lt Lung (load + automatic topology + build + checks + write), best of {args.runs}:")
    for n in (1, 2):
        r = rows[n]
        print(f"  {n} worker(s): {r['seconds']:.2f} s (median job {r['median_job_seconds']:.2f} s); "
              f"with the cluster's start, as the command runs: {r['with_start_seconds']:.2f} s")
    print(f"  speed-up 2 workers / 1: {speedup:.2f}x (target >= 1.8x); with the start: "
          f"{rows[1]['with_start_seconds'] / rows[2]['with_start_seconds']:.2f}x")
    print(f"  machine: {os.cpu_count()} cores")
    print(cmd)


if __name__ == "__main__":
    main()
