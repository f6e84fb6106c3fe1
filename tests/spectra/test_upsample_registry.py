"""The registry and dispatcher: methods, options, modes, inputs, shapes."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError, SpecsourceError
from specsource.spectra import (
    UPSAMPLE_METHODS,
    SpectralCoefficients,
    upsample,
    upsample_coefficients,
)

RGB = np.array([[0.2, 0.4, 0.1], [0.9, 0.1, 0.5]])


def test_registry_names():
    assert list(UPSAMPLE_METHODS) == ["jakob2019", "mallett2019", "otsu2018", "smits1999"]
    for name, spec in UPSAMPLE_METHODS.items():
        assert spec.name == name
        assert spec.summary
    with pytest.raises(TypeError):
        UPSAMPLE_METHODS["new"] = UPSAMPLE_METHODS["jakob2019"]  # read-only


def test_unknown_method_lists_valid_ones():
    with pytest.raises(OptionError) as e:
        upsample(RGB, "meng2015")
    assert e.value.option == "method"
    for name in UPSAMPLE_METHODS:
        assert name in str(e.value)


def test_unknown_option_lists_valid_ones():
    with pytest.raises(OptionError) as e:
        upsample(RGB, "jakob2019", refinement=1)
    assert e.value.option == "refinement"
    assert "refine" in str(e.value) and "table_size" in str(e.value)
    with pytest.raises(OptionError, match="its options are: none"):
        upsample(RGB, "mallett2019", refine=1)  # a jakob2019 option


def test_method_name_is_case_insensitive():
    np.testing.assert_array_equal(upsample(RGB, "Mallett2019"), upsample(RGB, "mallett2019"))


@pytest.mark.parametrize("method", list(UPSAMPLE_METHODS))
def test_every_method_runs_in_its_modes(method):
    spec = UPSAMPLE_METHODS[method]
    for mode in spec.modes:
        model = upsample_coefficients(RGB, method, mode=mode)
        assert isinstance(model, SpectralCoefficients)
        assert model.method == method and model.mode == mode
        assert model.report.n_pixels == 2
        s = model.evaluate()
        assert s.shape == (2, 81)
        assert np.all(np.isfinite(s))


def test_bad_inputs_rejected_with_counts():
    with pytest.raises(OptionError, match="mode"):
        upsample(RGB, mode="transmission")
    with pytest.raises(OptionError, match=r"\(\.\.\., 3\)"):
        upsample(np.ones((4, 4)))
    bad = RGB.copy()
    bad[0, 1] = np.nan
    with pytest.raises(OptionError, match="1 pixels have NaN"):
        upsample(bad)
    with pytest.raises(OptionError, match="negative"):
        upsample(-RGB)
    with pytest.raises(OptionError, match=r"above 1 \(max 1\.8\) in reflectance mode"):
        upsample(RGB * 2, mode="reflectance")
    with pytest.raises(OptionError, match="wavelengths_nm"):
        upsample(RGB, wavelengths_nm=[300.0, 550.0])
    with pytest.raises(OptionError, match="dtype"):
        upsample(RGB, dtype=np.int32)
    assert issubclass(OptionError, SpecsourceError)


def test_illuminant_and_units():
    wl = np.array([450.0, 550.0, 650.0])
    with pytest.raises(OptionError, match="illuminant"):
        upsample(RGB, illuminant="A")  # emission uses the space's white
    with pytest.raises(OptionError, match="white_luminance_cd_m2"):
        upsample(RGB, mode="reflectance", white_luminance_cd_m2=100.0)
    with pytest.raises(OptionError, match="white_luminance_cd_m2"):
        upsample(RGB, white_luminance_cd_m2=-1.0)
    rel = upsample(RGB, "mallett2019", wavelengths_nm=wl)
    absolute = upsample(RGB, "mallett2019", wavelengths_nm=wl, white_luminance_cd_m2=100.0)
    np.testing.assert_allclose(absolute, rel * 100.0 / 683.0, rtol=1e-14)
    refl = upsample(RGB, "mallett2019", mode="reflectance", wavelengths_nm=wl)
    under_a = upsample(RGB, "mallett2019", mode="reflectance", wavelengths_nm=wl, illuminant="A")
    from specsource.spectra import illuminant_spd

    np.testing.assert_allclose(under_a, refl * illuminant_spd("A", wl), rtol=1e-14)
    np.testing.assert_allclose(rel, refl * illuminant_spd("D65", wl), rtol=1e-14)


@pytest.mark.parametrize("method", list(UPSAMPLE_METHODS))
def test_shapes_and_dtypes(method):
    mode = UPSAMPLE_METHODS[method].modes[0]
    rgb = np.random.default_rng(0).random((4, 5, 3)).astype(np.float32)
    wl = np.linspace(380, 780, 9)
    s = upsample(rgb, method, mode=mode, wavelengths_nm=wl)
    assert s.shape == (4, 5, 9)
    assert s.dtype == np.float32
    s64 = upsample(rgb, method, mode=mode, wavelengths_nm=wl, dtype=np.float64)
    assert s64.dtype == np.float64
    np.testing.assert_allclose(s, s64, rtol=2e-5, atol=1e-6 * np.abs(s64).max())
    # one pixel, no pixel
    assert upsample(rgb[0, 0], method, mode=mode, wavelengths_nm=wl).shape == (9,)
    assert upsample(np.zeros((0, 3)), method, mode=mode, wavelengths_nm=wl).shape == (0, 9)


@pytest.mark.parametrize("method", list(UPSAMPLE_METHODS))
def test_chunked_and_per_ray_evaluation_agree(method):
    mode = UPSAMPLE_METHODS[method].modes[0]
    rng = np.random.default_rng(1)
    model = upsample_coefficients(rng.random((6, 3)) * 0.9 + 0.05, method, mode=mode)
    wl = np.linspace(360, 830, 48)
    full = model.evaluate(wl)
    np.testing.assert_allclose(model.evaluate(wl, index=[5, 0, 2]), full[[5, 0, 2]], rtol=1e-14)
    np.testing.assert_allclose(model.evaluate(wl, index=slice(1, 4)), full[1:4], rtol=1e-14)
    lam = rng.uniform(360, 830, 100)
    pix = rng.integers(0, 6, 100)
    ref = np.array([model.evaluate([lv], index=[p])[0, 0] for lv, p in zip(lam, pix, strict=True)])
    np.testing.assert_allclose(model.evaluate_at(lam, pix), ref, rtol=1e-12, atol=1e-15)
    with pytest.raises(OptionError, match="index"):
        model.evaluate(wl, index=[6])
