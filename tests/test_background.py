"""The background computation a job starts early: its value, or None when it failed."""

from __future__ import annotations

import threading

from specsource.parallel.background import Background


def test_the_result_is_the_function_s_value_computed_on_another_thread():
    seen = []

    def work():
        seen.append(threading.current_thread().name)
        return 42

    job = Background(work, name="probe")
    assert job.result() == 42 and job.result() == 42
    assert seen == ["probe"]


def test_a_failure_is_kept_from_the_caller_as_none():
    def fail():
        raise ValueError("not here")

    assert Background(fail).result() is None
