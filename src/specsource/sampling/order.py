"""File order as a keyed bijection: any range of a ray file can be produced on its own.

Ray ``i`` of the file (``0 ≤ i < N``) is generation index ``g = π(i)``, ``π`` a
pseudo-random permutation of ``[0, N)`` keyed by ``(seed, frame)``:

* a *mixed-radix* Feistel network (:data:`FILE_ROUNDS` rounds) is a bijection of
  ``[0, 2ˢ·q)``, with ``b = ⌈log₂ N⌉``, ``s = ⌊b/2⌋`` and ``q = ⌈N/2ˢ⌉``: ``x = hi·2ˢ + lo``,
  even rounds add a keyed hash of ``lo`` (the SplitMix64 finaliser of ``lo`` XOR a round
  key, reduced to ``[0, q)`` by a multiply-shift) to ``hi`` modulo ``q``, odd rounds one of
  ``hi`` to ``lo`` modulo ``2ˢ``;
* *cycle walking* — apply it again while the value is ``≥ N`` — restricts it to a
  bijection of ``[0, N)``.  The domain exceeds ``N`` by less than ``2ˢ ≤ √(2N)``, so a
  walk is rare (6 % of the values at ``N = 150``, 0.03 % at ``N = 2.25·10⁶``; on ``[0, 2ᵇ)``
  it is up to half of them, and the mispredicted branches had cost more than the rounds).

No ray has to be seen before another is emitted, nothing is buffered or written to
temporary files, and since ``π`` is (to every statistical test we can run) a uniformly
random permutation, the first ``k`` rays of a file are a uniformly random ``k``-subset:
any prefix is an unbiased subsample.

:func:`stratum`, the stratified sampler's bijection of ``[0, n)`` keyed per pixel and
dimension, is the same construction with :data:`STRATUM_ROUNDS` rounds and the pixel as a
tweak in every round.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numba as nb
import numpy as np
from numba.cpython.unsafe.numbers import leading_zeros

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.parallel.threads import ordered_map
from specsource.rays import RayBatch
from specsource.sampling.rng import Purpose, mix64, stream_key

__all__ = [
    "FILE_ROUNDS",
    "STRATUM_ROUNDS",
    "FilePermutation",
    "feistel_pass",
    "feistel_walk",
    "in_file_order",
    "locality_order_into",
    "permute_range",
    "radix_setup",
    "stratum",
    "stratum_finish",
    "stratum_pass",
    "stratum_setup",
]

#: Feistel rounds of the file order.
FILE_ROUNDS = 6
#: Feistel rounds of the per-pixel stratum permutations.
STRATUM_ROUNDS = 4
#: Buckets of :func:`locality_order`.
LOCALITY_BUCKETS = 4096
#: Cells (pixels) above which a kernel visits its rays in :func:`locality_order`.
LOCALITY_CELLS = 1 << 16


@nb.njit(cache=True, nogil=True, inline="always")
def radix_setup(n):  # pragma: no cover
    """The digits of the bijection of ``[0, n)`` (numba): the low digit's bits
    ``s = ⌊⌈log₂ n⌉/2⌋`` and mask ``2ˢ − 1``, and the high digit's radix ``q = ⌈n/2ˢ⌉``
    (``n ≤ 1``: ``s = 0``, ``q = 1``)."""
    # ⌈log₂ n⌉ = 64 − (leading zeros of n − 1), without a loop.
    bits = np.int64(64) - np.int64(leading_zeros(np.uint64(max(np.int64(n), np.int64(1)) - 1)))
    s = bits // 2
    q = max((np.int64(n) + (np.int64(1) << s) - 1) >> s, np.int64(1))
    mask = (np.uint64(1) << np.uint64(s)) - np.uint64(1)
    return np.uint64(s), mask, np.uint64(q)


@nb.njit(cache=True, nogil=True, inline="always")
def feistel_pass(x, s, mask, q, tweak, keys, rounds):  # pragma: no cover
    """One application of ``rounds`` mixed-radix Feistel rounds to ``x = hi·2ˢ + lo``
    (``lo < 2ˢ``, ``hi < q``) (numba).  Even rounds add the SplitMix64 finaliser of
    ``(lo | tweak) ^ keys[r]``, reduced to ``[0, q)`` by a multiply-shift, to ``hi``
    modulo ``q``; odd rounds add that of ``(hi | tweak) ^ keys[r]`` to ``lo`` modulo
    ``2ˢ``.  Each round is a bijection of ``[0, 2ˢ·q)``.  With a compile-time ``rounds``
    LLVM unrolls the loop, so that several permutations of a ray are independent
    straight-line code that the processor overlaps."""
    lo = x & mask
    hi = x >> s
    for r in range(rounds):
        if r % 2 == 0:
            f = mix64((lo | tweak) ^ keys[r])
            hi += ((f >> np.uint64(32)) * q) >> np.uint64(32)
            hi = hi - q if hi >= q else hi
        else:
            f = mix64((hi | tweak) ^ keys[r])
            lo = (lo + f) & mask
    return (hi << s) | lo


@nb.njit(cache=True, nogil=True, inline="always")
def feistel_walk(i, n, s, mask, q, tweak, keys, rounds):  # pragma: no cover
    """``π(i)`` for the keyed bijection of ``[0, n)`` (numba): :func:`feistel_pass` of
    ``rounds`` rounds, applied again while the value is ``≥ n``.

    Parameters
    ----------
    i : uint64
        Index in ``[0, n)``.
    n : uint64
        Domain size.
    s, mask, q : uint64
        The digits, from :func:`radix_setup`.
    tweak : uint64
        Folded into every round (0, or e.g. a pixel index shifted above the digits' bits).
    keys : (R,) uint64 array
        Round keys, ``R ≥ rounds``.
    rounds : int
        A compile-time constant in the kernels (:data:`FILE_ROUNDS`, :data:`STRATUM_ROUNDS`),
        so that the rounds unroll.
    """
    x = feistel_pass(i, s, mask, q, tweak, keys, rounds)
    while x >= n:
        x = feistel_pass(x, s, mask, q, tweak, keys, rounds)
    return x


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_setup(n, pixel):  # pragma: no cover
    """The constants of the stratum permutations of a pixel's ``n`` samples (numba):
    :func:`radix_setup` and the tweak, the pixel index above the digits' 32 bits."""
    s, mask, q = radix_setup(n)
    return s, mask, q, np.uint64(pixel) << np.uint64(32)


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_pass(x, s, mask, q, tweak, keys):  # pragma: no cover
    """:func:`feistel_pass` with the :data:`STRATUM_ROUNDS` rounds of a stratum
    permutation, a compile-time count (numba)."""
    return feistel_pass(x, s, mask, q, tweak, keys, STRATUM_ROUNDS)


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_finish(x, n, s, mask, q, tweak, keys):  # pragma: no cover
    """Cycle walking after the first :func:`stratum_pass` ``x``: applied again while
    ``x ≥ n`` (numba)."""
    while x >= np.uint64(n):
        x = stratum_pass(x, s, mask, q, tweak, keys)
    return np.int64(x)


@nb.njit(cache=True, nogil=True, inline="always")
def stratum(k, n, keys, pixel):  # pragma: no cover
    """``σ(k)``: the stratum of sample ``k`` of a pixel's ``n``, a keyed bijection of
    ``[0, n)`` per pixel and dimension (numba): :func:`feistel_walk` with
    :data:`STRATUM_ROUNDS` rounds and the pixel as the tweak.

    Parameters
    ----------
    k, n : int64
        Sample index and count (``n < 2³²``).
    keys : (STRATUM_ROUNDS,) uint64 array
        The dimension's round keys.
    pixel : int64
        Flat pixel index (the tweak: every pixel gets its own permutation).
    """
    if n <= 1:
        return k
    s, mask, q, tweak = stratum_setup(n, pixel)
    return np.int64(
        feistel_walk(np.uint64(k), np.uint64(n), s, mask, q, tweak, keys, STRATUM_ROUNDS)
    )


@nb.njit(cache=True, nogil=True)
def locality_order(gen, n):  # pragma: no cover
    """The rays of a range sorted by the top bits of their generation index (a counting
    sort into ``LOCALITY_BUCKETS``): visiting them in this order makes the per-pixel
    look-ups of a large image nearly sequential.  Only the order of the work changes,
    never a result."""
    order = np.empty(gen.size, np.int64)
    locality_order_into(gen, n, order)
    return order


@nb.njit(cache=True, nogil=True)
def locality_order_into(gen, n, order):  # pragma: no cover
    """:func:`locality_order` into ``order[:gen.size]`` (a buffer the caller keeps)."""
    m = gen.size
    shift = np.uint64(0)
    while (np.uint64(n) >> shift) > np.uint64(LOCALITY_BUCKETS):
        shift += np.uint64(1)
    count = np.zeros(LOCALITY_BUCKETS + 2, np.int64)
    for j in range(m):
        count[np.int64(gen[j] >> shift) + 1] += 1
    for b in range(1, count.size):
        count[b] += count[b - 1]
    for j in range(m):
        b = np.int64(gen[j] >> shift)
        order[count[b]] = j
        count[b] += 1


def round_keys(seed: int, frame: int, purpose: int, dimension: int, rounds: int) -> np.ndarray:
    """Round keys of one keyed permutation, ``(rounds,)`` uint64."""
    base = stream_key(seed, frame, purpose, dimension)
    return np.array([stream_key(base, r, purpose, dimension) for r in range(rounds)], np.uint64)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _file_passes(start, m, s, mask, q, keys, out):  # pragma: no cover
    """``out[j]``: the first :func:`feistel_pass` of file position ``start + j``, ``j < m``:
    one loop without branches, which LLVM vectorises (eight 64-bit lanes with AVX-512)."""
    zero = np.uint64(0)
    for j in range(m):
        out[j] = feistel_pass(np.uint64(start + j), s, mask, q, zero, keys, FILE_ROUNDS)


@nb.njit(cache=True, nogil=True, inline="always")
def permute_range(start, stop, n, keys, out):  # pragma: no cover
    """``out[j] = π(start + j)`` for the file positions ``start:stop`` (numba):
    :func:`feistel_walk` of each, its first passes vectorised (:func:`_file_passes`), the
    rare cycle walks after."""
    s, mask, q = radix_setup(n)
    nn = np.uint64(n)
    zero = np.uint64(0)
    _file_passes(start, stop - start, s, mask, q, keys, out)
    for j in range(stop - start):
        x = out[j]
        while x >= nn:
            x = feistel_pass(x, s, mask, q, zero, keys, FILE_ROUNDS)
        out[j] = x


@dataclass(frozen=True, eq=False)
class FilePermutation:
    """The file order of ``n`` rays: file position → generation index.

    Attributes
    ----------
    n
        Rays in the file.
    keys : (FILE_ROUNDS,) ndarray of uint64
        Round keys, from ``(seed, frame)``.
    """

    n: int
    keys: np.ndarray

    @classmethod
    def of(cls, n: int, *, seed: int, frame: int = 0) -> FilePermutation:
        """The file order of a job's ``n`` rays."""
        return cls(int(n), round_keys(seed, frame, Purpose.ORDER, 0, FILE_ROUNDS))

    def generation_index(self, start: int, stop: int) -> np.ndarray:
        """``π(i)`` for file positions ``start ≤ i < stop``, ``(stop − start,)`` uint64."""
        if not 0 <= start <= stop <= self.n:
            raise ValueError(f"file positions {start}:{stop} outside 0:{self.n}")
        out = np.empty(stop - start, np.uint64)
        permute_range(start, stop, self.n, self.keys, out)
        return out


def in_file_order(
    produce: Callable[[tuple[int, int]], RayBatch],
    start: int,
    stop: int,
    *,
    chunk_rays: int,
    workers: int | None = None,
) -> Iterator[RayBatch]:
    """File positions ``start:stop`` in chunks of at most ``chunk_rays``, produced in parallel.

    Parameters
    ----------
    produce
        Makes the rays of one range ``(a, b)`` of the file (a pure function of the range).
    start, stop
        The file positions wanted.
    chunk_rays
        Most rays per batch.
    workers
        Threads (default: the usable cores); the batches do not depend on it.

    Yields
    ------
    RayBatch
        In file order.
    """
    step = max(1, int(chunk_rays))
    ranges = ((a, min(stop, a + step)) for a in range(start, stop, step))
    yield from ordered_map(produce, ranges, workers=workers)
