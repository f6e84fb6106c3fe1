"""``specsource.image_info``: the facts of ``info``, from the library, on generated files."""

from __future__ import annotations

import warnings
import zlib

import numpy as np
import pytest

import specsource
from specsource.errors import ImageError, OptionError
from specsource.imaging.decode import read_image
from specsource.report.image import IMAGE_OPTIONS, INFO_KEYS, image_info, upsampling_report


def test_top_level_export():
    assert specsource.image_info is image_info
    assert "image_info" in specsource.__all__


def test_adobe_rgb_png(tmp_path, write_png):
    from specsource.colourspace import icc
    from specsource.colourspace import spaces as sp

    s = sp.lookup_space("Adobe RGB (1998)")
    profile = icc.build_profile(s.primaries, s.white, s.transfer, description="Adobe RGB (1998)")
    px = np.zeros((3, 4, 3), np.uint8)
    px[0, 0] = (255, 255, 255)
    px[1, 1] = (0, 255, 0)  # Adobe green: outside sRGB
    path = tmp_path / "adobe.png"
    write_png(path, px, [(b"iCCP", b"adobe\x00\x00" + zlib.compress(profile))])
    info = image_info(path)
    assert list(info)[: len(INFO_KEYS)] == list(INFO_KEYS)
    assert (info["format"], info["width"], info["height"], info["channels"], info["bit_depth"],
            info["frames"]) == ("png", 4, 3, 3, 8, 1)  # fmt: skip
    assert (info["colourspace"], info["rule"], info["transfer"], info["working_space"]) == (
        "Adobe RGB (1998)", "icc", "gamma 2.19922", "sRGB")  # fmt: skip
    assert (info["nan_pixels"], info["negative_pixels"], info["clipped_pixels"]) == (0, 1, 1)
    assert info["assumed"] is False and info["emitting_pixels"] == 2
    assert info["path"] == str(path) and info["frame"] == 0 and info["layers"] is None
    assert info["linear_min"] == [0.0, 0.0, 0.0]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r'.*"Matplotlib" related API')
        import colour
    green = colour.RGB_to_RGB([0, 1, 0], "Adobe RGB (1998)", "sRGB", "Bradford")
    np.testing.assert_allclose(info["linear_max"], [1, max(green[1], 1), 1], atol=2e-4)
    assert "upsampling" not in info


def test_options_by_name_as_for_plan(colours_png):
    info = image_info(colours_png, working_space="ACEScg", exposure=1, white_luminance=250)
    assert (info["working_space"], info["exposure_ev"], info["white_luminance_cd_m2"]) == (
        "ACEScg", 1.0, 250.0)  # fmt: skip
    # dashed names too, and None is the default
    assert (
        image_info(colours_png, **{"working-space": "ACEScg", "exposure": None})["exposure_ev"] == 0
    )


def test_the_linear_image_is_the_jobs(colours_png):
    """What ``plan`` would linearise (the spectral mode's stage 2), statistics included."""
    lin = specsource.Job(colours_png, nan="zero").linear
    info = image_info(colours_png)
    rgb = np.asarray(lin.rgb, np.float64).reshape(-1, 3)
    assert info["linear_max"] == rgb.max(axis=0).tolist()
    assert info["linear_mean"] == rgb.mean(axis=0).tolist()
    assert info["emitting_pixels"] == int(np.count_nonzero(lin.mask)) == 6


def test_a_decoded_image_is_described_as_its_file(colours_png):
    assert image_info(read_image(colours_png)) == image_info(colours_png)


def test_nan_counted_by_default_refused_on_request(tmp_path):
    import OpenImageIO as oiio

    px = np.ones((2, 3, 3), np.float32)
    px[0, 0, 0] = np.nan
    path = tmp_path / "nan.exr"
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(3, 2, 3, "half"))
    out.write_image(px)
    out.close()
    info = image_info(path)
    assert (info["nan_pixels"], info["rule"], info["bit_depth"]) == (1, "assumed", 16)
    with pytest.raises(ImageError) as exc:
        image_info(path, nan="error")
    assert str(exc.value) == (
        f"{path}: 1 pixel holds NaN or Inf (first at row 0, column 0); pass --nan zero to set "
        "them to 0"
    )


def test_layer_linearised_file_facts_whole(layered_exr):
    whole = image_info(layered_exr)
    diffuse = image_info(layered_exr, layer="diffuse")
    for info in (whole, diffuse):
        assert info["channels"] == 12 and info["layers"] == ["diffuse", "spec"]
    assert (whole["layer"], diffuse["layer"]) == ("", "diffuse")
    np.testing.assert_allclose(whole["linear_max"], [0.1, 0.2, 0.3], rtol=1e-3)
    np.testing.assert_allclose(diffuse["linear_max"], [0.5, 0.6, 0.7], rtol=1e-3)
    assert diffuse["warnings"][0] == "channels R, G, B, A, Z, spec.R, spec.G, spec.B ignored"
    assert image_info(read_image(layered_exr), layer="diffuse") == diffuse
    with pytest.raises(OptionError) as exc:
        image_info(layered_exr, layer="normals")
    assert str(exc.value) == (
        f"--layer: no layer 'normals' in {layered_exr}; expected one of '', 'diffuse', 'spec'"
    )


def test_upsampling_report(colours_png):
    u = image_info(colours_png, upsampling=True)["upsampling"]
    assert (u["method"], u["colourspace"], u["mode"], u["pixels"]) == (
        "jakob2019", "sRGB", "emission", 12)  # fmt: skip
    assert u["unreachable_pixels"] == 0 and 0 <= u["worst_delta_E"] < 0.01
    assert u["delta_E_threshold"] == 1.0 and u["seconds"] >= 0
    lin = specsource.Job(colours_png, working_space="Rec.2020").linear
    assert upsampling_report(lin)["colourspace"] == "Rec.2020"
    with pytest.raises(OptionError) as exc:
        image_info(colours_png, working_space="ACES2065-1", upsampling=True)
    assert str(exc.value) == (
        "--working-space: 'ACES2065-1' has no spectral model; use sRGB, Rec.2020, ACEScg or "
        "Display P3 with --upsampling"
    )


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rays": 5}, "--rays: not an option of image_info; expected one of: "
                      + ", ".join(IMAGE_OPTIONS)),
        ({"colourspace": "nonsense-space"}, "--colourspace: unknown colour space 'nonsense-space'"),
        ({"gamut": "wrap"}, "--gamut: unknown policy 'wrap'; expected one of clip, error, keep"),
        ({"exposure": "x"}, "--exposure: expected a number, got 'x'"),
    ],
)  # fmt: skip
def test_bad_options(colours_png, options, message):
    with pytest.raises(OptionError) as exc:
        image_info(colours_png, **options)
    assert str(exc.value).startswith(message)
