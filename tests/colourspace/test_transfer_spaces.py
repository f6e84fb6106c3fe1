"""Transfer functions and named spaces against colour-science's own definitions."""

from __future__ import annotations

import numpy as np
import pytest
from colour_fixtures import colour

from specsource.colourspace import spaces as sp
from specsource.colourspace import transfer as tf
from specsource.errors import OptionError

X = np.linspace(0.0, 1.0, 1001)


@pytest.mark.parametrize(
    ("transfer", "reference"),
    [
        (tf.SRGB, "eotf_sRGB"),
        (tf.REC709, "oetf_inverse_BT709"),
        (tf.REC2020, "oetf_inverse_BT2020"),
        (tf.ROMM, "cctf_decoding_ProPhotoRGB"),
        (tf.PQ, "eotf_ST2084"),
    ],
)
def test_transfer_matches_colour_science(transfer, reference):
    expected = getattr(colour().models, reference)(X)
    np.testing.assert_allclose(transfer.decode(X[:, None])[:, 0], expected, rtol=1e-12, atol=0)


def test_hlg_is_colour_science_eotf_in_cd_m2():
    rgb = np.stack([X, X[::-1], np.full_like(X, 0.5)], axis=1)
    expected = colour().models.eotf_BT2100_HLG(rgb)
    np.testing.assert_allclose(tf.HLG.decode(rgb), expected, rtol=1e-10)
    assert tf.HLG.absolute and tf.PQ.absolute and not tf.SRGB.absolute
    assert tf.HLG.decode(np.ones((1, 3)))[0, 0] == pytest.approx(1000.0, rel=1e-6)


@pytest.mark.parametrize("g", [1.8, 2.2, 2.4, 563 / 256, 3.0])
def test_gamma(g):
    np.testing.assert_allclose(tf.gamma(g).decode(X[:, None])[:, 0], X**g, rtol=1e-14)


def test_odd_symmetry_for_negative_float_values():
    v = np.array([[-0.5], [-0.01], [0.0], [0.01], [0.5], [2.0]])
    out = tf.SRGB.decode(v)[:, 0]
    np.testing.assert_allclose(out[:2], -tf.SRGB.decode(-v[:2])[:, 0])
    assert out[5] == pytest.approx(colour().models.eotf_sRGB(2.0))


@pytest.mark.parametrize(
    ("ftype", "params", "reference"),
    [
        (1, (2.2, 1.1, -0.1), lambda x: np.clip(1.1 * x - 0.1, 0, None) ** 2.2),
        (2, (2.0, 1.0, 0.0, 0.05), lambda x: x**2.0 + 0.05),
        (3, (2.4, 1 / 1.055, 0.055 / 1.055, 1 / 12.92, 0.04045), None),
        (
            4,
            (2.2, 0.9, 0.1, 0.5, 0.1, 0.01, 0.02),
            lambda x: np.where(x >= 0.1, (0.9 * x + 0.1) ** 2.2 + 0.01, 0.5 * x + 0.02),
        ),
    ],
)
def test_icc_parametric_curves(ftype, params, reference):
    t = tf.icc_parametric(ftype, params)
    out = t.decode_channels(X)
    if reference is None:  # type 3 with the sRGB parameters is the sRGB curve
        reference = colour().models.eotf_sRGB
    np.testing.assert_allclose(out, reference(X), atol=1e-12)


def test_icc_table_interpolates_and_clamps():
    t = tf.icc_table(np.array([0.0, 0.25, 1.0]))
    np.testing.assert_allclose(t.decode_channels(np.array([0.0, 0.25, 0.5, 0.75, 1.0, 2.0, -1])),
                               [0.0, 0.125, 0.25, 0.625, 1.0, 1.0, 0.0])  # fmt: skip


def test_transfer_names():
    assert tf.SRGB.name == "sRGB"
    assert tf.gamma(2.2).name == "gamma 2.2"
    assert tf.PQ.name == "PQ (SMPTE ST 2084)"
    assert tf.per_channel((tf.SRGB, tf.SRGB, tf.SRGB)) is tf.SRGB
    mixed = tf.per_channel((tf.SRGB, tf.gamma(2.2), tf.SRGB))
    assert mixed.name == "R sRGB; G gamma 2.2; B sRGB"


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("adobe rgb", "Adobe RGB (1998)"),
        ("AdobeRGB1998", "Adobe RGB (1998)"),
        ("display-p3", "Display P3"),
        ("lin_ap1_scene", "ACEScg"),
        ("srgb_rec709_scene", "sRGB"),
        ("PQ", "Rec.2100 PQ"),
        ("hlg", "Rec.2100 HLG"),
        ("ProPhoto", "ProPhoto RGB"),
        ("gamma 2.2", "Gamma 2.2 Rec.709"),
        ("gamma 1.8", "Gamma 1.8 Rec.709"),
        ("aces2065-1", "ACES2065-1"),
    ],
)
def test_lookup_space_names_and_aliases(name, expected):
    assert sp.lookup_space(name).name == expected


def test_custom_gamma_and_linear_patterns():
    s = sp.lookup_space("gamma 2.6")
    assert s.name == "Rec.709 gamma 2.6" and s.transfer.params == (2.6,)
    s = sp.lookup_space("Adobe RGB gamma 1.9")
    assert s.name == "Adobe RGB (1998) gamma 1.9" and s.primaries == sp.P_ADOBE
    s = sp.lookup_space("linear Display P3")
    assert s.name == "Linear P3-D65" and s.transfer.is_linear
    assert sp.lookup_space("linear ProPhoto RGB").transfer.is_linear
    assert sp.lookup_space("no such space") is None
    with pytest.raises(OptionError, match=r"^--colourspace: gamma 40 is out of range"):
        sp.lookup_space("gamma 40")


def test_working_space_names_and_error():
    assert sp.working_space("linear srgb").name == "sRGB"
    assert sp.working_space("rec2020").name == "Rec.2020"
    assert sp.working_space("p3").name == "Display P3"
    with pytest.raises(OptionError) as info:
        sp.working_space("XYZ")
    assert str(info.value) == (
        "--working-space: unknown working space 'XYZ'; expected one of sRGB, Rec.2020, "
        "ACEScg, Display P3, ACES2065-1"
    )


@pytest.mark.parametrize("src", ["Adobe RGB (1998)", "Display P3", "ProPhoto RGB", "ACEScg",
                                 "ACES2065-1", "Rec.2020"])  # fmt: skip
@pytest.mark.parametrize("dst", ["sRGB", "Rec.2020", "ACEScg", "Display P3"])
def test_conversion_matrix_is_colour_science_bradford(src, dst):
    c = colour()
    s = sp.lookup_space(src)
    w = sp.working_space(dst)
    expected = c.matrix_RGB_to_RGB(s.colour_name, w.colour_name, "Bradford")
    np.testing.assert_allclose(sp.conversion_matrix(s, w), expected, atol=1e-12)


def test_same_basis_is_identity():
    assert np.array_equal(sp.conversion_matrix(sp.lookup_space("sRGB"), sp.working_space("sRGB")),
                          np.eye(3))  # fmt: skip


def test_custom_space_snaps_to_named_space():
    snapped = sp.custom_space("x", ((0.6401, 0.3299), (0.2101, 0.7099), (0.15, 0.06)),
                              (0.3127, 0.329), tf.gamma(2.2))  # fmt: skip
    assert snapped.name == "Adobe RGB (1998)"
    primaries_only = sp.custom_space("mine", sp.P_ADOBE, sp.D65, tf.SRGB)
    assert primaries_only.name == "mine" and primaries_only.basis == "adobe"
    custom = sp.custom_space("odd", ((0.66, 0.32), (0.25, 0.68), (0.14, 0.07)), (0.33, 0.34),
                             tf.SRGB)  # fmt: skip
    assert custom.colour_name is None and custom.name == "odd"
