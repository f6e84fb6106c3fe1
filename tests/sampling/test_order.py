"""File order and random numbers (sampling/order.py, rng.py, cells.py): a keyed bijection,
any prefix an unbiased subsample, counter-based uniforms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from specsource.sampling.cells import CellIndex
from specsource.sampling.order import FilePermutation
from specsource.sampling.rng import mix64_int, stream_key, uniforms, uniforms5


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4, 5, 17, 1000, 4096, 4097, 65_537])
def test_file_order_is_a_bijection(n):
    perm = FilePermutation.of(n, seed=5)
    g = perm.generation_index(0, n)
    np.testing.assert_array_equal(np.sort(g), np.arange(n, dtype=np.uint64))
    if n > 16:
        assert not np.array_equal(g, np.arange(n, dtype=np.uint64))


def test_file_order_ranges_are_slices_and_depend_on_seed_and_frame():
    n = 10_007
    perm = FilePermutation.of(n, seed=5)
    whole = perm.generation_index(0, n)
    np.testing.assert_array_equal(perm.generation_index(1234, 5678), whole[1234:5678])
    other = FilePermutation.of(n, seed=6).generation_index(0, n)
    frame = FilePermutation.of(n, seed=5, frame=1).generation_index(0, n)
    assert (whole != other).mean() > 0.99 and (whole != frame).mean() > 0.99


@pytest.mark.parametrize("n", [20_000, 16_384, 16_385])
def test_any_prefix_is_an_unbiased_subsample(n):
    """Rays in generation order come in 10 groups; the first 10 % of the file must hold the
    groups in proportion (chi-square) and each group's file positions must be uniform (KS)."""
    g = FilePermutation.of(n, seed=11).generation_index(0, n).astype(np.int64)
    group = g * 10 // n
    for fraction in (0.01, 0.1, 0.5):
        k = int(n * fraction)
        observed = np.bincount(group[:k], minlength=10)
        expected = np.bincount(np.arange(n) * 10 // n, minlength=10) * (k / n)
        assert stats.chisquare(observed, expected).pvalue > 1e-3
    for c in range(10):
        pos = np.flatnonzero(group == c) / n
        assert stats.kstest(pos, "uniform").pvalue > 1e-4
    # Neighbouring file positions are unrelated: no serial correlation of g.
    assert abs(np.corrcoef(g[:-1], g[1:])[0, 1]) < 4 / np.sqrt(n)


def test_prefix_mean_of_a_smooth_field_is_unbiased_over_seeds():
    """The mean of g/N over the first 100 of 10 000 rays, over 400 seeds: mean ½, and its
    spread that of a simple random sample without replacement."""
    n, k = 10_000, 100
    means = np.array(
        [
            FilePermutation.of(n, seed=s).generation_index(0, k).astype(np.float64).mean() / n
            for s in range(400)
        ]
    )
    sigma = np.sqrt(1 / 12 / k * (n - k) / (n - 1))
    assert abs(means.mean() - 0.5) < 4 * sigma / np.sqrt(means.size)
    assert 0.85 < means.std() / sigma < 1.15


def test_uniforms_are_uniform_independent_and_counter_based():
    key = stream_key(1, 0, 3)
    u = uniforms(key, np.arange(200_000))
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.01
    v = uniforms(stream_key(1, 0, 3, 1), np.arange(200_000))  # another dimension
    assert abs(np.corrcoef(u, v)[0, 1]) < 0.01
    np.testing.assert_array_equal(uniforms(key, np.array([7, 3, 150_000])), u[[7, 3, 150_000]])
    assert stream_key(1, 0, 3) != stream_key(2, 0, 3) != stream_key(1, 1, 3)
    assert stream_key(2**70 + 1, 0, 3) != stream_key(1, 0, 3)


def test_the_five_jitters_are_uniform_independent_and_counter_based():
    """``uniform5``: five 32-bit uniforms from one counter, each uniform (KS), pairwise and
    serially uncorrelated, the first the top 32 bits of ``uniform``'s hash."""
    keys = np.array([stream_key(4, 0, d) for d in range(5)], np.uint64)
    u = uniforms5(keys, np.arange(200_000))
    assert u.shape == (200_000, 5) and u.min() >= 0.0 and u.max() < 1.0
    for d in range(5):
        assert stats.kstest(u[:, d], "uniform").pvalue > 1e-3
        assert abs(np.corrcoef(u[:-1, d], u[1:, d])[0, 1]) < 0.01
        np.testing.assert_array_equal(u[:, d] * 2.0**32, np.floor(u[:, d] * 2.0**32))
    corr = np.corrcoef(u.T)
    assert np.abs(corr[np.triu_indices(5, 1)]).max() < 0.01
    # Joint uniformity of a pair: a 10 × 10 chi-square.
    cells = np.bincount((u[:, 1] * 10).astype(int) * 10 + (u[:, 3] * 10).astype(int), minlength=100)
    assert stats.chisquare(cells).pvalue > 1e-3
    top = np.floor(uniforms(int(keys[0]), np.arange(1000)) * 2.0**32) / 2.0**32
    np.testing.assert_array_equal(u[:1000, 0], top)
    np.testing.assert_array_equal(uniforms5(keys, np.array([7, 150_000])), u[[7, 150_000]])


def test_cell_index_finds_every_ray_s_cell():
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, 5000) * (rng.random(5000) < 0.3)  # long runs of empty cells
    counts[-1] = 0
    index = CellIndex.of(counts)
    g = np.arange(index.n)
    np.testing.assert_array_equal(index.cell_of(g), np.repeat(np.arange(counts.size), counts))


def _reference_pass(x: int, n: int, tweak: int, keys) -> int:
    """One pass of the mixed-radix Feistel network of sampling/order.py, in Python ints."""
    s = (n - 1).bit_length() // 2 if n > 1 else 0
    q = max((n + (1 << s) - 1) >> s, 1)
    lo, hi = x & ((1 << s) - 1), x >> s
    for r, key in enumerate(int(k) for k in keys):
        if r % 2 == 0:
            hi = (hi + (((mix64_int((lo | tweak) ^ key) >> 32) * q) >> 32)) % q
        else:
            lo = (lo + mix64_int((hi | tweak) ^ key)) & ((1 << s) - 1)
    return (hi << s) | lo


def _reference_walk(i: int, n: int, tweak: int, keys) -> tuple[int, int]:
    """``π(i)`` by the reference pass and cycle walking, and the number of passes."""
    x, passes = _reference_pass(i, n, tweak, keys), 1
    while x >= n:
        x, passes = _reference_pass(x, n, tweak, keys), passes + 1
    return x, passes


@pytest.mark.parametrize("n", [1, 2, 3, 5, 150, 1000, 4097, 2_250_000])
def test_the_file_order_is_the_mixed_radix_feistel_walk(n):
    """The compiled file order against the construction written out in Python ints: a
    mixed-radix Feistel network on ``[0, 2ˢ·q)`` (``s = ⌊⌈log₂ n⌉/2⌋``, ``q = ⌈n/2ˢ⌉``)
    with cycle walking.  The domain exceeds ``n`` by less than ``2ˢ ≤ √(2n)``, so walks
    are rare."""
    perm = FilePermutation.of(n, seed=21, frame=2)
    positions = sorted({0, n // 7, n // 2, n - 1} | set(range(min(n, 300))))
    got = perm.generation_index(0, n)[positions] if n < 10_000 else None
    walks = 0
    for i in positions:
        want, passes = _reference_walk(i, n, 0, perm.keys)
        walks += passes > 1
        value = got[positions.index(i)] if got is not None else perm.generation_index(i, i + 1)[0]
        assert int(value) == want
    s = (n - 1).bit_length() // 2 if n > 1 else 0
    excess = (((n + (1 << s) - 1) >> s) << s) - n
    assert excess < (1 << s) <= np.sqrt(2 * n)
    assert walks <= max(3, 3 * len(positions) * excess / (excess + n))


@pytest.mark.slow  # compiles three test kernels (about 10 s); the goldens hold the bytes meanwhile
def test_the_stratum_passes_are_the_feistel_walk_and_the_five_dims_its_calls():
    """``stratum`` (a pass of the compile-time ``STRATUM_ROUNDS`` rounds, then cycle walking)
    is the reference mixed-radix walk with the pixel as the tweak (and ``feistel_walk``
    with those keys), and the spectral kernels' five interleaved dimensions are five
    ``stratum`` calls: ``(σ_d(k) + ξ_d)/n`` with the jitters of ``uniform5``."""
    import numba as nb

    from specsource.sampling.order import (
        STRATUM_ROUNDS,
        feistel_walk,
        radix_setup,
        round_keys,
        stratum,
    )
    from specsource.sampling.rng import uniform5
    from specsource.sampling.spectral import _dims

    @nb.njit
    def both(n, keys, pixel, out):
        s, mask, q = radix_setup(n)
        for k in range(n):
            out[k, 0] = stratum(k, n, keys, pixel)
            out[k, 1] = feistel_walk(
                np.uint64(k),
                np.uint64(n),
                s,
                mask,
                q,
                np.uint64(pixel) << np.uint64(32),
                keys,
                STRATUM_ROUNDS,
            )

    @nb.njit
    def dims(g, k, n, p, jitter, strata, out):
        out[0, :] = _dims(g, k, n, p, jitter, strata, True, True)
        xi = uniform5(jitter, g, True)
        for d in range(5):
            out[1, d] = (stratum(k, n, strata[d], p) + xi[d]) / n
        a, b, u1, u2, _ = _dims(g, k, n, p, jitter, strata, True, False)
        out[2, 0], out[2, 1], out[2, 2], out[2, 3] = a, b, u1, u2

    strata = np.stack([round_keys(9, 0, 4, d, STRATUM_ROUNDS) for d in range(5)])
    jitter = np.array([stream_key(9, 0, 0, d) for d in range(5)], np.uint64)
    for n in (2, 3, 5, 64, 150, 1000, 4099):
        for pixel in (0, 7, 123_456):
            out = np.empty((n, 2), np.int64)
            both(n, strata[1], pixel, out)
            np.testing.assert_array_equal(out[:, 0], out[:, 1])
            assert sorted(out[:, 0].tolist()) == list(range(n))
            for k in (0, 1, n // 2, n - 1):
                assert out[k, 0] == _reference_walk(k, n, pixel << 32, strata[1])[0]
            for k in (0, n // 3, n - 1):
                got = np.empty((3, 5))
                dims(np.uint64(10 * k + 3), k, n, pixel, jitter, strata, got)
                np.testing.assert_array_equal(got[0], got[1])
                np.testing.assert_array_equal(got[2, :4], got[1, :4])


@pytest.mark.slow  # compiles a test kernel (about 5 s); the goldens hold the bytes meanwhile
def test_the_kernels_block_passes_give_the_dims_of_each_ray():
    """The kernels compute the dimensions of a block of rays at a time (``_block_dims``:
    vectorised loops across the rays, the cycle walks ray by ray): the values of ``_dims``
    ray by ray, for pixels of 1 to 4099 rays, in blocks cut anywhere, with and without
    the fifth dimension and the strata."""
    import numba as nb

    from specsource.sampling.order import STRATUM_ROUNDS, round_keys
    from specsource.sampling.spectral import (
        BLOCK_RAYS,
        _block_buffers,
        _block_dims,
        _dims,
    )

    @nb.njit
    def both(gen, pix, starts, jitter, strata, stratified, five, out):
        buf = _block_buffers()
        for j0 in range(0, gen.size, BLOCK_RAYS):
            _block_dims(gen, pix, starts, jitter, strata, stratified, five, j0, buf)
            for j in range(j0, min(gen.size, j0 + BLOCK_RAYS)):
                p = pix[j]
                k = np.int64(gen[j]) - starts[p]
                n = starts[p + 1] - starts[p]
                out[j, 0, :] = buf[8][:, j - j0]
                out[j, 1, :] = _dims(gen[j], k, n, p, jitter, strata, stratified, five)

    counts = np.array([1, 2, 3, 150, 1000, 4099, 5, 64])
    starts = np.concatenate([[0], np.cumsum(counts)])
    rng = np.random.default_rng(5)
    gen = rng.permutation(starts[-1]).astype(np.uint64)[:3001]  # 5 blocks, the last short
    pix = np.searchsorted(starts, gen.astype(np.int64), side="right") - 1
    strata = np.stack([round_keys(9, 0, 4, d, STRATUM_ROUNDS) for d in range(5)])
    jitter = np.array([stream_key(9, 0, 0, d) for d in range(5)], np.uint64)
    for stratified in (True, False):
        for five in (True, False):
            out = np.empty((gen.size, 2, 5))
            both(gen, pix, starts, jitter, strata, stratified, five, out)
            used = 5 if five else 4  # without the fifth, _dims's is unused (k/n, or 0)
            np.testing.assert_array_equal(out[:, 0, :used], out[:, 1, :used])
            assert np.all((out[:, 0, :used] >= 0) & (out[:, 0, :used] < 1))
