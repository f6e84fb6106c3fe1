"""linearise's policies (NaN, gamut, alpha), extremes, scale, and their exact messages."""

from __future__ import annotations

import numpy as np
import pytest
from colour_fixtures import cmyk_model, cmyk_profile, colour, iccp, write_oiio, write_png

from specsource.colourspace import icc
from specsource.colourspace import spaces as sp
from specsource.colourspace.linearisation import linearise
from specsource.errors import ImageError, OptionError
from specsource.imaging.decode import read_image
from specsource.imaging.image import Image


def _float_image(px: np.ndarray, names=("R", "G", "B"), **md) -> Image:
    return Image("/data/x.exr", "openexr", px.astype(np.float32), names, 32, True, metadata=md)


def test_nan_error_is_default_with_count_and_position():
    px = np.ones((4, 5, 3), np.float32)
    px[1, 2, 0] = np.nan
    px[3, 0, 2] = np.inf
    px[3, 1, 1] = -np.inf
    with pytest.raises(ImageError) as info:
        linearise(_float_image(px))
    assert str(info.value) == (
        "/data/x.exr: 3 pixels hold NaN or Inf (first at row 1, column 2); "
        "pass --nan zero to set them to 0"
    )


def test_nan_zero_counts_and_zeroes():
    px = np.ones((4, 5, 3), np.float32)
    px[1, 2] = np.nan
    px[0, 0, 1] = np.inf
    lin = linearise(_float_image(px), nan="zero")
    assert lin.nan_pixels == 2
    assert lin.rgb[1, 2].tolist() == [0, 0, 0] and lin.rgb[0, 0].tolist() == [1, 0, 1]
    assert "2 pixels held NaN or Inf; set to 0 (--nan zero)" in lin.warnings
    assert not lin.mask[1, 2] and lin.mask[0, 1]


def test_hdr_extremes_half_max_huge_and_denormal():
    px = np.zeros((1, 4, 3), np.float32)
    px[0, 0] = 65504.0
    px[0, 1] = 1e30
    px[0, 2] = np.float32(1e-40)  # float32 denormal
    px[0, 3] = 3e38
    lin = linearise(_float_image(px), working_space="sRGB")
    np.testing.assert_array_equal(lin.rgb[0, 0], 65504.0)
    np.testing.assert_array_equal(lin.rgb[0, 1], np.float32(1e30))
    assert lin.rgb[0, 2, 0] == np.float32(1e-40) and lin.rgb[0, 2, 0] > 0
    lin = linearise(_float_image(px), working_space="ACEScg")
    np.testing.assert_allclose(lin.rgb[0, 0], 65504.0, rtol=1e-4)
    np.testing.assert_allclose(lin.rgb[0, 1], 1e30, rtol=1e-4)
    # ACEScg → sRGB has coefficients above 1: 3e38 overflows float32: limited, counted, said
    lin = linearise(_float_image(px), colourspace="ACEScg", gamut="keep")
    assert np.isfinite(lin.rgb).all()
    assert lin.clipped_pixels >= 1
    assert any("exceeded the float32 range" in w for w in lin.warnings)


def _saturated() -> Image:
    """Rec.2020 primaries: pure green is far outside sRGB."""
    px = np.array([[[0.0, 1.0, 0.0], [0.5, 0.5, 0.5], [1.0, 0.0, 0.0]]], np.float32)
    return _float_image(px)


def test_gamut_clip_is_default_and_counted():
    lin = linearise(_saturated(), colourspace="Linear Rec.2020")
    assert lin.negative_pixels == 2 and lin.clipped_pixels == 2
    assert lin.rgb.min() == 0.0
    assert "2 pixels outside the sRGB gamut: negative components clipped to 0 (--gamut clip)" in (
        lin.warnings
    )
    np.testing.assert_allclose(lin.rgb[0, 1], 0.5, atol=2e-4)  # colour's 4-digit sRGB matrix


def test_gamut_keep():
    lin = linearise(_saturated(), colourspace="Linear Rec.2020", gamut="keep")
    assert lin.negative_pixels == 2 and lin.clipped_pixels == 0 and lin.rgb.min() < -0.1
    c = colour()
    expected = c.RGB_to_RGB(_saturated().pixels, "ITU-R BT.2020", "sRGB", "Bradford")
    np.testing.assert_allclose(lin.rgb, expected, atol=1e-6)


def test_gamut_error_message():
    with pytest.raises(ImageError) as info:
        linearise(_saturated(), colourspace="Linear Rec.2020", gamut="error")
    message = str(info.value)
    assert message.startswith(
        "/data/x.exr: 2 pixels fall outside the sRGB gamut after conversion from Linear "
        "Rec.2020 (first at row 0, column 0: (-0.5876, 1.133, -0.1006)); pass --gamut clip or "
        "keep, or a wider --working-space (Rec.2020, ACEScg)"
    )


def test_wider_working_space_holds_the_colours():
    lin = linearise(_saturated(), colourspace="Linear Rec.2020", working_space="Rec.2020",
                    gamut="error")  # fmt: skip
    assert lin.negative_pixels == 0
    np.testing.assert_array_equal(lin.rgb, _saturated().pixels)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"nan": "ignore"}, "--nan: unknown policy 'ignore'; expected one of error, zero"),
        ({"gamut": "wrap"}, "--gamut: unknown policy 'wrap'; expected one of clip, error, keep"),
        ({"white_luminance": -1}, "--white-luminance: expected a luminance above 0 cd/m², got -1"),
        ({"exposure_ev": float("nan")}, "--exposure: expected an exposure in EV from -64 to 64, got nan"),
        ({"working_space": "CIE XYZ"}, "--working-space: unknown working space 'CIE XYZ'; "
                                       "expected one of sRGB, Rec.2020, ACEScg, Display P3, ACES2065-1"),
    ],
)  # fmt: skip
def test_bad_options(kwargs, message):
    with pytest.raises(OptionError) as info:
        linearise(_saturated(), **kwargs)
    assert str(info.value) == message


def test_white_luminance_and_exposure():
    im = _float_image(np.full((2, 2, 3), 0.25))
    lin = linearise(im)
    assert lin.white_luminance_cd_m2 == 100.0 and lin.exposure_ev == 0.0
    lin = linearise(im, white_luminance=400, exposure_ev=2)
    assert lin.white_luminance_cd_m2 == 400.0
    np.testing.assert_allclose(lin.rgb, 1.0)
    y = lin.luminance_cd_m2()
    np.testing.assert_allclose(y, 400.0, rtol=1e-4)


def test_pq_is_absolute_whatever_the_white():
    """PQ code for 1000 cd/m² means 1000 cd/m² of luminance, whichever white is chosen."""
    c = colour()
    code = float(c.models.eotf_inverse_ST2084(1000.0))
    im = Image("<memory>", "png", np.full((1, 1, 3), code, np.float32), ("R", "G", "B"), 32, True)
    for white in (None, 100.0, 1000.0):
        lin = linearise(im, colourspace="PQ", white_luminance=white)
        assert float(lin.luminance_cd_m2()[0, 0]) == pytest.approx(1000.0, rel=2e-4)


def test_straight_alpha_png(tmp_path):
    px = np.array([[[255, 128, 0, 255], [255, 128, 0, 128], [200, 200, 200, 0]]], np.uint8)
    lin = linearise(read_image(write_png(tmp_path / "a.png", px)))
    assert lin.alpha_mode == "straight" and lin.transparent_pixels == 1
    c = colour()
    base = c.models.eotf_sRGB(px[..., :3] / 255.0)
    np.testing.assert_allclose(lin.rgb[0, 0], base[0, 0], atol=1e-6)
    np.testing.assert_allclose(lin.rgb[0, 1], base[0, 1] * 128 / 255, atol=1e-6)
    assert lin.rgb[0, 2].tolist() == [0, 0, 0] and not lin.mask[0, 2]
    np.testing.assert_allclose(lin.alpha, [[1.0, 128 / 255, 0.0]])


def test_premultiplied_exr_is_kept_and_transparent_pixels_dark(tmp_path):
    px = np.array([[[0.5, 0.25, 0.1, 0.5], [0.2, 0.2, 0.2, 0.0]]], np.float32)
    lin = linearise(read_image(write_oiio(tmp_path / "p.exr", px, fmt="float")))
    assert lin.alpha_mode == "premultiplied"
    np.testing.assert_allclose(lin.rgb[0, 0], [0.5, 0.25, 0.1], atol=1e-7)
    assert lin.rgb[0, 1].tolist() == [0, 0, 0] and lin.transparent_pixels == 1


def test_premultiplied_srgb_tiff_is_unpremultiplied_before_decoding(tmp_path):
    px = np.array([[[100, 50, 20, 128]]], np.uint8)
    lin = linearise(read_image(write_oiio(tmp_path / "p.tif", px)))  # OIIO writes associated alpha
    assert lin.alpha_mode == "premultiplied"
    a = 128 / 255
    expected = colour().models.eotf_sRGB(px[0, 0, :3] / 255.0 / a) * a
    np.testing.assert_allclose(lin.rgb[0, 0], expected, atol=1e-6)


def test_greyscale_16bit_and_grey_alpha(tmp_path):
    px = np.array([[[0], [32768], [65535]]], np.uint16)
    lin = linearise(read_image(write_png(tmp_path / "g.png", px)))
    expected = colour().models.eotf_sRGB(px[0, :, 0] / 65535.0)
    np.testing.assert_allclose(lin.rgb[0], np.repeat(expected[:, None], 3, axis=1), atol=1e-6)
    ga = np.array([[[255, 255], [255, 0]]], np.uint8)
    lin = linearise(read_image(write_png(tmp_path / "ga.png", ga)))
    assert lin.transparent_pixels == 1 and lin.rgb[0, 0].tolist() == [1, 1, 1]


def test_palette_png_with_transparency(tmp_path):
    palette = np.array([[255, 0, 0], [0, 0, 255], [10, 20, 30]], np.uint8)
    idx = np.array([[[0], [1], [2]]], np.uint8)
    lin = linearise(
        read_image(write_png(tmp_path / "pal.png", idx, palette=palette, trns=b"\xff\xff\x00"))
    )
    c = colour()
    np.testing.assert_allclose(lin.rgb[0, 0], c.models.eotf_sRGB(np.array([1.0, 0, 0])), atol=1e-6)
    np.testing.assert_allclose(lin.rgb[0, 1], [0, 0, 1], atol=1e-6)
    assert lin.rgb[0, 2].tolist() == [0, 0, 0] and lin.transparent_pixels == 1


def test_cmyk_jpeg_through_littlecms(tmp_path, rng):
    from PIL import Image as PILImage

    cmyk = rng.integers(0, 256, (16, 16, 4)).astype(np.uint8)
    path = tmp_path / "cmyk.jpg"
    PILImage.fromarray(cmyk, "CMYK").save(path, icc_profile=cmyk_profile(), quality=100)
    lin = linearise(read_image(path))
    assert (lin.detection.rule, lin.detection.method, lin.detection.name) == (
        "icc", "lcms", "test CMYK")  # fmt: skip
    with PILImage.open(path) as im:
        raw = np.asarray(im, dtype=np.float64).reshape(-1, 4) / 255.0
    c = colour()
    expected = cmyk_model(raw).reshape(16, 16, 3)
    de = c.delta_E(c.XYZ_to_Lab(c.RGB_to_XYZ(expected, "sRGB")),
                   c.XYZ_to_Lab(c.RGB_to_XYZ(lin.rgb, "sRGB")), method="CIE 2000")  # fmt: skip
    assert de.max() < 1.0


def test_cmyk_samples_come_with_the_decoded_image(tmp_path, rng):
    from dataclasses import replace

    from PIL import Image as PILImage

    cmyk = rng.integers(0, 256, (8, 8, 4)).astype(np.uint8)
    path = tmp_path / "cmyk.jpg"
    PILImage.fromarray(cmyk, "CMYK").save(path, icc_profile=cmyk_profile(), quality=100)
    im = read_image(path)
    with PILImage.open(path) as pil:
        np.testing.assert_array_equal(im.cmyk, np.asarray(pil))
    # The colour stage uses what the decoder kept; it does not read the file again.
    path.unlink()
    assert linearise(im).detection.method == "lcms"
    with pytest.raises(ImageError) as info:
        linearise(replace(im, cmyk=None))
    assert str(info.value) == f"{path}: no CMYK samples: decode the file with read_image"
    failed = replace(im, cmyk=None, metadata={**im.metadata, "specsource:cmyk_error": "why"})
    with pytest.raises(ImageError, match=r": why$"):
        linearise(failed)


def test_cmyk_jpeg_without_profile_is_refused(tmp_path):
    from PIL import Image as PILImage

    path = tmp_path / "cmyk.jpg"
    PILImage.fromarray(np.full((4, 4, 4), 100, np.uint8), "CMYK").save(path)
    with pytest.raises(ImageError) as info:
        linearise(read_image(path))
    assert str(info.value) == (
        f"{path}: CMYK JPEG without a usable embedded CMYK ICC profile: its colours are "
        "undefined; convert it to RGB with the profile it was made for, or pass --colourspace "
        "to accept OpenImageIO's naive CMYK-to-RGB conversion"
    )
    assert linearise(read_image(path), colourspace="sRGB").detection.rule == "option"


def test_extra_channels_are_reported():
    px = np.ones((2, 2, 5), np.float32)
    im = Image("<memory>", "tiff", px, ("R", "G", "B", "A", "X"), 32, True)
    lin = linearise(im)
    assert "channels X ignored" in lin.warnings


def test_icc_with_different_curves_per_channel(tmp_path, rng):
    from specsource.colourspace import transfer as tf

    curves = (tf.gamma(1.8), tf.gamma(2.2), tf.SRGB)
    profile = icc.build_profile(sp.P_709, sp.D65, curves, description="mixed")
    px = rng.integers(0, 256, (4, 4, 3)).astype(np.uint8)
    lin = linearise(read_image(write_png(tmp_path / "m.png", px, [iccp(profile)])))
    assert lin.detection.transfer == "R gamma 1.8; G gamma 2.2; B sRGB"
    v = px / 255.0
    expected = np.stack([v[..., 0] ** 1.8, v[..., 1] ** 2.2,
                         colour().models.eotf_sRGB(v[..., 2])], axis=-1)  # fmt: skip
    np.testing.assert_allclose(lin.rgb, expected, atol=2e-5)
