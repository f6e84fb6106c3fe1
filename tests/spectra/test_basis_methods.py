"""mallett2019, smits1999 and otsu2018 against colour-science, and their guarantees."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from specsource.errors import OptionError, SpecsourceWarning
from specsource.spectra import upsample, upsample_coefficients
from specsource.spectra._colorimetry import quiet_colour


@pytest.fixture(scope="module")
def rgb_random() -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.concatenate([rng.random((60, 3)), np.eye(3), np.ones((1, 3)), [[0.3, 0.3, 0.3]]])


def _linear_sd(colour, sd):
    sd = sd.copy()
    sd.interpolator = colour.LinearInterpolator
    return sd


# --------------------------------------------------------------------------
# Mallett & Yuksel 2019
# --------------------------------------------------------------------------
def test_mallett_equals_colour(colour, rgb_random):
    model = upsample_coefficients(rgb_random, "mallett2019", mode="reflectance")
    wl = model.basis_wavelengths_nm
    ref = [colour.recovery.RGB_to_sd_Mallett2019(c) for c in rgb_random]
    np.testing.assert_allclose(model.evaluate(wl), [r.values for r in ref], rtol=0, atol=1e-12)
    # between the samples: colour's SD with linear interpolation
    between = np.array([452.5, 601.0, 777.7])
    theirs = np.array([_linear_sd(colour, r)[between] for r in ref])
    np.testing.assert_allclose(model.evaluate(between), theirs, atol=1e-12)


def test_mallett_round_trip_and_bounds(harness, grid17, colorchecker_rgb):
    for rgb in (grid17, colorchecker_rgb):
        dE = harness.round_trip(upsample_coefficients(rgb, "mallett2019", mode="reflectance"), rgb)
        assert dE.max() <= 0.07  # emission is this times D65 (test_upsample_registry)
    s = upsample(grid17, "mallett2019", mode="reflectance", wavelengths_nm=np.arange(360.0, 831.0))
    assert s.min() >= 0.0
    assert s.max() <= 1.0 + 1e-8  # colour's basis sums to 1 + 6e-9 at one sample


def test_mallett_is_linear_and_srgb_only():
    rgb = np.array([[0.2, 0.5, 0.7]])
    np.testing.assert_allclose(
        upsample(1e6 * rgb, "mallett2019"), 1e6 * upsample(rgb, "mallett2019"), rtol=1e-12
    )
    with pytest.raises(OptionError, match="mallett2019 is defined for sRGB only"):
        upsample(rgb, "mallett2019", colourspace="Rec.2020")


# --------------------------------------------------------------------------
# Smits 1999
# --------------------------------------------------------------------------
def test_smits_equals_colour(colour, rgb_random):
    model = upsample_coefficients(rgb_random, "smits1999", mode="reflectance")
    ref = [colour.recovery.RGB_to_sd_Smits1999(c) for c in rgb_random]
    wl = model.basis_wavelengths_nm
    np.testing.assert_allclose(model.evaluate(wl), [r.values for r in ref], atol=1e-12)
    between = np.array([400.0, 500.0, 700.0])  # colour's Smits SDs interpolate linearly
    np.testing.assert_allclose(model.evaluate(between), [r[between] for r in ref], atol=1e-12)


def test_smits_reports_values_above_one(grid17):
    model = upsample_coefficients(grid17, "smits1999", mode="reflectance")
    native = model.evaluate(model.basis_wavelengths_nm)
    assert model.report.n_out_of_range == int(np.sum(native.max(-1) > 1))
    assert model.report.n_out_of_range > 0
    assert model.report.max_value == pytest.approx(native.max())


def test_smits_is_homogeneous_not_exact(harness, grid17):
    rgb = np.array([[0.2, 0.5, 0.7], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(
        upsample(1e5 * rgb, "smits1999"), 1e5 * upsample(rgb, "smits1999"), rtol=1e-12
    )
    assert np.all(upsample(rgb, "smits1999")[1] == 0)
    dE = harness.round_trip(upsample_coefficients(grid17, "smits1999", mode="reflectance"), grid17)
    assert 1.0 < dE.max() < 6.0  # legacy: not a round trip (research: 4.2)


# --------------------------------------------------------------------------
# Otsu 2018
# --------------------------------------------------------------------------
def test_otsu_equals_colour_unclipped(colour, harness, rgb_random):
    rgb = rgb_random[rgb_random.max(-1) > 0.05]  # away from the near-black warning
    model = upsample_coefficients(rgb, "otsu2018", mode="reflectance")
    with quiet_colour():
        ref = [colour.recovery.XYZ_to_sd_Otsu2018(x, clip=False) for x in harness.rgb_to_xyz(rgb)]
    np.testing.assert_allclose(
        model.evaluate(model.basis_wavelengths_nm), [r.values for r in ref], atol=1e-10
    )
    # the report counts what colour would have clipped
    native = model.evaluate(model.basis_wavelengths_nm)
    outside = (native.min(-1) < 0) | (native.max(-1) > 1)
    assert model.report.n_out_of_range == int(outside.sum()) > 0
    assert model.report.min_value == pytest.approx(native.min())


def test_otsu_round_trip_exact_at_its_integration(colour, harness, grid17):
    rgb = grid17[grid17.max(-1) >= 0.25]
    dE = harness.round_trip(upsample_coefficients(rgb, "otsu2018", mode="reflectance"), rgb)
    assert dE.max() < 0.5  # exact at 10 nm ASTM E308; the 1 nm reference differs a little


def test_otsu_refuses_emission_and_acescg():
    rgb = np.array([[0.4, 0.3, 0.2]])
    with pytest.raises(OptionError, match="reflectance method"):
        upsample(rgb, "otsu2018", mode="emission")
    with pytest.raises(OptionError, match="otsu2018 is defined for"):
        upsample(rgb, "otsu2018", mode="reflectance", colourspace="ACEScg")
    assert upsample(rgb, "otsu2018", mode="reflectance", colourspace="Rec.2020").shape == (1, 81)


def test_otsu_warns_near_black_and_zero_black():
    rgb = np.array([[0.0, 0.0, 0.0], [1e-5, 2e-5, 1e-5], [0.5, 0.4, 0.3]])
    with pytest.warns(SpecsourceWarning, match="1 pixels are darker"):
        model = upsample_coefficients(rgb, "otsu2018", mode="reflectance")
    assert model.report.n_near_black == 1
    assert np.all(model.evaluate()[0] == 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        upsample(rgb[2:], "otsu2018", mode="reflectance")
        upsample(rgb, "otsu2018", mode="reflectance", near_black_Y=0.0)


# --------------------------------------------------------------------------
# All three: a pixel's spectrum does not depend on the pixels evaluated with it
# --------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize(
    "method,mode",
    [("mallett2019", "emission"), ("smits1999", "reflectance"), ("otsu2018", "reflectance")],
)
def test_basis_spectra_of_any_subset_are_those_of_the_whole_image(method, mode, dtype, grid17):
    """BLAS rounds a row of ``weights @ basis`` differently by the number of rows; the
    spectra (and so the bytes of a range of rays) must not."""
    rgb = 0.05 + 0.9 * grid17[:1500]
    model = upsample_coefficients(rgb, method, mode=mode, dtype=dtype)
    wl = np.arange(380.0, 781.0, 5.0)
    whole = model.evaluate(wl)
    assert whole.dtype == dtype
    # the closed form in float64: Σ_k w_k B_k(λ), the basis interpolated linearly
    basis = np.stack(
        [[np.interp(wl, model.basis_wavelengths_nm, b) for b in ks] for ks in model.basis]
    )
    cl = np.zeros(len(rgb), int) if model.cluster is None else model.cluster
    ref = np.einsum("nk,nkm->nm", np.float64(model.weights), basis[cl])
    if model.illuminant is not None or model.radiance_scale != 1.0:
        ref = ref * model._factor(wl)
    tol = 4e-7 if dtype == np.float32 else 1e-14
    np.testing.assert_allclose(whole, ref, rtol=tol, atol=tol * np.abs(ref).max())
    rng = np.random.default_rng(3)
    lam = rng.uniform(380.0, 780.0, 4000)
    pix = rng.integers(0, len(rgb), 4000)
    pairs = model.evaluate_at(lam, pix)
    for n in (1, 2, 3, 7, 16, 333, 1499):
        sub = np.sort(rng.choice(len(rgb), n, replace=False))
        np.testing.assert_array_equal(model.evaluate(wl, index=sub), whole[sub])
        np.testing.assert_array_equal(model.evaluate_at(lam[:n], pix[:n]), pairs[:n])
    np.testing.assert_array_equal(model.evaluate(wl, index=slice(3, 900, 7)), whole[3:900:7])
    np.testing.assert_array_equal(model.evaluate(wl, index=slice(10, 20)), whole[10:20])
    # the pairs are the dense spectra where λ is a grid wavelength
    on = wl[rng.integers(0, wl.size, 4000)]
    np.testing.assert_allclose(
        model.evaluate_at(on, pix),
        whole[pix, np.searchsorted(wl, on)],
        rtol=tol,
        atol=tol * np.abs(ref).max(),
    )
