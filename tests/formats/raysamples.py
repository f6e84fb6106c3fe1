"""Ray batches for the ray-file format tests (all generated in code; imported by the tests)."""

from __future__ import annotations

import numpy as np

from specsource.rays import RayBatch

#: The 3-ray example of research/formats.md §2 and §1.
EXAMPLE = {
    "x_mm": [0.0, 1.0, 0.0],
    "y_mm": [0.0, 0.0, 1.0],
    "z_mm": [0.0, 0.0, 0.0],
    "l": [0.0, 0.0, 0.0998],
    "m": [0.0, 0.0998, 0.0],
    "n": [1.0, 0.9950, 0.9950],
    "flux": [0.25, 0.50, 0.25],
    "wavelength_nm": [450.0, 550.0, 650.0],
}

#: One file name per writer variant: (name, format, has per-ray wavelengths).
VARIANTS = [
    ("rays.sdf", "zemax", True),
    ("rays.dat", "zemax", False),
    ("rays.txt", "tracepro", True),
    ("rays.npy", "npy", True),
]


def example_batch() -> RayBatch:
    """The spec's 3-ray example."""
    return RayBatch(**EXAMPLE)


def random_batch(
    n: int, seed: int = 0, *, wavelengths_nm: tuple[float, ...] = (550.0,)
) -> RayBatch:
    """``n`` rays with positive flux, unit directions and the given wavelengths."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.1
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return RayBatch(
        x_mm=rng.uniform(-50, 50, n),
        y_mm=rng.uniform(-50, 50, n),
        z_mm=np.full(n, 8.0),
        l=d[:, 0],
        m=d[:, 1],
        n=d[:, 2],
        flux=rng.uniform(1e-6, 1e-3, n),
        wavelength_nm=rng.choice(np.asarray(wavelengths_nm), n),
        row=rng.integers(0, 100, n),
        col=rng.integers(0, 150, n),
    )


def normalised(batch: RayBatch) -> RayBatch:
    """``batch`` with directions divided by their float32 norm (what every writer does)."""
    l, m, n = batch.l, batch.m, batch.n  # noqa: E741
    norm = np.sqrt(l * l + m * m + n * n)
    assert norm.dtype == np.float32
    records = batch.to_records()
    records["l"], records["m"], records["n"] = l / norm, m / norm, n / norm
    return RayBatch.from_records(records)
