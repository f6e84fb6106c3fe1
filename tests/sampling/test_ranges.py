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


def _spectral_exr(path: Path) -> Path:
    """A 40 × 30 Fichet 2021 spectral EXR of smooth random spectra on 16 samples."""
    import OpenImageIO as oiio

    wl = np.linspace(380.0, 780.0, 16)
    rng = np.random.default_rng(2)
    base = rng.uniform(0.01, 1.0, (30, 40, 1)) * (
        1.0 + np.sin(wl / rng.uniform(30, 90, (30, 40, 1)))
    )
    spec = oiio.ImageSpec(40, 30, wl.size, "float")
    spec.channelnames = tuple(f"S0.{str(float(w)).replace('.', ',')}nm" for w in wl)
    spec.attribute("spectralLayoutVersion", "1.0")
    spec.attribute("emissiveUnits", "W.m^-2.sr^-1")
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(np.float32(base)) and out.close()
    return path


#: name → (options, measured input): every model whose per-pixel tables can be built per range
TABLE_CASES = {
    "mallett2019": ({"method": "mallett2019"}, False),  # jakob2019's CDFs are per ray: no table
    "smits1999": ({"method": "smits1999", "interpretation": "reflectance"}, False),
    "otsu2018": ({"method": "otsu2018", "interpretation": "reflectance"}, False),
    "bands": ({"bands": 8}, False),
    "measured": ({}, True),
    "measured-bands": ({"bands": 8}, True),
}


@pytest.mark.parametrize("case", sorted(TABLE_CASES))
def test_tables_per_range_give_the_bytes_of_whole_image_tables(case, monkeypatch, tmp_path):
    """Images whose per-pixel tables do not fit the budget build them per range: same rays,
    same colour report (the models' spectra of a pixel do not depend on the other pixels
    of a range)."""
    import specsource.sampling.spectral as spectral

    mode, measured = TABLE_CASES[case]
    bands = "bands" in mode
    image = _spectral_exr(tmp_path / "cube.exr") if measured else EXAMPLE
    options = {"rays": 6000, "seed": 4, "chunk_rays": 1000, **mode}
    cached = specsource.plan(image, **options)
    assert cached._generator._cache
    whole = _bytes(cached.rays())
    monkeypatch.setattr(spectral, "TABLE_BUDGET_BYTES", 0)
    job = specsource.plan(image, **options)
    assert not job._generator._cache
    assert _bytes(job.rays()) == whole
    monkeypatch.setattr(spectral, "RANGE_TABLE_RAYS", 333)  # a range's tables in steps
    job = specsource.plan(image, **options)
    assert _bytes(job.rays()) == whole
    if bands:
        assert job.allocation.match == cached.allocation.match


def test_each_thread_keeps_its_range_buffers_and_the_batches_are_its_own():
    """The spectral generator reuses a thread's scratch buffers from range to range (no
    page faults for them), never shares them between threads, and returns fresh records."""
    import threading

    job = specsource.plan(EXAMPLE, rays=4000, seed=3, chunk_rays=1000)
    gen = job._generator
    first = gen._scratch(1000)
    again = gen._scratch(700)
    assert all(np.shares_memory(a, b) for a, b in zip(first, again, strict=True))
    assert [len(a) for a in again] == [700] * len(again)
    other: list = []
    t = threading.Thread(target=lambda: other.append(gen._scratch(1000)))
    t.start()
    t.join()
    assert not any(np.shares_memory(a, b) for a, b in zip(first, other[0], strict=True))
    grown = gen._scratch(3000)  # a larger range: new buffers
    assert [len(a) for a in grown] == [3000] * len(grown)
    b1, b2 = gen.rays(0, 1000), gen.rays(1000, 2000)
    held = gen._scratch(1000)
    for name in ("x_mm", "flux", "wavelength_nm", "row"):
        assert not np.shares_memory(getattr(b1, name), getattr(b2, name))
        assert not any(np.shares_memory(getattr(b1, name), b) for b in held)
    assert _bytes([b1, b2]) == _bytes(specsource.plan(EXAMPLE, rays=4000, seed=3).rays(0, 2000))
