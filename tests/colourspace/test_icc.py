"""Our ICC reader against Pillow/LittleCMS reading the same profiles."""

from __future__ import annotations

import io
import struct

import numpy as np
import pytest
from colour_fixtures import colour, srgb_lut_profile

from specsource.colourspace import icc
from specsource.colourspace import spaces as sp
from specsource.colourspace import transfer as tf
from specsource.colourspace.detect import detect_colourspace
from specsource.colourspace.linearisation import linearise
from specsource.imaging.image import Image

CUSTOM = ((0.66, 0.32), (0.25, 0.68), (0.14, 0.07))
CUSTOM_WHITE = (0.33, 0.34)

TRCS = {
    "curv gamma": tf.gamma(2.0),
    "curv identity": tf.LINEAR,
    "curv table": tf.icc_table(np.linspace(0, 1, 1024) ** 2.3),
    "para 1": tf.icc_parametric(1, (2.1, 1.05, -0.05)),
    "para 3 (sRGB)": tf.SRGB,
    "para 4": tf.icc_parametric(4, (2.2, 0.9, 0.1, 0.5, 0.1, 0.0, 0.0)),
}


def _pillow(data: bytes):
    from PIL import ImageCms

    return ImageCms.ImageCmsProfile(io.BytesIO(data))


@pytest.mark.parametrize("version", [2, 4])
@pytest.mark.parametrize("chad", [True, False])
def test_header_tags_and_colorants_agree_with_pillow(version, chad):
    data = icc.build_profile(CUSTOM, CUSTOM_WHITE, tf.SRGB, description="Mine ✓", version=version,
                             chad=chad)  # fmt: skip
    ours = icc.parse_icc(data)
    theirs = _pillow(data).profile
    assert ours.version == f"{version}.{3 if version == 4 else 1}"
    assert ours.version == f"{theirs.version:.1f}"
    assert ours.description == theirs.profile_description
    assert ours.colour_space == theirs.xcolor_space.strip() == "RGB"
    assert ours.pcs == theirs.connection_space.strip() == "XYZ"
    assert ours.device_class == "mntr" and ours.device_class_name == "display"
    assert ours.is_matrix_shaper and theirs.is_matrix_shaper and not ours.has_lut
    for col, name in zip(ours.colorants.T, ("red", "green", "blue"), strict=True):
        np.testing.assert_allclose(col, getattr(theirs, f"{name}_colorant")[0], atol=1e-7)
    np.testing.assert_allclose(ours.media_white, theirs.media_white_point[0], atol=1e-7)
    if chad:
        np.testing.assert_allclose(ours.chad, theirs.chromatic_adaptation[0], atol=1e-7)
        assert ours.adaptation == "chad"
    else:
        assert ours.chad is None and theirs.chromatic_adaptation is None
        # v2 (wtpt = the white) un-adapts with Bradford from D50; v4 without chad is D50
        assert ours.adaptation == ("bradford" if version == 2 else "none")


@pytest.mark.parametrize("version", [2, 4])
def test_unadapted_primaries_are_the_originals(version):
    data = icc.build_profile(CUSTOM, CUSTOM_WHITE, tf.SRGB, version=version)
    p = icc.parse_icc(data)
    np.testing.assert_allclose(p.primaries_xy(), CUSTOM, atol=5e-5)
    np.testing.assert_allclose(p.white_xy(), CUSTOM_WHITE, atol=5e-5)


def test_pillow_built_in_srgb_profile_is_read():
    from PIL import ImageCms

    data = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes()
    p = icc.parse_icc(data)
    assert p.version.startswith("4") and p.description == "sRGB built-in"
    np.testing.assert_allclose(p.primaries_xy(), sp.P_709, atol=5e-5)
    np.testing.assert_allclose(p.white_xy(), sp.D65, atol=5e-5)
    d = detect_colourspace(Image("<memory>", "png", np.zeros((1, 1, 3), np.uint8), ("R", "G", "B"),
                                 8, False, metadata={"ICCProfile": data}))  # fmt: skip
    assert (d.rule, d.name, d.transfer) == ("icc", "sRGB", "sRGB")


@pytest.mark.parametrize("trc", list(TRCS))
@pytest.mark.parametrize("version", [2, 4])
def test_pixels_agree_with_littlecms(trc, version, rng):
    """Custom primaries (no named space) through our matrix/TRC path vs LittleCMS to sRGB."""
    from PIL import Image as PILImage
    from PIL import ImageCms

    data = icc.build_profile(CUSTOM, CUSTOM_WHITE, TRCS[trc], description="custom",
                             version=version)  # fmt: skip
    px = rng.integers(0, 256, (24, 24, 3)).astype(np.uint8)
    im = Image("<memory>", "png", px, ("R", "G", "B"), 8, False, metadata={"ICCProfile": data})
    lin = linearise(im, gamut="keep")
    assert lin.detection.rule == "icc" and lin.detection.method == "matrix"
    srgb = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB"))
    transform = ImageCms.buildTransform(_pillow(data), srgb, "RGB", "RGB",
                                        renderingIntent=ImageCms.Intent.RELATIVE_COLORIMETRIC)  # fmt: skip
    theirs = np.asarray(transform.apply(PILImage.fromarray(px)), dtype=np.float64)
    ours = colour().models.eotf_inverse_sRGB(np.clip(lin.rgb, 0, 1)) * 255
    inside = (lin.rgb.min(axis=2) > 0.002) & (lin.rgb.max(axis=2) < 0.998)
    assert inside.sum() > 50
    assert np.abs(ours - theirs)[inside].max() < 1.0  # LittleCMS rounds to 8 bits


@pytest.mark.parametrize(
    ("name", "version"),
    [("Adobe RGB (1998)", 2), ("Adobe RGB (1998)", 4), ("Display P3", 4), ("ProPhoto RGB", 2),
     ("sRGB", 2), ("Rec.2020", 4)],
)  # fmt: skip
def test_named_profiles_are_recognised(name, version):
    s = sp.lookup_space(name)
    trc = tf.gamma(1.8) if s.transfer.kind == "romm" else s.transfer
    data = icc.build_profile(s.primaries, s.white, trc, description=f"{name} test",
                             version=version)  # fmt: skip
    d = detect_colourspace(Image("<memory>", "tiff", np.zeros((1, 1, 3), np.uint16),
                                 ("R", "G", "B"), 16, False, metadata={"ICCProfile": data}))  # fmt: skip
    assert d.rule == "icc" and d.name == name and not d.assumed
    assert f"matches {name}" in d.details


def test_grey_profile():
    data = icc.build_profile(None, sp.D65, tf.gamma(2.2), description="Grey 2.2")
    p = icc.parse_icc(data)
    assert p.colour_space == "GRAY" and p.is_matrix_shaper and p.trc[0].name == "gamma 2.2"
    px = np.array([[[0], [128], [255]]], np.uint8)
    im = Image("<memory>", "png", px, ("Y",), 8, False, metadata={"ICCProfile": data})
    lin = linearise(im)
    assert lin.detection.rule == "icc" and lin.detection.name == "Grey 2.2"
    # 2.2 is not a u8Fixed8 number, so it is written as para type 0 (s15Fixed16)
    np.testing.assert_allclose(lin.rgb[0, :, 0], (px[0, :, 0] / 255.0) ** 2.2, rtol=1e-5)
    np.testing.assert_allclose(lin.rgb[..., 0], lin.rgb[..., 2])


def test_lut_profile_goes_to_littlecms(rng):
    data = srgb_lut_profile()
    p = icc.parse_icc(data)
    assert p.has_lut and not p.is_matrix_shaper
    px = rng.integers(0, 256, (16, 16, 3)).astype(np.uint8)
    im = Image("<memory>", "png", px, ("R", "G", "B"), 8, False, metadata={"ICCProfile": data})
    lin = linearise(im, gamut="keep")
    assert (lin.detection.rule, lin.detection.method, lin.detection.transfer) == (
        "icc", "lcms", "ICC LUT (LittleCMS)")  # fmt: skip
    c = colour()
    de = c.delta_E(c.XYZ_to_Lab(c.sRGB_to_XYZ(px / 255.0)),
                   c.XYZ_to_Lab(c.RGB_to_XYZ(lin.rgb, "sRGB")), method="CIE 2000")  # fmt: skip
    assert de.max() < 0.8
    assert any("LittleCMS at 8-bit precision" in w for w in lin.warnings)


def _corrupt(data: bytes, offset: int, value: bytes) -> bytes:
    return data[:offset] + value + data[offset + len(value) :]


def test_corrupt_profiles_are_one_line_value_errors():
    good = icc.build_profile(CUSTOM, CUSTOM_WHITE, tf.SRGB)
    count = struct.unpack(">I", good[128:132])[0]
    cases = {
        "short": good[:100],
        "no acsp": _corrupt(good, 36, b"xxxx"),
        "many tags": _corrupt(good, 128, struct.pack(">I", 10**6)),
        "tag past end": _corrupt(good, 136, struct.pack(">I", len(good) + 10)),
        "truncated": good[: 132 + 12 * count + 20],
    }
    for name, data in cases.items():
        with pytest.raises(ValueError) as info:
            icc.parse_icc(data)
        assert "\n" not in str(info.value), name


def test_mutated_profiles_never_crash(rng):
    good = icc.build_profile(CUSTOM, CUSTOM_WHITE, tf.icc_table(np.linspace(0, 1, 64) ** 2))
    for _ in range(300):
        data = bytearray(good)
        for _ in range(rng.integers(1, 6)):
            data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
        try:
            p = icc.parse_icc(bytes(data))
            if p.is_matrix_shaper:
                p.primaries_xy()
        except (ValueError, np.linalg.LinAlgError, ZeroDivisionError):
            pass


def test_unreadable_profile_is_skipped_with_a_note():
    im = Image("<memory>", "png", np.zeros((1, 1, 3), np.uint8), ("R", "G", "B"), 8, False,
               metadata={"ICCProfile": b"garbage" * 30})  # fmt: skip
    d = detect_colourspace(im)
    assert d.rule == "assumed" and d.name == "sRGB"
    assert "skipped: embedded ICC profile (not an ICC profile" in d.details


def test_mismatched_profile_colour_space_is_skipped():
    data = icc.build_profile(None, sp.D65, tf.gamma(2.2))
    im = Image("<memory>", "png", np.zeros((1, 1, 3), np.uint8), ("R", "G", "B"), 8, False,
               metadata={"ICCProfile": data})  # fmt: skip
    d = detect_colourspace(im)
    assert d.rule == "assumed" and "colour space GRAY, image is RGB" in d.details
