"""File order (sampling/order.py): a uniform random permutation, deterministic, bounded memory."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from specsource.rays import RayBatch
from specsource.sampling import order


def keyed_batches(n: int, chunk: int, seed: int = 0):
    """Rays numbered 0..n-1 in generation order (number in ``row``), with uniform keys."""
    keys = np.random.default_rng(seed).random(n)
    for start in range(0, n, chunk):
        idx = np.arange(start, min(n, start + chunk))
        z = np.zeros(idx.size)
        batch = RayBatch(x_mm=z, y_mm=z, z_mm=z, l=z, m=z, n=z + 1, flux=z + 1, wavelength_nm=z + 550, row=idx, col=idx)
        yield batch, keys[idx]


def run(n: int, chunk: int, out_chunk: int = 1 << 20) -> np.ndarray:
    return np.concatenate(
        [b.row for b in order.shuffled(keyed_batches(n, chunk), n, seed=5, chunk_rays=out_chunk)]
    )


@pytest.mark.parametrize("bucket_rays", [order.BUCKET_RAYS, 1000])
def test_output_is_a_permutation_independent_of_chunking(monkeypatch, bucket_rays):
    monkeypatch.setattr(order, "BUCKET_RAYS", bucket_rays)
    a = run(10_000, 10_000)
    b = run(10_000, 333, out_chunk=777)
    np.testing.assert_array_equal(np.sort(a), np.arange(10_000))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, np.arange(10_000))


def test_temporary_buckets_are_removed(monkeypatch, tmp_path):
    monkeypatch.setattr(order, "BUCKET_RAYS", 500)
    out = list(order.shuffled(keyed_batches(3000, 700), 3000, seed=1, temp_dir=tmp_path))
    assert sum(len(b) for b in out) == 3000
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bucket_rays", [order.BUCKET_RAYS, 2000])
def test_any_prefix_is_an_unbiased_subsample(monkeypatch, bucket_rays):
    """Rays come in generation order (10 groups of 2000); the first 10 % of the file must hold
    the groups in proportion (chi-square), and the positions of each group must be uniform."""
    monkeypatch.setattr(order, "BUCKET_RAYS", bucket_rays)
    n = 20_000
    out = run(n, 4096)
    group = out // 2000
    prefix = np.bincount(group[: n // 10], minlength=10)
    assert stats.chisquare(prefix).pvalue > 1e-3
    # Each group's positions in the file are uniform over the file.
    for g in range(10):
        pos = np.flatnonzero(group == g) / n
        assert stats.kstest(pos, "uniform").pvalue > 1e-4
    # Without the shuffle the same test fails: the first 10 % would all be group 0.
    assert stats.chisquare(np.bincount((np.arange(n) // 2000)[: n // 10], minlength=10)).pvalue < 1e-10
