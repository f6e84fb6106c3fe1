"""One computation on a daemon thread, its result fetched later (or None if it failed).

A job uses it for work that needs only what is known early — the projected solid angle of
every pixel needs the geometry and the image size, not the pixels — so that it runs on the
core that linearising the image leaves idle (:meth:`specsource.job.Job.allocation`).  The
work must release the GIL (a ``nogil`` numba kernel) to run beside the main thread.  This
module imports nothing heavy.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

__all__ = ["Background"]

T = TypeVar("T")


class Background(Generic[T]):
    """``fn()`` started on a daemon thread.

    Parameters
    ----------
    fn
        The computation.  An exception it raises is kept from the caller: :meth:`result`
        then returns None, and the caller computes the value itself (where the error, if it
        is one, is raised with its usual message).
    name
        The thread's name.
    """

    def __init__(self, fn: Callable[[], T], *, name: str = "specsource-background") -> None:
        self._value: T | None = None
        self._thread = threading.Thread(target=self._run, args=(fn,), name=name, daemon=True)
        self._thread.start()

    def _run(self, fn: Callable[[], T]) -> None:
        try:
            self._value = fn()
        except Exception:  # the caller recomputes; see the class docstring
            self._value = None

    def result(self) -> T | None:
        """Wait for the computation; its value, or None if it raised."""
        self._thread.join()
        return self._value
