"""Partition-free output (DESIGN.md §7): any range of the file alone, in any order, with any
chunk size or thread count, has the bytes of a serial run."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import specsource

EXAMPLE = Path(__file__).resolve().parents[2] / "data" / "examples" / "colorchecker.png"

CASES = {
    "rgb3": {"mode": "rgb3", "rays_per_pixel": 2},
    "continuous": {"rays": 7000},
    "bands": {"rays": 7000, "bands": 8},
    "random": {"rays": 7000, "bands": 5, "sampler": "random"},
}


def _bytes(batches) -> bytes:
    return b"".join(b.to_records().tobytes() for b in batches)


@pytest.mark.parametrize("case", sorted(CASES))
def test_ranges_out_of_order_concatenate_to_the_serial_file(case, monkeypatch):
    monkeypatch.setenv("SPECSOURCE_THREADS", "1")
    options = {"seed": 3, **CASES[case]}
    serial = specsource.plan(EXAMPLE, chunk_rays=1 << 20, **options)
    whole = _bytes(serial.rays())
    n = serial.n_rays
    assert len(whole) == n * 40 and n > 5000
    # Other chunk sizes and thread counts; ranges in reverse order on a fresh job each.
    monkeypatch.setenv("SPECSOURCE_THREADS", "3")
    job = specsource.plan(EXAMPLE, chunk_rays=613, **options)
    cuts = [0, 1, 999, 1000, 2345, n - 1, n]
    parts = {}
    for a, b in reversed(list(itertools.pairwise(cuts))):
        parts[a] = _bytes(job.rays(a, b))
    assert b"".join(parts[a] for a in sorted(parts)) == whole
    assert _bytes(job.rays()) == whole


def test_a_range_does_not_generate_the_rest(monkeypatch):
    """``Job.rays(a, b)`` asks the generator for that range only."""
    job = specsource.plan(EXAMPLE, rays=50_000, seed=1, chunk_rays=1000)
    asked = []
    real = job._generator.rays

    def spy(a: int, b: int):
        asked.append((a, b))
        return real(a, b)

    monkeypatch.setattr(job._generator, "rays", spy)
    got = sum(len(b) for b in job.rays(20_000, 22_500))
    assert got == 2500
    assert sum(b - a for a, b in asked) == 2500 and min(a for a, _ in asked) == 20_000


def test_rays_of_a_file_prefix_are_spread_over_the_image():
    """The first 1 % of the file draws from every part of the image in proportion."""
    job = specsource.plan(EXAMPLE, mode="rgb3", rays_per_pixel=20, seed=2)
    first = next(iter(job.rays(0, job.n_rays // 100)))
    counts = job.allocation.counts.sum(axis=2)
    nx = counts.shape[1]
    expected = np.array([counts[:, : nx // 2].sum(), counts[:, nx // 2 :].sum()], np.float64)
    observed = np.array([(first.col < nx // 2).sum(), (first.col >= nx // 2).sum()])
    from scipy import stats

    assert stats.chisquare(observed, expected / expected.sum() * observed.sum()).pvalue > 1e-3


@pytest.mark.parametrize("bands", [None, 8])
def test_tables_per_range_give_the_bytes_of_whole_image_tables(bands, monkeypatch):
    """Images whose per-pixel tables do not fit the budget build them per range: same rays,
    same colour report."""
    import specsource.sampling.spectral as spectral

    # continuous: mallett2019, whose CDFs are tables (jakob2019's are built per ray, no table)
    mode = {"bands": bands} if bands else {"method": "mallett2019"}
    options = {"rays": 6000, "seed": 4, "chunk_rays": 1000, **mode}
    cached = specsource.plan(EXAMPLE, **options)
    whole = _bytes(cached.rays())
    monkeypatch.setattr(spectral, "TABLE_BUDGET_BYTES", 0)
    job = specsource.plan(EXAMPLE, **options)
    assert not job._generator._cache
    assert _bytes(job.rays()) == whole
    monkeypatch.setattr(spectral, "RANGE_TABLE_RAYS", 333)  # a range's tables in steps
    job = specsource.plan(EXAMPLE, **options)
    assert _bytes(job.rays()) == whole
    if bands:
        assert job.allocation.match == cached.allocation.match
