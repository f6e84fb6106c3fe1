"""Every detection rule on files the tests write, and the linear values agreeing with colour-science."""

from __future__ import annotations

import numpy as np
import pytest
from colour_fixtures import chrm, cicp, colour, gama, iccp, srgb, write_oiio, write_png

from specsource.colourspace import icc
from specsource.colourspace import spaces as sp
from specsource.colourspace.detect import RULES, detect_colourspace
from specsource.colourspace.linearisation import linearise
from specsource.errors import OptionError
from specsource.imaging.decode import read_image

P3_CHRM = chrm(sp.D65, *sp.P_P3)


@pytest.fixture
def codes(rng) -> np.ndarray:
    """8-bit codes: random, plus 0 and 255 in each channel."""
    px = rng.integers(0, 256, (12, 16, 3)).astype(np.uint8)
    px[0, 0] = 0
    px[0, 1] = 255
    return px


def _expected(codes: np.ndarray, space: str, working: str = "sRGB") -> np.ndarray:
    """colour-science's own conversion (decoding + Bradford), negatives clipped."""
    c = colour()
    dst = {"sRGB": "sRGB", "Rec.2020": "ITU-R BT.2020", "ACEScg": "ACEScg",
           "Display P3": "Display P3"}[working]  # fmt: skip
    src = c.RGB_COLOURSPACES[space]
    v = codes / float(np.iinfo(codes.dtype).max)
    lin = src.cctf_decoding(v)
    if src.name == dst:
        return np.maximum(lin, 0)
    return np.maximum(c.RGB_to_RGB(lin, src, dst, "Bradford"), 0)


def _icc_for(name: str, version: int = 4) -> bytes:
    s = sp.lookup_space(name)
    return icc.build_profile(s.primaries, s.white, s.transfer, description=f"{name} (test)",
                             version=version)  # fmt: skip


@pytest.mark.parametrize(
    ("space", "colour_name", "version"),
    [("sRGB", "sRGB", 2), ("Adobe RGB (1998)", "Adobe RGB (1998)", 2),
     ("Adobe RGB (1998)", "Adobe RGB (1998)", 4), ("Display P3", "Display P3", 4),
     ("ProPhoto RGB", "ProPhoto RGB", 4)],
)  # fmt: skip
@pytest.mark.parametrize("suffix", ["png", "tif", "jpg"])
def test_icc_rule_png_tiff_jpeg(tmp_path, codes, space, colour_name, version, suffix):
    profile = _icc_for(space, version)
    if suffix == "png":
        path = write_png(tmp_path / "icc.png", codes, [iccp(profile)])
    else:
        path = write_oiio(tmp_path / f"icc.{suffix}", codes, icc=profile, **(
            {"Compression": "jpeg:100"} if suffix == "jpg" else {}))  # fmt: skip
    image = read_image(path)
    lin = linearise(image)
    d = lin.detection
    assert (d.rule, d.name, d.assumed) == ("icc", space, False)
    if suffix == "jpg":
        codes = image.pixels  # compare after the JPEG's own loss
    np.testing.assert_allclose(lin.rgb, _expected(codes, colour_name), atol=1e-5)


def test_icc_16bit_tiff_extremes(tmp_path, rng):
    px = rng.integers(0, 65536, (8, 8, 3)).astype(np.uint16)
    px[0, 0], px[0, 1] = 0, 65535
    path = write_oiio(tmp_path / "a.tif", px, icc=_icc_for("Adobe RGB (1998)"))
    lin = linearise(read_image(path))
    np.testing.assert_allclose(lin.rgb, _expected(px, "Adobe RGB (1998)"), atol=1e-5)
    assert lin.rgb[0, 0].tolist() == [0, 0, 0]
    # White maps to white up to colour-science's published 4-digit sRGB matrix (IEC 61966-2-1)
    np.testing.assert_allclose(lin.rgb[0, 1], 1.0, atol=2e-4)


def test_chrm_and_gama(tmp_path, codes):
    path = write_png(tmp_path / "p3.png", codes, [P3_CHRM, gama(1 / 2.2)])
    lin = linearise(read_image(path), working_space="Display P3")
    d = lin.detection
    assert d.rule == "chrm" and not d.assumed
    assert d.name == "Display P3 primaries, gamma 2.2"
    np.testing.assert_allclose(d.primaries, sp.P_P3, atol=1e-5)
    expected = (codes / 255.0) ** 2.2
    np.testing.assert_allclose(lin.rgb, expected, atol=1e-5)


def test_chrm_without_gama_uses_srgb_curve(tmp_path, codes):
    d = linearise(read_image(write_png(tmp_path / "c.png", codes, [P3_CHRM]))).detection
    assert d.rule == "chrm" and d.name == "Display P3"
    assert "no gAMA: sRGB transfer assumed" in d.details


def test_gama_alone(tmp_path, codes):
    lin = linearise(read_image(write_png(tmp_path / "g.png", codes, [gama(1 / 1.8)])))
    assert (lin.detection.rule, lin.detection.name) == ("gama", "Gamma 1.8 Rec.709")
    np.testing.assert_allclose(lin.rgb, (codes / 255.0) ** 1.8, atol=1e-5)
    lin = linearise(read_image(write_png(tmp_path / "g1.png", codes, [gama(1.0)])))
    assert lin.detection.name == "Linear sRGB"
    np.testing.assert_allclose(lin.rgb, codes / 255.0, atol=1e-6)


def test_srgb_chunk_wins_over_the_gama_chrm_beside_it(tmp_path, codes):
    path = write_png(tmp_path / "s.png", codes,
                     [srgb(1), gama(0.45455), chrm(sp.D65, *sp.P_709)])  # fmt: skip
    lin = linearise(read_image(path))
    d = lin.detection
    assert (d.rule, d.name, d.transfer) == ("srgb", "sRGB", "sRGB")
    assert "ignored, as the PNG specification says" in d.details
    np.testing.assert_allclose(lin.rgb, _expected(codes, "sRGB"), atol=1e-6)


def test_icc_wins_over_chrm(tmp_path, codes):
    path = write_png(tmp_path / "i.png", codes, [P3_CHRM, iccp(_icc_for("Adobe RGB (1998)"))])
    assert linearise(read_image(path)).detection.name == "Adobe RGB (1998)"


def test_cicp_pq_16bit(tmp_path, rng):
    px = rng.integers(0, 65536, (8, 8, 3)).astype(np.uint16)
    path = write_png(tmp_path / "pq.png", px, [cicp(9, 16), iccp(_icc_for("sRGB"))])
    lin = linearise(read_image(path))
    d = lin.detection
    assert (d.rule, d.name, d.transfer) == ("cicp", "Rec.2100 PQ", "PQ (SMPTE ST 2084)")
    assert lin.white_luminance_cd_m2 == 203.0
    c = colour()
    nits = c.models.eotf_ST2084(px / 65535.0)
    expected = np.maximum(c.RGB_to_RGB(nits / 203.0, "ITU-R BT.2020", "sRGB", "Bradford"), 0)
    np.testing.assert_allclose(lin.rgb, expected, rtol=1e-5, atol=1e-5)


def test_cicp_unsupported_code_is_skipped(tmp_path, codes):
    d = linearise(read_image(write_png(tmp_path / "x.png", codes, [cicp(22, 13)]))).detection
    assert d.rule == "assumed"
    assert "CICP (22, 13, 0, 1) (primaries code 22 not supported)" in d.details


def test_cicp_hlg(tmp_path, codes):
    lin = linearise(read_image(write_png(tmp_path / "h.png", codes, [cicp(9, 18)])), gamut="keep")
    assert lin.detection.name == "Rec.2100 HLG"
    c = colour()
    nits = c.models.eotf_BT2100_HLG(codes / 255.0)
    expected = c.RGB_to_RGB(nits / 203.0, "ITU-R BT.2020", "sRGB", "Bradford")
    np.testing.assert_allclose(lin.rgb, expected, rtol=1e-5, atol=1e-5)


def test_exr_chromaticities(tmp_path, rng):
    px = rng.random((6, 7, 3)).astype(np.float32) * 4
    aces = sp.lookup_space("ACEScg")
    chroma = (*aces.primaries[0], *aces.primaries[1], *aces.primaries[2], *aces.white)
    path = write_oiio(tmp_path / "c.exr", px, fmt="float", chromaticities=chroma)
    lin = linearise(read_image(path), gamut="keep")
    assert (lin.detection.rule, lin.detection.name) == ("chromaticities", "ACEScg")
    expected = colour().RGB_to_RGB(px, "ACEScg", "sRGB", "Bradford")
    np.testing.assert_allclose(lin.rgb, expected, rtol=1e-5, atol=1e-5)


def test_exr_custom_chromaticities(tmp_path, rng):
    px = rng.random((4, 4, 3)).astype(np.float32)
    prims = ((0.66, 0.32), (0.25, 0.68), (0.14, 0.07))
    chroma = (*prims[0], *prims[1], *prims[2], 0.33, 0.34)
    lin = linearise(read_image(write_oiio(tmp_path / "c.exr", px, fmt="float", chromaticities=chroma)),
                    gamut="keep")  # fmt: skip
    c = colour()
    src = c.RGB_Colourspace("x", np.array(prims), np.array([0.33, 0.34]),
                            use_derived_matrix_RGB_to_XYZ=True, use_derived_matrix_XYZ_to_RGB=True)  # fmt: skip
    # chromaticities are stored as float32: compare at that precision
    np.testing.assert_allclose(lin.rgb, c.RGB_to_RGB(px, src, "sRGB", "Bradford"), atol=1e-5)
    assert lin.detection.name == "linear custom primaries"


def test_exr_interop_id_and_white_luminance(tmp_path, rng):
    px = rng.random((4, 4, 3)).astype(np.float32)
    path = write_oiio(tmp_path / "i.exr", px, fmt="half", colorInteropID="lin_p3d65_scene",
                      whiteLuminance=80.0)  # fmt: skip
    lin = linearise(read_image(path), working_space="Display P3")
    assert (lin.detection.rule, lin.detection.name) == ("interop", "Linear P3-D65")
    assert lin.white_luminance_cd_m2 == 80.0
    assert linearise(read_image(path), white_luminance=250).white_luminance_cd_m2 == 250.0
    np.testing.assert_allclose(lin.rgb, px.astype(np.float16), atol=1e-7)


@pytest.mark.parametrize(
    ("suffix", "dtype", "fmt", "name"),
    [("png", np.uint8, None, "sRGB"), ("tif", np.uint16, None, "sRGB"),
     ("tif", np.float32, "float", "Linear sRGB"), ("hdr", np.float32, "float", "Linear sRGB"),
     ("exr", np.float32, "half", "Linear sRGB"), ("bmp", np.uint8, None, "sRGB")],
)  # fmt: skip
def test_format_default_is_assumed(tmp_path, suffix, dtype, fmt, name):
    px = (np.arange(48).reshape(4, 4, 3) * (1 if dtype == np.uint8 else 100)).astype(dtype)
    if dtype == np.float32:
        px = px / 47
    if suffix == "png":  # OpenImageIO's PNG writer adds an sRGB chunk: write it by hand
        path = write_png(tmp_path / "a.png", px)
    else:
        path = write_oiio(tmp_path / f"a.{suffix}", px, fmt=fmt)
    lin = linearise(read_image(path))
    d = lin.detection
    assert (d.rule, d.name, d.assumed) == ("assumed", name, True)
    assert lin.warnings[0].startswith(f"colour space assumed: {name}")


def test_option_overrides_everything(tmp_path, codes):
    path = write_png(tmp_path / "o.png", codes, [srgb(0), iccp(_icc_for("Display P3"))])
    lin = linearise(read_image(path), colourspace="adobe rgb")
    assert (lin.detection.rule, lin.detection.name) == ("option", "Adobe RGB (1998)")
    np.testing.assert_allclose(lin.rgb, _expected(codes, "Adobe RGB (1998)"), atol=1e-5)
    lin = linearise(read_image(path), colourspace="gamma 2.4")
    np.testing.assert_allclose(lin.rgb, (codes / 255.0) ** 2.4, atol=1e-6)


def test_unknown_colourspace_option_lists_the_names(codes):
    from specsource.imaging.image import Image

    im = Image("<memory>", "png", codes, ("R", "G", "B"), 8, False)
    with pytest.raises(OptionError) as info:
        detect_colourspace(im, override="Kodak Ektachrome")
    message = str(info.value)
    assert message.startswith(
        "--colourspace: unknown colour space 'Kodak Ektachrome'; expected one of sRGB, "
    )
    assert "Adobe RGB (1998)" in message and "or a colour space of the OCIO config" in message
    assert "\n" not in message


@pytest.mark.parametrize("working", ["sRGB", "Rec.2020", "ACEScg", "Display P3"])
def test_working_spaces(tmp_path, codes, working):
    path = write_png(tmp_path / "w.png", codes, [iccp(_icc_for("Adobe RGB (1998)"))])
    lin = linearise(read_image(path), working_space=working)
    assert lin.working_space == working
    np.testing.assert_allclose(lin.rgb, _expected(codes, "Adobe RGB (1998)", working), atol=1e-5)


def test_delta_e_round_trip(tmp_path, codes):
    """Adobe RGB → ACEScg → back: CIEDE2000 against the source colour below 1e-3."""
    c = colour()
    path = write_png(tmp_path / "r.png", codes, [iccp(_icc_for("Adobe RGB (1998)"))])
    lin = linearise(read_image(path), working_space="ACEScg")
    xyz_src = c.RGB_to_XYZ(codes / 255.0, "Adobe RGB (1998)", apply_cctf_decoding=True)
    xyz_ours = c.RGB_to_XYZ(lin.rgb.astype(np.float64), "ACEScg", illuminant=sp.D65,
                            chromatic_adaptation_transform="Bradford")  # fmt: skip
    de = c.delta_E(c.XYZ_to_Lab(xyz_src), c.XYZ_to_Lab(xyz_ours), method="CIE 2000")
    assert de.max() < 1e-3


def test_ocio_name_agrees_with_ocio_and_colour_science(rng):
    from specsource.imaging.image import Image

    px = (0.1 + 0.45 * rng.random((8, 8, 3))).astype(np.float32)  # ACEScct 0.1-0.55: linear 0-1
    im = Image("<memory>", "openexr", px, ("R", "G", "B"), 32, True)
    lin = linearise(im, colourspace="ACEScct", gamut="keep")
    d = lin.detection
    assert (d.rule, d.method, d.name) == ("option", "ocio", "ACEScct")
    import OpenImageIO as oiio

    ocio_own = oiio.ImageBufAlgo.colorconvert(
        oiio.ImageBuf(px), "ACEScct", "Linear Rec.709 (sRGB)", unpremult=False
    ).get_pixels(oiio.FLOAT)
    np.testing.assert_allclose(lin.rgb, ocio_own, atol=1e-4)
    # colour-science agrees once its sRGB uses matrices derived from the primaries, as OCIO's
    # do (its stock "sRGB" uses the 4-digit IEC 61966-2-1 matrix, 1.7e-4 away)
    c = colour()
    derived = c.RGB_COLOURSPACES["sRGB"].copy()
    derived.use_derived_transformation_matrices(True)
    expected = c.RGB_to_RGB(c.models.log_decoding_ACEScct(px), "ACEScg", derived, "Bradford")
    np.testing.assert_allclose(lin.rgb, expected, atol=2e-5)


def test_ocio_fallback_config_is_detected(monkeypatch, tmp_path):
    from specsource.colourspace import ocio

    monkeypatch.setenv("OCIO", str(tmp_path / "missing.ocio"))
    with pytest.raises(OptionError, match=r"did not load"):
        ocio.ocio_config()


def test_rules_are_listed_in_order():
    assert RULES[0] == "option" and RULES[-1] == "assumed"
