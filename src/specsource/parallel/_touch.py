"""A trivial cached kernel: calling it once initialises numba's CPU target (see warmup)."""

from __future__ import annotations

import numba

__all__ = ["touch"]


@numba.njit(cache=True, nogil=True)
def touch(x: int) -> int:  # pragma: no cover - compiled
    """``x + 1``, compiled."""
    return x + 1
