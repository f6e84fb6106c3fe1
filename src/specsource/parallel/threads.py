"""Order-preserving parallel map on threads, with a bounded window.

NumPy releases the GIL inside large array operations, so ray generation scales
over a few threads; results come back in submission order, and at most
``window`` results are pending at once (memory stays bounded).  :func:`map_ranges`
runs a GIL-free (``nogil``) compiled loop over fixed blocks of an index range.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TypeVar

__all__ = ["default_workers", "map_ranges", "ordered_map"]

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """Worker threads: the usable cores, at most 8 (``SPECSOURCE_THREADS`` overrides)."""
    env = os.environ.get("SPECSOURCE_THREADS")
    if env and env.isdigit() and int(env) > 0:
        return int(env)
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(8, cores))


def ordered_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    workers: int | None = None,
    window: int | None = None,
) -> Iterator[R]:
    """``map(fn, items)`` on a thread pool, yielding results in order.

    Parameters
    ----------
    fn
        The work function.
    items
        Inputs, consumed lazily.
    workers
        Threads (default :func:`default_workers`); 1 runs inline.
    window
        Most results in flight (default ``workers + 1``).
    """
    workers = default_workers() if workers is None else max(1, workers)
    if workers == 1:
        yield from map(fn, items)
        return
    window = workers + 1 if window is None else max(1, window)
    pending: deque[Future[R]] = deque()
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="specsource") as pool:
        try:
            for item in items:
                pending.append(pool.submit(fn, item))
                if len(pending) >= window:
                    yield pending.popleft().result()
            while pending:
                yield pending.popleft().result()
        finally:
            for f in pending:
                f.cancel()


def map_ranges(
    fn: Callable[[int, int], R], n: int, block: int, *, workers: int | None = None
) -> list[R]:
    """``[fn(a, min(a + block, n)) for a in range(0, n, block)]``, the blocks on threads.

    The blocks are the same whatever the number of threads, so a result that is a
    function of its block alone does not depend on it.  A single block (or one worker)
    runs inline.

    Parameters
    ----------
    fn
        Work on ``[start, stop)``; it should release the GIL (a ``nogil`` numba kernel,
        large NumPy operations) for the threads to run at once.
    n
        Length of the range.
    block
        Indices per block (≥ 1).
    workers
        Threads (default :func:`default_workers`).

    Returns
    -------
    list
        One result per block, in order.
    """
    starts = range(0, n, max(1, int(block)))
    workers = default_workers() if workers is None else max(1, workers)
    if len(starts) <= 1 or workers == 1:
        return [fn(a, min(a + block, n)) for a in starts]
    with ThreadPoolExecutor(
        max_workers=min(workers, len(starts)), thread_name_prefix="specsource"
    ) as pool:
        futures = [pool.submit(fn, a, min(a + block, n)) for a in starts]
        return [f.result() for f in futures]
