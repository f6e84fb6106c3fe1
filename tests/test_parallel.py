"""parallel/threads.py: ordered, bounded, exceptions propagate."""

from __future__ import annotations

import threading
import time

import pytest

from specsource.parallel.threads import ordered_map


@pytest.mark.parametrize("workers", [1, 2, 4])
def test_results_come_back_in_order(workers):
    def slow(i: int) -> int:
        time.sleep(0.001 * ((7 * i) % 5))
        return i * i

    assert list(ordered_map(slow, range(40), workers=workers)) == [i * i for i in range(40)]


def test_window_bounds_work_in_flight():
    live = 0
    peak = 0
    lock = threading.Lock()

    def work(i: int) -> int:
        nonlocal live, peak
        with lock:
            live += 1
            peak = max(peak, live)
        time.sleep(0.002)
        with lock:
            live -= 1
        return i

    consumed = []
    for r in ordered_map(work, range(30), workers=3, window=4):
        consumed.append(r)
    assert consumed == list(range(30))
    assert peak <= 3


def test_exceptions_propagate():
    def boom(i: int) -> int:
        if i == 5:
            raise ValueError("five")
        return i

    with pytest.raises(ValueError, match="five"):
        list(ordered_map(boom, range(10), workers=2))
