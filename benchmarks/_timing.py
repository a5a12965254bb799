"""Shared helpers of the benchmark scripts."""

import time


def best_of(repeat: int, fn) -> float:
    """Best wall time of `repeat` calls of `fn`, in seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def best_with_result(repeat: int, fn, *, warm: bool = False):
    """``(best wall time of `repeat` calls of `fn`, in seconds, the last call's result)``; with
    ``warm``, one untimed call first."""
    if warm:
        fn()
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
