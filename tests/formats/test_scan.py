"""The writers' compiled scan and packing give the NumPy path's bits."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.formats import writer as writer_mod
from specsource.formats._scan import N_STATS, pack_table, scan_normalise
from specsource.formats.records import ray_tables
from specsource.rays import RayBatch


def _batch(n: int, seed: int = 0) -> RayBatch:
    rng = np.random.default_rng(seed)
    f = np.float32
    return RayBatch(
        x_mm=rng.normal(0, 1e3, n).astype(f),
        y_mm=rng.normal(0, 1e3, n).astype(f),
        z_mm=rng.normal(-1e4, 1, n).astype(f),
        l=rng.normal(0, 1, n).astype(f),
        m=rng.normal(0, 1, n).astype(f),
        n=rng.normal(0, 1, n).astype(f) + f(3),
        flux=rng.uniform(1e-12, 1e-3, n).astype(f),
        wavelength_nm=rng.uniform(380, 780, n).astype(f),
        row=np.zeros(n, np.int32),
        col=np.zeros(n, np.int32),
    )


def test_scan_renormalises_as_numpy_does() -> None:
    b = _batch(10_000)
    out = np.empty((3, len(b)), np.float32)
    stats = np.empty(N_STATS)
    assert scan_normalise(
        b.x_mm, b.y_mm, b.z_mm, b.l, b.m, b.n, b.flux, b.wavelength_nm, *out, stats
    )
    norm = np.sqrt(b.l * b.l + b.m * b.m + b.n * b.n)  # the NumPy path, float32
    for got, v in zip(out, (b.l, b.m, b.n), strict=True):
        assert got.tobytes() == (v / norm).tobytes()
    expect = [b.x_mm.min(), b.y_mm.min(), b.z_mm.min(), b.x_mm.max(), b.y_mm.max(),
              b.z_mm.max(), b.wavelength_nm.min(), b.wavelength_nm.max()]  # fmt: skip
    assert stats.tolist() == [float(v) for v in expect]


@pytest.mark.parametrize(
    ("field", "value"),
    [("flux", 0.0), ("flux", -1.0), ("flux", np.nan), ("flux", np.inf), ("x_mm", np.nan),
     ("z_mm", -np.inf), ("wavelength_nm", -1.0), ("wavelength_nm", np.inf), ("l", np.nan)],
)  # fmt: skip
def test_scan_leaves_bad_or_dropped_rays_to_numpy(field: str, value: float) -> None:
    b = _batch(100)
    getattr(b, field)[57] = value
    assert writer_mod._scan_fast(b) is None


def test_scan_refuses_a_zero_direction() -> None:
    b = _batch(100)
    b.l[3] = b.m[3] = b.n[3] = 0
    assert writer_mod._scan_fast(b) is None


@pytest.mark.parametrize("wavelength", [None, "nm", "um"])
def test_pack_table_matches_column_copies(wavelength: str | None) -> None:
    b = _batch(1000, seed=1)
    tables = list(ray_tables(b, wavelength, block=300))  # compiled: all float32
    cols = [b.x_mm, b.y_mm, b.z_mm, b.l, b.m, b.n, b.flux]
    if wavelength == "um":
        cols.append(b.wavelength_nm / np.float32(1000))
    elif wavelength == "nm":
        cols.append(b.wavelength_nm)
    expect = np.stack(cols, axis=1)
    got = np.concatenate(tables)
    assert [len(t) for t in tables] == [300, 300, 300, 100]
    assert got.dtype == np.float32 and got.tobytes() == expect.tobytes()


def test_pack_table_directly() -> None:
    b = _batch(10, seed=2)
    out = np.empty((4, 8), np.float32)
    pack_table(b.x_mm, b.y_mm, b.z_mm, b.l, b.m, b.n, b.flux, b.wavelength_nm, 6, 2, out)
    assert out[:, 0].tolist() == b.x_mm[6:].tolist()
    assert out[:, 7].tolist() == (b.wavelength_nm[6:] / np.float32(1000)).tolist()
