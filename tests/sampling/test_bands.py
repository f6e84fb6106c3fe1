"""Bands: integration against closed forms, and the colour-exact weight correction."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.sampling.bands import uniform_bands, xyz_matched_weights


def test_integration_matrix_is_exact_for_piecewise_linear_spectra():
    bands = uniform_bands(7, (380, 780))
    grid = np.arange(360.0, 831.0, 5.0)
    # A linear spectrum: band integrals are closed-form.
    spectrum = 2.0 + 0.01 * grid
    got = bands.integration_matrix(grid) @ spectrum
    lo, hi = bands.edges_nm[:-1], bands.edges_nm[1:]
    exact = 2.0 * (hi - lo) + 0.005 * (hi**2 - lo**2)
    np.testing.assert_allclose(got, exact, rtol=1e-12)
    np.testing.assert_allclose(bands.centres_nm[0], 380 + 400 / 14)


def cmfs(wl):
    import colour

    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    return cmf[np.asarray(wl)]


@pytest.mark.parametrize("n", [3, 8, 31, 81])
def test_weights_reproduce_the_target_xyz_exactly(n):
    rng = np.random.default_rng(n)
    bands = uniform_bands(n, (380, 780))
    grid = np.arange(380.0, 781.0, 1.0)
    # Smooth positive spectra and their exact XYZ (1 nm trapezoid).
    x = (grid - 580) / 200
    spectra = np.exp(
        rng.normal(0, 0.3, (50, 1)) * x + rng.normal(0, 0.3, (50, 1)) * x**2
    ) * rng.uniform(0.5, 2, (50, 1))
    xyz = np.trapezoid(spectra[:, :, None] * cmfs(grid)[None], grid, axis=1)
    power = spectra @ bands.integration_matrix(grid).T
    w, report = xyz_matched_weights(power, xyz, cmfs(bands.centres_nm))
    got = w @ cmfs(bands.centres_nm)
    if n >= 8:
        assert report.unmatched == 0
        np.testing.assert_allclose(got, xyz, rtol=1e-9)
        # The correction is small: weights stay close to the band powers.
        assert np.max(np.abs(w / power - 1)) < (0.2 if n == 8 else 0.02)
    assert np.all(w >= 0)


def test_empty_bands_stay_empty_and_unreachable_colours_are_reported():
    bands = uniform_bands(3, (380, 780))
    c = cmfs(bands.centres_nm)
    power = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    # Pixel 0: target reachable from bands 0 and 2 (their own XYZ, doubled blue).
    target0 = 1.0 * c[0] * 2 + 1.0 * c[2]
    # Pixel 1: only the green band has power, target is pure blue: unreachable.
    target1 = c[0]
    w, report = xyz_matched_weights(power, np.stack([target0, target1]), c)
    assert w[0, 1] == 0 and w[1, 0] == 0 and w[1, 2] == 0
    assert report.unmatched >= 1
    np.testing.assert_allclose(w[0] @ c, target0, rtol=1e-6)
