"""The interpreter-side thread pools: the core releases the interpreter while it works, so
jobs that are mostly core calls (rankings, blocks, bands) run on every core at once.

``thread_pool(name)`` is the process's pool ``name``, one thread a core (or
``RAYON_NUM_THREADS``, as on a batch worker), None for a single thread; ``in_parallel(jobs)``
runs callables on the "blocks" pool and returns their results in order. A job that is itself
on a pool thread runs its own jobs in its thread (waiting on the pool from inside it could
leave no thread to run them). The core's kernels called on a pool thread run on that
thread alone, not on rayon's pool as well (``_core.serial_on_this_thread``).
"""

from __future__ import annotations

import threading

__all__ = ["PARALLEL_BLOCKS", "thread_pool", "in_parallel", "in_background", "on_pool_thread"]

#: Fewer jobs than this are run in the calling thread (a rebuild after one change).
PARALLEL_BLOCKS = 4
_POOLS: dict = {}
_PREFIX = "toposlice-"


def thread_pool(name: str):
    """The process's thread pool ``name`` (one thread a core, or ``RAYON_NUM_THREADS`` when
    set, as on a batch worker), or None for a single thread."""
    from concurrent.futures import ThreadPoolExecutor

    from .limits import thread_count

    n = thread_count()
    if n < 2:
        return None
    if name not in _POOLS:
        from . import _core

        # (the pool runs one kernel a core: each kernel stays on its thread, see
        # toposlice_core::threads)
        _POOLS[name] = ThreadPoolExecutor(max_workers=n, thread_name_prefix=f"{_PREFIX}{name}",
                                          initializer=_core.serial_on_this_thread, initargs=(True,))
    return _POOLS[name]


def in_background(fn):
    """``fn()`` on a thread of its own while the caller goes on (a core call that releases the
    interpreter, beside the caller's Python): an object whose ``result()`` waits for it and
    gives it (or raises its error). Its kernels may use rayon's threads (the thread is not
    marked serial). In the calling thread when there is a single thread."""
    from concurrent.futures import Future, ThreadPoolExecutor

    from .limits import thread_count

    if thread_count() < 2:
        done: Future = Future()
        try:
            done.set_result(fn())
        except BaseException as e:  # (raised again by result(), as the thread's would be)
            done.set_exception(e)
        return done
    if "background" not in _POOLS:
        _POOLS["background"] = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{_PREFIX}background")
    return _POOLS["background"].submit(fn)


def on_pool_thread(name: str | None = None) -> bool:
    """Whether the calling thread is one of the pool ``name``'s (any pool's when None)."""
    return threading.current_thread().name.startswith(_PREFIX + (name or ""))


def in_parallel(jobs: list, done=None) -> list:
    """The results of ``jobs`` (callables), in order, on the "blocks" threads when there are
    enough of them; ``done(n)`` is called in this thread before the n-th result (from 0) is
    waited for. A job that raises stops the jobs not yet started; the error of the first job
    (in order) that raised is raised once the started ones end.

    Each thread of the pool takes the next job not yet taken until none is left (one task a
    thread, not one a job: a build hands the pool hundreds of short jobs)."""
    pool = thread_pool("blocks") if len(jobs) >= PARALLEL_BLOCKS and not on_pool_thread("blocks") else None
    if pool is None:
        out = []
        for n, job in enumerate(jobs):
            if done is not None:
                done(n)
            out.append(job())
        return out
    import itertools

    from .limits import thread_count

    n_jobs = len(jobs)
    results: list = [None] * n_jobs
    errors: list = [None] * n_jobs
    finished = [False] * n_jobs
    taken = itertools.count()  # (next() on it is atomic: the interpreter's lock holds around it)
    failed = [False]
    exited = [0]  # threads done taking jobs (none left, or a job failed)
    progress = threading.Condition() if done is not None else None

    def take_jobs():
        try:
            while not failed[0]:
                i = next(taken)
                if i >= n_jobs:
                    return
                try:
                    results[i] = jobs[i]()
                except BaseException as e:  # (raised again in the calling thread)
                    errors[i] = e
                    failed[0] = True
                if progress is not None:
                    with progress:
                        finished[i] = True
                        progress.notify_all()
        finally:
            if progress is not None:
                with progress:
                    exited[0] += 1
                    progress.notify_all()

    tasks = [pool.submit(take_jobs) for _ in range(min(thread_count(), n_jobs))]
    if progress is not None:
        for n in range(n_jobs):
            done(n)
            with progress:
                progress.wait_for(lambda n=n: finished[n] or exited[0] == len(tasks))
            if not finished[n] or errors[n] is not None:
                break
    for t in tasks:
        t.result()
    for e in errors:
        if e is not None:
            raise e
    return results
