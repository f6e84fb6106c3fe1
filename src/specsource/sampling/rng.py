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

A spectral ray's five jitters come from one counter at a time (:func:`uniform5`): with
``z = mix(k₀ ⊕ c·φ)``, the words ``w₀ = mix(z + c) = h(k₀, c)``, ``w₁ = mix(z ⊕ k₁)`` and
``w₂ = mix(z ⊕ k₂)`` give five 32-bit uniforms (the halves of ``w₀`` and ``w₁``, the high
half of ``w₂``): four mixes instead of ten, and 2⁻³² is far finer than the float32 the
rays are written in.
"""

from __future__ import annotations

from enum import IntEnum

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.sampling.seed import resolve_seed

__all__ = [
    "Purpose",
    "hash64",
    "mix64",
    "mix64_int",
    "resolve_seed",
    "stream_key",
    "uniform",
    "uniform5",
    "uniforms",
    "uniforms5",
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


_2M32 = 1.0 / 4294967296.0


@nb.njit(cache=True, nogil=True, inline="always")
def uniform5(keys, c, five):  # pragma: no cover - compiled
    """Five uniforms in [0, 1) of 32 bits each for counter ``c`` and ``keys[0:3]`` (numba):
    the high and low halves of ``w₀ = h(keys[0], c)`` and of ``w₁ = mix(z ⊕ keys[1])``, and
    the high half of ``w₂ = mix(z ⊕ keys[2])`` (0.0 unless ``five``), ``z = mix(keys[0] ⊕
    c·φ)`` the inner mix of ``h``."""
    z = mix64(keys[0] ^ (c * np.uint64(_PHI)))
    w0 = mix64(z + c)
    w1 = mix64(z ^ keys[1])
    lo = np.uint64(0xFFFFFFFF)
    top = np.uint64(32)
    a = np.float64(w0 >> top) * _2M32
    b = np.float64(w0 & lo) * _2M32
    u1 = np.float64(w1 >> top) * _2M32
    u2 = np.float64(w1 & lo) * _2M32
    uw = np.float64(mix64(z ^ keys[2]) >> top) * _2M32 if five else 0.0
    return a, b, u1, u2, uw


@nb.njit(cache=True, nogil=True)
def _uniforms5(keys, counters, out):  # pragma: no cover
    for i in range(counters.size):
        a, b, u1, u2, uw = uniform5(keys, np.uint64(counters[i]), True)
        out[i, 0] = a
        out[i, 1] = b
        out[i, 2] = u1
        out[i, 3] = u2
        out[i, 4] = uw


def uniforms5(keys: np.ndarray, counters: np.ndarray) -> np.ndarray:
    """:func:`uniform5` of every counter (NumPy entry, for tests), ``(N, 5)`` float64."""
    c = np.ascontiguousarray(counters, dtype=np.uint64).reshape(-1)
    out = np.empty((c.size, 5))
    _uniforms5(np.ascontiguousarray(keys, np.uint64), c, out)
    return out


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
