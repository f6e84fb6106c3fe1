"""Spectral RMSE against the measured ColorChecker, and the bench scene."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.bench.scene import (
    SATURATED,
    colorchecker_linear_srgb,
    colorchecker_reflectances,
    patch_names,
    scene_code_values,
)
from specsource.bench.spectral_error import colorchecker_rmse


def test_rgb3_has_no_spectrum():
    assert colorchecker_rmse(None, None, rgb3=True) is None
    assert colorchecker_rmse("jakob2019", 8, rgb3=True) is None


def test_continuous_rmse_is_the_mean_patch_rmse_of_the_upsampled_reflectances():
    from specsource.spectra import upsample

    wl = np.arange(380.0, 781.0, 5.0)
    s = upsample(colorchecker_linear_srgb(), "mallett2019", mode="reflectance", wavelengths_nm=wl)
    r = colorchecker_reflectances(wl)
    want = np.mean(np.sqrt(np.mean((s - r) ** 2, axis=1)))
    assert colorchecker_rmse("mallett2019", None) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize(
    ("method", "documented"),
    [
        # jakob2019's reflectance needs the 64³ table: built on first use (~20 s) unless cached
        pytest.param("jakob2019", 0.112, marks=pytest.mark.slow),
        ("mallett2019", 0.116),
        ("otsu2018", 0.045),
        ("smits1999", 0.086),
    ],
)
def test_rmse_agrees_with_docs_spectra(method, documented):
    """docs/spectra.md measured these (1 nm); the bench samples the measured 5 nm points."""
    assert colorchecker_rmse(method, None) == pytest.approx(documented, abs=0.003)


def test_one_band_is_the_flat_mean():
    """With one band the rays carry only each patch's mean reflectance over 380–780 nm."""
    from specsource.bench.spectral_error import _upsampled

    grid, s = _upsampled("smits1999")
    mean = np.trapezoid(s, grid, axis=1) / 400.0
    wl = np.arange(380.0, 781.0, 5.0)
    r = colorchecker_reflectances(wl)
    want = np.mean(np.sqrt(np.mean((mean[:, None] - r) ** 2, axis=1)))
    assert colorchecker_rmse("smits1999", 1) == pytest.approx(want, rel=1e-9)
    # more bands follow the spectrum more closely
    assert colorchecker_rmse("otsu2018", 31) < colorchecker_rmse("otsu2018", 3)


def test_scene_has_the_colorchecker_and_saturated_patches():
    img = scene_code_values(3)
    assert img.shape == (15, 18, 3) and img.dtype == np.uint8
    names = patch_names()
    assert len(names) == 30 and names[-6:] == list(SATURATED)
    assert img[12, 0].tolist() == [255, 0, 0] and img[14, 17].tolist() == [255, 255, 0]
    white = img[9, 0]  # white 9.5, row 4, column 1
    assert white.min() > 235
    assert np.unique(img.reshape(-1, 3), axis=0).shape[0] <= 30
    with pytest.raises(ValueError, match="positive"):
        scene_code_values(0)
