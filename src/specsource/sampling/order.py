"""File order as a keyed bijection: any range of a ray file can be produced on its own.

Ray ``i`` of the file (``0 ≤ i < N``) is generation index ``g = π(i)``, ``π`` a
pseudo-random permutation of ``[0, N)`` keyed by ``(seed, frame)``:

* a Feistel network on ``b = ⌈log₂ N⌉`` bits (halves of ``⌊b/2⌋`` and ``⌈b/2⌉`` bits,
  alternating, :data:`FILE_ROUNDS` rounds, round function the SplitMix64 finaliser of
  the half XOR a round key) is a bijection of ``[0, 2ᵇ)``;
* *cycle walking* — apply it again while the value is ``≥ N`` — restricts it to a
  bijection of ``[0, N)`` (fewer than two applications on average, since ``2ᵇ < 2N``).

No ray has to be seen before another is emitted, nothing is buffered or written to
temporary files, and since ``π`` is (to every statistical test we can run) a uniformly
random permutation, the first ``k`` rays of a file are a uniformly random ``k``-subset:
any prefix is an unbiased subsample.

:func:`stratum` is the same construction on ``[0, n)`` for the stratified sampler, keyed
per pixel and dimension (:data:`STRATUM_ROUNDS` rounds).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numba as nb
import numpy as np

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
    "permute_range",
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


def _bits(n: int) -> int:
    """``⌈log₂ n⌉`` (0 for ``n ≤ 1``)."""
    return max(0, int(n - 1).bit_length())


@nb.njit(cache=True, nogil=True, inline="always")
def feistel_walk(i, n, bits, keys, tweak):  # pragma: no cover
    """``π(i)`` for the keyed bijection of ``[0, n)`` (numba).

    Parameters
    ----------
    i : uint64
        Index in ``[0, n)``.
    n : uint64
        Domain size.
    bits : int64
        ``⌈log₂ n⌉``.
    keys : (R,) uint64 array
        Round keys (``R`` even).
    tweak : uint64
        Folded into every round (0, or e.g. a pixel index shifted above the half's bits).
    """
    u = bits // 2
    v = np.uint64(bits - u)
    mask_u = (np.uint64(1) << np.uint64(u)) - np.uint64(1)
    mask_v = (np.uint64(1) << v) - np.uint64(1)
    x = i
    while True:
        x = feistel_pass(x, v, mask_u, mask_v, tweak, keys, keys.size)
        if x < n:
            return x


@nb.njit(cache=True, nogil=True, inline="always")
def feistel_pass(x, v, mask_u, mask_v, tweak, keys, rounds):  # pragma: no cover
    """One application of ``rounds`` Feistel rounds to ``x`` (halves ``x >> v`` and
    ``x & mask_v``; round ``r`` XORs the SplitMix64 finaliser of the other half, the tweak
    and ``keys[r]`` into one half) (numba).  With a compile-time ``rounds`` (the strata's
    :data:`STRATUM_ROUNDS`) LLVM unrolls the loop, so that several permutations of a ray
    are independent straight-line code the processor overlaps."""
    a = x >> v
    b = x & mask_v
    for r in range(rounds):
        f = mix64((b | tweak) ^ keys[r])
        if r % 2 == 0:
            c = a ^ (f & mask_u)
        else:
            c = a ^ (f & mask_v)
        a = b
        b = c
    return (a << v) | b


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_setup(n, pixel):  # pragma: no cover
    """The constants of the stratum permutations of a pixel's ``n ≥ 2`` samples: the low
    half's width ``v`` and the masks of the halves for ``b = ⌈log₂ n⌉`` bits, and the
    tweak (the pixel index above the halves' bits) (numba)."""
    bits = np.int64(0)
    m = n - 1
    while m > 0:
        bits += 1
        m >>= 1
    u = bits // 2
    v = bits - u
    mask_u = (np.uint64(1) << np.uint64(u)) - np.uint64(1)
    mask_v = (np.uint64(1) << np.uint64(v)) - np.uint64(1)
    return np.uint64(v), mask_u, mask_v, np.uint64(pixel) << np.uint64(32)


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_pass(x, v, mask_u, mask_v, tweak, keys):  # pragma: no cover
    """:func:`feistel_pass` with the :data:`STRATUM_ROUNDS` rounds of a stratum
    permutation (numba)."""
    return feistel_pass(x, v, mask_u, mask_v, tweak, keys, STRATUM_ROUNDS)


@nb.njit(cache=True, nogil=True, inline="always")
def stratum_finish(x, n, v, mask_u, mask_v, tweak, keys):  # pragma: no cover
    """Cycle walking after the first :func:`stratum_pass` ``x``: applied again while
    ``x ≥ n`` (numba)."""
    while x >= np.uint64(n):
        x = stratum_pass(x, v, mask_u, mask_v, tweak, keys)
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
    v, mask_u, mask_v, tweak = stratum_setup(n, pixel)
    x = stratum_pass(np.uint64(k), v, mask_u, mask_v, tweak, keys)
    return stratum_finish(x, n, v, mask_u, mask_v, tweak, keys)


@nb.njit(cache=True, nogil=True)
def locality_order(gen, n):  # pragma: no cover
    """The rays of a range sorted by the top bits of their generation index (a counting
    sort into ``LOCALITY_BUCKETS``): visiting them in this order makes the per-pixel
    look-ups of a large image nearly sequential.  Only the order of the work changes,
    never a result."""
    m = gen.size
    shift = np.uint64(0)
    while (np.uint64(n) >> shift) > np.uint64(LOCALITY_BUCKETS):
        shift += np.uint64(1)
    count = np.zeros(LOCALITY_BUCKETS + 2, np.int64)
    for j in range(m):
        count[np.int64(gen[j] >> shift) + 1] += 1
    for b in range(1, count.size):
        count[b] += count[b - 1]
    order = np.empty(m, np.int64)
    for j in range(m):
        b = np.int64(gen[j] >> shift)
        order[count[b]] = j
        count[b] += 1
    return order


def round_keys(seed: int, frame: int, purpose: int, dimension: int, rounds: int) -> np.ndarray:
    """Round keys of one keyed permutation, ``(rounds,)`` uint64."""
    base = stream_key(seed, frame, purpose, dimension)
    return np.array([stream_key(base, r, purpose, dimension) for r in range(rounds)], np.uint64)


@nb.njit(cache=True, nogil=True, inline="always")
def permute_range(start, stop, n, bits, keys, out):  # pragma: no cover
    """``out[j] = π(start + j)`` for the file positions ``start:stop`` (numba)."""
    for j in range(stop - start):
        out[j] = feistel_walk(np.uint64(start + j), np.uint64(n), bits, keys, np.uint64(0))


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

    @property
    def bits(self) -> int:
        """``⌈log₂ n⌉``."""
        return _bits(self.n)

    def generation_index(self, start: int, stop: int) -> np.ndarray:
        """``π(i)`` for file positions ``start ≤ i < stop``, ``(stop − start,)`` uint64."""
        if not 0 <= start <= stop <= self.n:
            raise ValueError(f"file positions {start}:{stop} outside 0:{self.n}")
        out = np.empty(stop - start, np.uint64)
        permute_range(start, stop, self.n, self.bits, self.keys, out)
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
