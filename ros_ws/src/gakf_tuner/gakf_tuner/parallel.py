"""Independent study cells spread over worker processes.

A cell of an offline study seeds its own generator, so it gives the same numbers in any
process: :func:`parallel_map` only changes the wall time, never a result (tested).
"""

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor


def default_jobs():
    """The CPUs this process may run on."""
    return len(os.sched_getaffinity(0))


def parallel_map(function, items, jobs):
    """``[function(item) for item in items]`` in order, on ``jobs`` worker processes (1: in
    this one). ``function`` must be picklable (a module-level function or a partial of one);
    workers are spawned, not forked, so they hold no copy of the caller's threads."""
    items = list(items)
    if jobs < 1:
        raise ValueError(f'jobs must be >= 1, got {jobs}')
    if jobs == 1 or len(items) <= 1:
        return [function(item) for item in items]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)),
                             mp_context=multiprocessing.get_context('spawn')) as pool:
        return list(pool.map(function, items))
