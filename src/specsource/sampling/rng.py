"""Counter-based random numbers (``DESIGN.md`` §7).

Every random number of a job is a pure function of ``(seed, frame, purpose, dimension)`` —
folded into a 64-bit *key* by :func:`stream_key` — and of a *counter* (a ray's generation
index, a pixel index...).  There is no stream state: any ray can be drawn alone, in any
order, on any thread, and gets the same numbers.

The mixer is SplitMix64's finaliser (Stafford's "Mix13", the output function of Java's
``SplittableRandom``), applied twice::

    h(key, c) = mix(mix(key ⊕ (c·φ)) + c),      φ = 0x9E3779B97F4A7C15,
    u(key, c) = ⌊h / 2¹¹⌋ · 2⁻⁵³  ∈ [0, 1).

One round of ``mix(key + c·φ)`` is SplitMix64 itself (passes BigCrush as a stream); the
second round decorrelates streams whose keys differ by multiples of ``φ``.  The numba
versions (:func:`mix64`, :func:`hash64`, :func:`uniform`) run inside the generation kernels;
:func:`uniforms` is the same function for NumPy callers and tests.
"""

from __future__ import annotations

from enum import IntEnum

import numba as nb
import numpy as np

from specsource.sampling.seed import resolve_seed

__all__ = [
    "Purpose",
    "hash64",
    "mix64",
    "mix64_int",
    "resolve_seed",
    "stream_key",
    "uniform",
    "uniforms",
]

_M64 = (1 << 64) - 1
_PHI = 0x9E3779B97F4A7C15
_C1 = 0xBF58476D1CE4E5B9
_C2 = 0x94D049BB133111EB


class Purpose(IntEnum):
    """What a key is used for (part of the key, so that numbers never coincide)."""

    PIXEL_POINT = 0
    APERTURE_POINT = 1
    ORDER = 2
    WAVELENGTH = 3
    STRATUM = 4
    SYSTEMATIC = 5
    ACCEPT = 6
    RETRY = 7


def mix64_int(z: int) -> int:
    """SplitMix64's finaliser on a Python int (the same function as :func:`mix64`)."""
    z &= _M64
    z = ((z ^ (z >> 30)) * _C1) & _M64
    z = ((z ^ (z >> 27)) * _C2) & _M64
    return z ^ (z >> 31)


def stream_key(seed: int, frame: int, purpose: int, dimension: int = 0) -> int:
    """The 64-bit key of one purpose and dimension of a job's frame.

    Parameters
    ----------
    seed
        Job seed (any non-negative integer; folded 64 bits at a time).
    frame
        Video frame (0 for stills).
    purpose
        A :class:`Purpose`.
    dimension
        Which coordinate of that purpose (0, 1...).

    Returns
    -------
    int
        In ``[0, 2⁶⁴)``.
    """
    s = int(seed)
    if s < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed}")
    h = mix64_int(0x5EED ^ _PHI)
    while True:  # every 64-bit word of the seed, then its length
        h = mix64_int(h ^ (s & _M64)) + _PHI
        s >>= 64
        if s == 0:
            break
    for part in (int(frame), int(purpose), int(dimension)):
        h = mix64_int((h ^ (part & _M64)) + _PHI)
    return mix64_int(h)


@nb.njit(nb.uint64(nb.uint64), cache=True, nogil=True, inline="always")
def mix64(z):  # pragma: no cover - compiled
    """SplitMix64's finaliser (numba)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_C1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_C2)
    return z ^ (z >> np.uint64(31))


@nb.njit(nb.uint64(nb.uint64, nb.uint64), cache=True, nogil=True, inline="always")
def hash64(key, c):  # pragma: no cover - compiled
    """``mix(mix(key ⊕ c·φ) + c)`` (numba)."""
    return mix64(mix64(key ^ (c * np.uint64(_PHI))) + c)


@nb.njit(nb.float64(nb.uint64, nb.uint64), cache=True, nogil=True, inline="always")
def uniform(key, c):  # pragma: no cover - compiled
    """A uniform double in [0, 1) from ``hash64(key, c)`` (numba)."""
    return np.float64(hash64(key, c) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(cache=True, nogil=True)
def _uniforms(key, counters, out):  # pragma: no cover
    for i in range(counters.size):
        out[i] = uniform(key, np.uint64(counters[i]))


def uniforms(key: int, counters: np.ndarray) -> np.ndarray:
    """``u(key, c)`` for every counter ``c`` (NumPy entry to the kernels' generator).

    Parameters
    ----------
    key
        From :func:`stream_key`.
    counters : (N,) array_like of int
        Non-negative counters.

    Returns
    -------
    (N,) ndarray of float64
        Uniform in [0, 1).
    """
    c = np.ascontiguousarray(counters, dtype=np.uint64).reshape(-1)
    out = np.empty(c.size)
    _uniforms(np.uint64(key), c, out)
    return out
