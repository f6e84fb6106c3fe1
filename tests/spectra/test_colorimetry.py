"""The shared colorimetry against colour-science."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.colourspace.colorimetry import (
    LAB_MATRIX,
    delta_E_2000,
    lab_f_derivative,
    xyz_to_lab,
)
from specsource.colourspace.spaces import resolve_colourspace
from specsource.errors import OptionError
from specsource.spectra._colorimetry import (
    SPECTRAL_COLOURSPACES,
    colorimetry,
    illuminant_spd,
    interpolation_matrix,
)


def test_srgb_matches_harness(harness):
    cm = colorimetry("sRGB")
    np.testing.assert_allclose(cm.weights, harness.W, rtol=1e-12, atol=0)
    np.testing.assert_allclose(cm.rgb_to_xyz, harness.M, rtol=1e-12)
    # a flat unit reflectance is RGB (1, 1, 1)
    np.testing.assert_allclose(cm.xyz_to_rgb @ cm.weights.sum(0), 1.0, rtol=1e-12)
    assert cm.white_XYZ[1] == pytest.approx(1.0, rel=1e-14)
    # the integrated white is within 1e-4 of the published D65 xy
    np.testing.assert_allclose(cm.white_xy, [0.3127, 0.3290], atol=1e-4)


@pytest.mark.parametrize(
    ("name", "colour_name"),
    [("Rec.2020", "ITU-R BT.2020"), ("Display P3", "Display P3"), ("ACEScg", "ACEScg")],
)
def test_wide_gamut_primaries(colour, name, colour_name):
    cm = colorimetry(name)
    np.testing.assert_array_equal(cm.primaries, colour.RGB_COLOURSPACES[colour_name].primaries)
    # the matrix maps the primaries to their chromaticities and white to white
    for i in range(3):
        XYZ = cm.rgb_to_xyz[:, i]
        np.testing.assert_allclose(XYZ[:2] / XYZ.sum(), cm.primaries[i], atol=1e-12)
    np.testing.assert_allclose(cm.rgb_to_xyz @ np.ones(3), cm.white_XYZ, rtol=1e-12)


def test_aces_white_is_d_series_at_aces_white_point(colour):
    cm = colorimetry("ACEScg")
    np.testing.assert_allclose(cm.white_xy, colour.RGB_COLOURSPACES["ACEScg"].whitepoint, atol=2e-4)


@pytest.mark.parametrize(
    ("alias", "canonical"),
    [
        ("srgb", "sRGB"),
        ("Rec.709", "sRGB"),
        ("rec2020", "Rec.2020"),
        ("ITU-R BT.2020", "Rec.2020"),
        ("ACEScg", "ACEScg"),
        ("P3-D65", "Display P3"),
        ("display p3", "Display P3"),
    ],
)
def test_resolve_colourspace(alias, canonical):
    assert resolve_colourspace(alias) == canonical


def test_unknown_colourspace_lists_valid():
    with pytest.raises(OptionError, match="colourspace") as e:
        resolve_colourspace("ProPhoto")
    for name in SPECTRAL_COLOURSPACES:
        assert name in str(e.value)


def test_illuminant_normalised_and_extended(colour, harness):
    d65 = illuminant_spd("D65")
    np.testing.assert_allclose(d65, harness.ill, rtol=1e-12)
    assert np.sum(d65 * harness.cmfs[:, 1]) == pytest.approx(1.0, rel=1e-12)
    # beyond colour's 780 nm table: continuous, positive, D-series shaped
    tail = illuminant_spd("D65", np.arange(775.0, 831.0, 1.0))
    assert np.all(tail > 0)
    assert abs(tail[6] / tail[5] - 1) < 0.01
    # any colour-science illuminant works; unknown names are rejected
    assert illuminant_spd("A", [560.0])[0] > 0
    with pytest.raises(OptionError, match="illuminant"):
        illuminant_spd("D66")


def _xyz_samples(white: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(5)
    XYZ = rng.random((200, 3)) * white * 1.2
    XYZ[0] = 1e-6 * white  # the linear segment, every component
    XYZ[1] = [1e-4, 0.5, 2e-3]  # mixed segments
    XYZ[2] = [-1e-3, 0.2, 0.1]  # negative X (out-of-gamut spectra): the line continues
    XYZ[3] = white
    XYZ[4] = 0.0
    return XYZ


@pytest.mark.parametrize("scale", [1.0, 100.0, 1e-3])
def test_lab_equals_colour(colour, harness, scale):
    white = harness.white * scale
    XYZ = _xyz_samples(white)
    lab = xyz_to_lab(XYZ, white)
    want = colour.XYZ_to_Lab(XYZ / white[1], colour.XYZ_to_xy(white))
    np.testing.assert_allclose(lab, want, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(xyz_to_lab(white, white), [100.0, 0.0, 0.0])
    assert xyz_to_lab(XYZ[5], white).shape == (3,)
    assert xyz_to_lab(XYZ.reshape(10, 20, 3), white).shape == (10, 20, 3)


def test_lab_derivative_is_the_jacobian(harness):
    white = harness.white
    XYZ = _xyz_samples(white)[:-1]  # not 0, where f has a kink
    h = 1e-7
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        numeric = (xyz_to_lab(XYZ + step, white) - xyz_to_lab(XYZ - step, white)) / (2 * h)
        analytic = LAB_MATRIX[:, k] * lab_f_derivative(XYZ, white)[:, k : k + 1]
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-3)


def test_delta_e_2000_equals_colour(colour, harness):
    white = harness.white
    XYZ = _xyz_samples(white)
    lab_1, lab_2 = xyz_to_lab(XYZ[:100], white), xyz_to_lab(XYZ[100:], white)
    dE = delta_E_2000(lab_1, lab_2)
    np.testing.assert_allclose(dE, colour.delta_E(lab_1, lab_2, method="CIE 2000"), rtol=1e-10)
    # what the spectral tests' oracle computes from XYZ, colour-science end to end (its white
    # via xy differs in the last bits: compare near pairs, away from CIEDE2000's hue flips)
    near = XYZ[:100] * (1.0 + 0.02 * np.random.default_rng(6).standard_normal((100, 3)))
    np.testing.assert_allclose(
        delta_E_2000(lab_1, xyz_to_lab(near, white)),
        harness.delta_E(XYZ[:100], near),
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_array_equal(delta_E_2000(lab_1, lab_1), 0.0)
    # broadcast: many colours against one
    np.testing.assert_allclose(delta_E_2000(lab_1, lab_2[0]), delta_E_2000(lab_1, lab_2[[0] * 100]))


def test_interpolation_matrix_is_np_interp():
    rng = np.random.default_rng(2)
    src = np.sort(rng.uniform(380, 720, 10))
    dst = np.linspace(360, 830, 77)
    v = rng.random(10)
    np.testing.assert_allclose(
        interpolation_matrix(src, dst) @ v, np.interp(dst, src, v), atol=1e-15
    )
