"""File order and random numbers (sampling/order.py, rng.py, cells.py): a keyed bijection,
any prefix an unbiased subsample, counter-based uniforms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from specsource.sampling.cells import CellIndex
from specsource.sampling.order import FilePermutation
from specsource.sampling.rng import stream_key, uniforms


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


def test_cell_index_finds_every_ray_s_cell():
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, 5000) * (rng.random(5000) < 0.3)  # long runs of empty cells
    counts[-1] = 0
    index = CellIndex.of(counts)
    g = np.arange(index.n)
    np.testing.assert_array_equal(index.cell_of(g), np.repeat(np.arange(counts.size), counts))


@pytest.mark.slow  # compiles two test kernels (about 10 s); the goldens hold the bytes meanwhile
def test_the_stratum_passes_are_the_feistel_walk_and_the_five_dims_its_calls():
    """``stratum`` (a pass of the compile-time ``STRATUM_ROUNDS`` rounds, then cycle walking)
    is ``feistel_walk`` with the pixel as the tweak, and the spectral kernels' five
    interleaved dimensions are five ``stratum`` calls: ``(σ_d(k) + ξ_d)/n``."""
    import numba as nb

    from specsource.sampling.order import STRATUM_ROUNDS, feistel_walk, round_keys, stratum
    from specsource.sampling.rng import uniform
    from specsource.sampling.spectral import _dims

    @nb.njit
    def both(n, keys, pixel, out):
        bits = 0
        m = n - 1
        while m > 0:
            bits += 1
            m >>= 1
        for k in range(n):
            out[k, 0] = stratum(k, n, keys, pixel)
            out[k, 1] = feistel_walk(
                np.uint64(k), np.uint64(n), bits, keys, np.uint64(pixel) << np.uint64(32)
            )

    @nb.njit
    def dims(g, k, n, p, jitter, strata, out):
        out[0, :] = _dims(g, k, n, p, jitter, strata, True, True)
        for d in range(5):
            out[1, d] = (stratum(k, n, strata[d], p) + uniform(jitter[d], g)) / n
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
            for k in (0, n // 3, n - 1):
                got = np.empty((3, 5))
                dims(np.uint64(10 * k + 3), k, n, pixel, jitter, strata, got)
                np.testing.assert_array_equal(got[0], got[1])
                np.testing.assert_array_equal(got[2, :4], got[1, :4])
