"""``specsource.pixel_spectra`` and ``specsource.write_spectra``: values, files and errors.

The reference for every value is :func:`specsource.spectra.upsample` on the pixel as the job's
linearisation gives it (the path of ``convert``'s spectral mode).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import specsource
from specsource.errors import OptionError, SpecsourceError
from specsource.imaging.decode import read_image
from specsource.report.spectra import (
    SPECTRA_OPTIONS,
    UNITS,
    parse_pixel,
    pixel_spectra,
    wavelength_grid,
    write_spectra,
)
from specsource.spectra import upsample

WL_DEFAULT = np.arange(380.0, 781.0, 5.0)


@pytest.fixture
def linear(colours_png):
    return np.asarray(specsource.Job(colours_png).linear.rgb, np.float64)


def _files(path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


def test_top_level_exports():
    assert specsource.pixel_spectra is pixel_spectra
    assert specsource.write_spectra is write_spectra
    assert {"pixel_spectra", "write_spectra"} <= set(specsource.__all__)


def test_parse_pixel():
    assert parse_pixel("3,2") == (3, 2) and parse_pixel(" 0 , 10 ") == (0, 10)
    for bad in ("1;2", "1,2,3", "x,1", ""):
        with pytest.raises(OptionError) as exc:
            parse_pixel(bad)
        assert str(exc.value) == (
            f"--pixel: expected X,Y (column, row: whole numbers from 0), got {bad!r}"
        )


def test_wavelength_grid():
    assert wavelength_grid((380.0, 780.0), 5.0).tolist() == WL_DEFAULT.tolist()
    assert wavelength_grid((400.0, 700.0), 12.5).tolist() == np.arange(400.0, 700.1, 12.5).tolist()
    assert wavelength_grid((400.0, 700.0), 299.0).tolist() == [400.0, 699.0]
    assert wavelength_grid((400.0, 700.0), 0.1)[-1] == 700.0  # the end is kept despite rounding
    for step, message in [
        (0.0, "--step: expected a positive step of at most 400 nm (the range), got 0.0"),
        (401.0, "--step: expected a positive step of at most 400 nm (the range), got 401.0"),
        (float("nan"), "--step: expected a positive step of at most 400 nm (the range), got nan"),
        (0.05, "--step: 0.05 nm gives 8001 wavelengths over 380-780 nm; expected at most 5000"),
    ]:
        with pytest.raises(OptionError) as exc:
            wavelength_grid((380.0, 780.0), step)
        assert str(exc.value) == message


def test_values_are_upsample_of_the_linearised_pixel(colours_png, colours, linear, tmp_path):
    s = pixel_spectra(colours_png, [(0, 0), "1,1", (3, 2)], methods=["jakob2019", "MALLETT2019"])
    assert _files(tmp_path) == ["colours.png"]  # nothing written
    facts = (s["image"], s["width"], s["height"], s["frame"], s["colourspace"], s["rule"])
    assert facts == (str(colours_png), 4, 3, 0, "sRGB", "srgb")
    assert (s["working_space"], s["white_luminance_cd_m2"], s["exposure_ev"]) == (
        "sRGB",
        100.0,
        0.0,
    )
    assert (s["interpretation"], s["illuminant"], s["refine"], s["units"]) == (
        "emission", None, 0, UNITS)  # fmt: skip
    assert s["methods"] == ["jakob2019", "mallett2019"]
    assert (s["plot"], s["exr"], s["warnings"]) == (None, None, [])
    assert s["wavelengths_nm"] == WL_DEFAULT.tolist()
    assert [(p["x"], p["y"]) for p in s["pixels"]] == [(0, 0), (1, 1), (3, 2)]
    for p in s["pixels"]:
        rgb = np.array(p["rgb"])
        np.testing.assert_array_equal(rgb, linear[p["y"], p["x"]])
        assert set(p["spectra"]) == {"jakob2019", "mallett2019"}
        for method, values in p["spectra"].items():
            want = upsample(rgb, method, wavelengths_nm=WL_DEFAULT, white_luminance_cd_m2=100.0)
            np.testing.assert_allclose(values, want, rtol=1e-12, atol=0)
    assert s["upsampling"]["jakob2019"]["n_pixels"] == 3
    # one method by name; no pixels: the image facts only
    one = pixel_spectra(colours_png, [], methods="smits1999")
    assert (one["methods"], one["pixels"], one["upsampling"]) == (["smits1999"], [], {})


def test_options_follow_convert(colours_png, linear):
    """Reflectance under an illuminant, exposure, white luminance, refinement, a grid."""
    s = pixel_spectra(colours_png, ["1,1"], methods=["mallett2019"], step_nm=12.5,
                      interpretation="reflectance", illuminant="A", exposure=1,
                      white_luminance=250, wavelength_range="400,700")  # fmt: skip
    wl = np.arange(400.0, 700.1, 12.5)
    assert s["wavelengths_nm"] == wl.tolist()
    assert (s["illuminant"], s["white_luminance_cd_m2"], s["exposure_ev"]) == ("A", 250.0, 1.0)
    rgb = np.minimum(linear[1, 1] * 2.0, 1.0)
    np.testing.assert_allclose(s["pixels"][0]["rgb"], rgb, rtol=1e-6)
    want = upsample(np.array(s["pixels"][0]["rgb"]), "mallett2019", mode="reflectance",
                    illuminant="A", wavelengths_nm=wl, white_luminance_cd_m2=250.0)  # fmt: skip
    np.testing.assert_allclose(s["pixels"][0]["spectra"]["mallett2019"], want, rtol=1e-12)

    s = pixel_spectra(colours_png, [(3, 2)], methods=["jakob2019", "smits1999"], refine=1)
    assert s["refine"] == 1
    rgb = linear[2, 3]
    want = upsample(rgb, refine=1, wavelengths_nm=WL_DEFAULT, white_luminance_cd_m2=100.0)
    np.testing.assert_allclose(s["pixels"][0]["spectra"]["jakob2019"], want, rtol=1e-12)
    want = upsample(rgb, "smits1999", wavelengths_nm=WL_DEFAULT, white_luminance_cd_m2=100.0)
    np.testing.assert_allclose(s["pixels"][0]["spectra"]["smits1999"], want, rtol=1e-12)


def test_reflectance_above_one_is_clipped_with_a_note(colours_png):
    s = pixel_spectra(colours_png, [(0, 1)], interpretation="reflectance", exposure=1)
    assert s["pixels"][0]["rgb"] == [1.0, 1.0, 1.0] and s["illuminant"] == "D65"
    assert s["warnings"] == ["5 pixels above 1 were clipped for --interpretation reflectance"]


def test_a_decoded_image_gives_the_same_spectra(colours_png):
    a = pixel_spectra(colours_png, [(1, 1)])
    b = pixel_spectra(read_image(colours_png), [(1, 1)])
    assert a == b


def test_write_plot_and_exr(colours_png, tmp_path):
    import OpenImageIO as oiio

    plot = tmp_path / "plot.png"
    s = write_spectra(colours_png, ["0,0"], plot=plot, methods=["jakob2019", "smits1999"])
    assert s["plot"] == str(plot) and s["exr"] is None
    inp = oiio.ImageInput.open(str(plot))
    assert inp is not None and (inp.spec().width, inp.spec().height) == (960, 560)
    inp.close()
    exr = tmp_path / "cube.exr"
    s = write_spectra(colours_png, exr=str(exr), step_nm=100, wavelength_range="400,700")
    assert s["plot"] is None and s["pixels"] == []
    assert s["exr"] == {
        "path": str(exr), "width": 4, "height": 3,
        "channels": ["S0.400,000000nm", "S0.500,000000nm", "S0.600,000000nm", "S0.700,000000nm",
                     "R", "G", "B"],
        "spectral_channels": 4, "bytes": exr.stat().st_size,
    }  # fmt: skip
    assert _files(tmp_path) == ["colours.png", "cube.exr", "plot.png"]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda p, d: pixel_spectra(p, [(4, 0)]),
         "--pixel: 4,0 is outside the 4×3 image of {png} (x 0..3, y 0..2)"),
        (lambda p, d: pixel_spectra(p, ["0,-1"]),
         "--pixel: 0,-1 is outside the 4×3 image of {png} (x 0..3, y 0..2)"),
        (lambda p, d: pixel_spectra(p, [(0, 0)], rays=5),
         "--rays: not an option of spectra; expected one of: " + ", ".join(SPECTRA_OPTIONS)),
        (lambda p, d: pixel_spectra(p, [(0, 0)], method="smits1999"),
         "--method: not an option of spectra; expected one of: " + ", ".join(SPECTRA_OPTIONS)),
        (lambda p, d: pixel_spectra(p, [(0, 0)], methods=["magic"]),
         "method: unknown upsampling method 'magic'; expected one of jakob2019, mallett2019, "
         "otsu2018, smits1999"),
        (lambda p, d: pixel_spectra(p, [(0, 0)], methods="otsu2018"),
         "--method: otsu2018 takes --interpretation reflectance only, not emission"),
        (lambda p, d: pixel_spectra(p, [(0, 0)], methods="smits1999", refine=1),
         "--refine: applies to jakob2019 only, not smits1999"),
        (lambda p, d: pixel_spectra(p, [(0, 0)], working_space="ACES2065-1"),
         "--working-space: 'ACES2065-1' has no spectral model; use sRGB, Rec.2020, ACEScg or "
         "Display P3"),
        (lambda p, d: write_spectra(p, [(0, 0)]),
         "--output: give -o PLOT.png (with --pixel) or --exr OUT.exr"),
        (lambda p, d: write_spectra(p, [(0, 0)], plot=d / "a.png", exr=d / "a.exr"),
         "--output: give -o PLOT.png (with --pixel) or --exr OUT.exr, not both"),
        (lambda p, d: write_spectra(p, plot=d / "a.png"),
         "--pixel: no pixels given; expected at least one X,Y for the plot"),
        (lambda p, d: write_spectra(p, [(0, 0)], plot=d / "a.jpg"),
         "--output: {dir}/a.jpg: the plot is a PNG; expected a .png name (--exr writes an EXR)"),
        (lambda p, d: write_spectra(p, exr=d / "no" / "a.exr"),
         "--exr: {dir}/no/a.exr: directory {dir}/no does not exist"),
        (lambda p, d: write_spectra(p, exr=d / "a.exr", methods=["jakob2019", "smits1999"]),
         "--method: --exr takes one method, got 2 (jakob2019, smits1999)"),
    ],
)  # fmt: skip
def test_errors_write_nothing(colours_png, tmp_path, call, message):
    with pytest.raises(OptionError) as exc:
        call(colours_png, tmp_path)
    assert str(exc.value) == message.format(png=colours_png, dir=tmp_path)
    assert _files(tmp_path) == ["colours.png"]


def test_options_are_checked_before_the_image_is_read(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    with pytest.raises(OptionError, match=r"^--method: otsu2018 takes"):
        pixel_spectra(bad, [(0, 0)], methods="otsu2018")
    with pytest.raises(SpecsourceError, match="^" + re.escape(f"{bad}: ")):
        pixel_spectra(bad, [(0, 0)])
