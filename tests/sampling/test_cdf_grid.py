"""Continuous mode's wavelength CDF: its grid and its density (sampling/spectral.py)."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.sampling import spectral
from specsource.sampling.spectral import CDF_FLOOR, CDF_STEP_NM, _cdf_rows


def test_cdf_is_trapezoid_masses_plus_a_uniform_floor() -> None:
    grid = np.array([380.0, 400.0, 450.0, 500.0])
    values = np.array([[1.0, 3.0, -2.0, 0.5]], np.float32)  # negative values count as 0
    out = np.empty((1, 4))
    _cdf_rows(values, grid, 0.01, out)
    v = np.maximum(values[0].astype(float), 0)
    masses = 0.5 * (v[1:] + v[:-1]) * np.diff(grid)
    total = masses.sum()
    masses = masses + 0.01 * total * np.diff(grid) / (grid[-1] - grid[0])
    expect = np.concatenate([[0.0], np.cumsum(masses) / masses.sum()])
    np.testing.assert_allclose(out[0], expect, rtol=1e-15, atol=1e-15)
    assert np.all(np.diff(out[0]) > 0)  # q > 0 in every cell, even where L = 0 at both ends


@pytest.mark.parametrize("bad", [0.0, np.nan])
def test_a_row_without_power_gets_a_uniform_density(bad: float) -> None:
    grid = np.linspace(400.0, 700.0, 7)
    out = np.empty((1, 7))
    _cdf_rows(np.full((1, 7), bad), grid, CDF_FLOOR, out)
    np.testing.assert_allclose(out[0], np.linspace(0, 1, 7), atol=1e-15)


def test_upsampled_spectra_use_the_coarse_grid_measured_ones_their_samples() -> None:
    class Smooth:
        pass

    class Measured:
        native_wavelengths_nm = np.array([500.0, 589.3, 601.0])

    def plan(model: object) -> spectral.SpectralPlan:
        return spectral.SpectralPlan(
            counts=np.ones((1, 1), np.int64), model=model, target_xyz=None,
            range_nm=(380.0, 780.0), bands=None, sampler="stratified", photometric=False,
            pixel_area_m2=1.0,
        )  # fmt: skip

    coarse = plan(Smooth()).cdf_grid_nm
    assert coarse[0] == 380.0 and coarse[-1] == 780.0
    np.testing.assert_allclose(np.diff(coarse), CDF_STEP_NM)
    fine = plan(Measured()).cdf_grid_nm
    assert 589.3 in fine and 601.0 in fine and fine.size == 401 + 1  # 589.3 is new


@pytest.mark.parametrize(("method", "bound"), [("jakob2019", 0.01), ("mallett2019", 0.025)])
def test_the_coarse_density_adds_under_a_percent_of_weight_variance(method: str, bound: float):
    # The weight L/q of a ray drawn from q has relative variance ∫L²/q dλ / (∫L dλ)² − 1
    # (0 for q ∝ L): computed at 0.25 nm for every colour of the 17³ grid.
    from specsource.spectra import upsample

    g = np.linspace(0.0, 1.0, 17)
    rgb = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)[1:]
    grid = np.arange(380.0, 780.0 + 1e-9, CDF_STEP_NM)
    cdf = np.empty((len(rgb), grid.size))
    _cdf_rows(upsample(rgb, method, wavelengths_nm=grid).astype(np.float64), grid, CDF_FLOOR, cdf)
    fine = np.arange(380.125, 780.0, 0.25)  # cell midpoints
    L = upsample(rgb, method, wavelengths_nm=fine).astype(np.float64)
    cell = ((fine - 380.0) // CDF_STEP_NM).astype(int)
    q = (np.diff(cdf, axis=1) / CDF_STEP_NM)[:, cell]
    excess = (L * L / q).sum(1) * 0.25 / (L.sum(1) * 0.25) ** 2 - 1.0
    assert excess.max() < bound, excess.max()
    assert excess.mean() < bound / 4


@pytest.mark.parametrize("illuminant", [None, "A"])
def test_the_generators_sigmoid_values_are_the_models(illuminant: str | None) -> None:
    # The compiled generator evaluates L_p(λ) itself (float64, the factor linear between
    # 1 nm nodes); the model's evaluate_at does it in float32.
    from specsource.spectra import upsample_coefficients

    rng = np.random.default_rng(3)
    rgb = rng.uniform(0.0, 1.0, (8, 9, 3)).astype(np.float32)
    kw = {"mode": "reflectance", "illuminant": illuminant} if illuminant else {}
    model = upsample_coefficients(
        rgb, "jakob2019", dtype=np.float32, white_luminance_cd_m2=100.0, **kw
    )
    inputs = spectral._sigmoid_inputs(model)
    assert inputs is not None
    coef, scale, factor = inputs
    pix = rng.integers(0, 72, 500)
    lam = rng.uniform(380.0, 780.0, 500)
    got = np.array(
        [spectral._sigmoid_value(coef, scale, factor, p, w) for p, w in zip(pix, lam, strict=True)]
    )
    want = model.evaluate_at(lam, pix).astype(np.float64)
    # float32's S(x) = ½ + x/(2√(1+x²)) loses relative precision where S is small (x ≪ 0)
    np.testing.assert_allclose(got, want, rtol=2e-6, atol=1e-6 * np.abs(want).max())
