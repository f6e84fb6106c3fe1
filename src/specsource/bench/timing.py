"""Wall-clock timing shared by the speed benchmarks (:mod:`.decode_speed`, :mod:`.upsample_speed`)."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["best_time"]


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """The shortest wall-clock time of ``max(1, repeats)`` calls of ``fn``.

    Parameters
    ----------
    fn
        What to time; called with no arguments, its result ignored.
    repeats
        How many calls (at least one is made).

    Returns
    -------
    float
        Seconds (``time.perf_counter``) of the fastest call.
    """
    best = float("inf")
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best
