"""Numba's one-off start-up, run on a background thread while the image decodes.

The first compiled kernel a process calls — even one loaded from numba's cache — makes
numba initialise its CPU target (its typing and lowering registries, which import NumPy's
and SciPy's linear algebra): about half a second, all in Python, before the first pixel is
upsampled.  Decoding and linearising the image mostly run in OpenImageIO and NumPy without
the GIL, so :func:`start_warmup` imports numba and does that initialisation beside them,
by calling a trivial cached kernel (:mod:`specsource.parallel._touch`) on a daemon thread.
The thread imports only numba (whose imports never reach specsource) and that module, which
nothing else imports, so it cannot deadlock with the main thread's imports; nothing waits
for it, and a kernel called before it is done waits on numba's own locks.  This module
imports nothing heavy.
"""

from __future__ import annotations

import threading

__all__ = ["start_warmup"]

_STARTED = threading.Event()


def _run() -> None:
    try:
        from specsource.parallel._touch import touch

        touch(1)
    except Exception:  # pragma: no cover - a failed warm-up costs only its time
        pass


def start_warmup() -> threading.Thread | None:
    """Start numba's initialisation on a daemon thread, once per process.

    Returns
    -------
    threading.Thread or None
        The thread, or None when it was started before.
    """
    if _STARTED.is_set():
        return None
    _STARTED.set()
    thread = threading.Thread(target=_run, name="specsource-numba-warmup", daemon=True)
    thread.start()
    return thread
