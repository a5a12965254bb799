"""The core's kernels of one build, replayed (issue 11): every call a build of a structure makes
to the heavy core functions (the morph parts, the signed distance fields, the band tilings,
the rankings and their continuation scores, the crossing checks, the Hermite refinement and
the mesh topology), recorded during one build on a fresh stack, then called again with the
same arguments, all of them in order, on one thread; best of --repeat per kernel. With the
interpreter's part of the build left out, these are the figures a change to a kernel moves.

    .venv/bin/python benchmarks/kernels.py [--structure "Lt Lung"] [--repeat 5] [--json]

The structure is read from the breast RTSTRUCT of ``../shared/data`` (``--file`` for another).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import sys
import time

import numpy as np

#: The core functions replayed, in the order printed.
KERNELS = ("morph_part", "signed_distance_grid", "tile3", "rank", "continuation", "self_intersections", "hermite_bands",
           "mesh_topology", "priced_programme")


def record(path, structure):
    """``{kernel: [(args, kwargs), ...]}``: the calls one build of ``structure`` (a fresh stack,
    after a warm-up build) makes, on one thread."""
    import toposlice
    try:  # (where the thread pools live; an older build has them in the pipeline)
        import toposlice.parallel as parallel
    except ImportError:
        import toposlice.mesh.pipeline as parallel
    from toposlice import _core

    toposlice.reconstruct(toposlice.load(path, structure=structure))
    kernels = [k for k in KERNELS if hasattr(_core, k)]  # (an older core may lack one)
    calls = {k: [] for k in kernels}
    real = {k: getattr(_core, k) for k in kernels}

    def recorder(name):
        def call(*a, **k):
            calls[name].append((a, k))
            return real[name](*a, **k)
        return call

    saved_blocks = parallel.PARALLEL_BLOCKS
    for k in kernels:
        setattr(_core, k, recorder(k))
    parallel.PARALLEL_BLOCKS = 10 ** 9  # (one thread: the calls in the order they were made)
    try:
        toposlice.reconstruct(toposlice.load(path, structure=structure))
    finally:
        for k in kernels:
            setattr(_core, k, real[k])
        parallel.PARALLEL_BLOCKS = saved_blocks
    return calls


def digest(results) -> str:
    """A hash of the kernels' results (arrays by their bytes), to compare two builds' answers."""
    h = hashlib.md5()

    def feed(x):
        if isinstance(x, np.ndarray):
            h.update(np.ascontiguousarray(x).tobytes())
        elif isinstance(x, dict):
            for k in sorted(x):
                h.update(str(k).encode())
                feed(x[k])
        elif isinstance(x, (list, tuple)):
            for y in x:
                feed(y)
        else:
            h.update(repr(x).encode())

    feed(results)
    return h.hexdigest()[:12]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", default=None, help="an RTSTRUCT (default: the shared breast set)")
    ap.add_argument("--structure", default="Lt Lung")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    path = pathlib.Path(args.file) if args.file else \
        pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"
    if not path.exists():
        print(f"{path}: no such file (the shared data is not here)", file=sys.stderr)
        sys.exit(2)
    from toposlice import _core

    calls = record(path, args.structure)
    figures = {}
    for name, todo in calls.items():
        fn = getattr(_core, name)
        best, out = float("inf"), None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = [fn(*a, **k) for a, k in todo]
            best = min(best, time.perf_counter() - t0)
        if name == "rank":  # (the search's node count may differ from run to run; the candidates do not)
            out = [r[:2] for r in out]
        if name == "tile3":  # (faces as an array, whichever form the core returns them in)
            out = [(c, np.asarray(f, dtype=np.int64).reshape(-1, 3)) for c, f in out]
        figures[name] = {"calls": len(todo), "ms": round(best * 1e3, 2), "results": digest(out)}
    cmd = "python benchmarks/kernels.py " + " ".join(sys.argv[1:])
    if args.json:
        print(json.dumps({"structure": args.structure, "kernels": figures, "command": cmd}))
        return
    print(f"{args.structure}: the core's kernels of one build, replayed on one thread, best of {args.repeat}")
    for name, f in figures.items():
        print(f"  {name:22s} {f['calls']:5d} calls {f['ms']:9.1f} ms   results {f['results']}")
    print(f"  {'total':22s} {sum(f['calls'] for f in figures.values()):5d} calls "
          f"{sum(f['ms'] for f in figures.values()):9.1f} ms")
    print(f"command: {cmd}")


if __name__ == "__main__":
    main()
