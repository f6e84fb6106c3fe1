"""Order-preserving parallel map on threads, with a bounded window.

NumPy releases the GIL inside large array operations, so ray generation scales
over a few threads; results come back in submission order, and at most
``window`` results are pending at once (memory stays bounded).
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TypeVar

__all__ = ["default_workers", "ordered_map"]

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
