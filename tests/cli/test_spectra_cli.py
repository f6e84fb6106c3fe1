"""``specsource spectra``: pixel plots and the spectral EXR, on generated PNGs of known colours.

The reference for every value is :func:`specsource.spectra.upsample` on the pixel as
:func:`specsource.colourspace.linearise` gives it (the path of ``convert``'s spectral mode),
in spectral radiance with RGB 1 = 100 cd/m².
"""

from __future__ import annotations

import json
import os
import struct
import warnings
import zlib

import numpy as np
import pytest

import specsource
from specsource.colourspace import linearise
from specsource.imaging.decode import read_image
from specsource.spectra import upsample

WL_DEFAULT = np.arange(380.0, 781.0, 5.0)

#: (x, y) → 8-bit sRGB code values of the fixture image; the rest is black.
COLOURS = {
    (0, 0): (255, 0, 0),
    (1, 0): (0, 255, 0),
    (2, 0): (0, 0, 255),
    (0, 1): (255, 255, 255),
    (1, 1): (128, 64, 32),
    (3, 2): (10, 200, 90),
}


def _png(path, pixels: np.ndarray) -> None:
    """A real 8-bit RGB PNG with an sRGB chunk, written byte by byte."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data))
        return struct.pack(">I", len(data)) + kind + data + crc

    h, w, _ = pixels.shape
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"sRGB", b"\x00")
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def _srgb_decode(code: np.ndarray) -> np.ndarray:
    v = np.asarray(code, float) / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@pytest.fixture
def png(tmp_path):
    px = np.zeros((3, 4, 3), np.uint8)  # 4 wide, 3 high
    for (x, y), code in COLOURS.items():
        px[y, x] = code
    path = tmp_path / "colours.png"
    _png(path, px)
    return path


@pytest.fixture
def linear(png):
    return np.asarray(linearise(read_image(png)).rgb, np.float64)


def _files(tmp_path) -> list[str]:
    return sorted(p.name for p in tmp_path.iterdir())


def test_plot_json_values_are_upsample_of_the_linearised_pixel(cli, png, linear, tmp_path):
    import OpenImageIO as oiio

    plot = tmp_path / "plot.png"
    r = cli("spectra", png, "-p", "0,0", "--pixel", "1,1", "-p", "3,2",
            "-m", "jakob2019", "-m", "mallett2019", "-o", plot, "--json")  # fmt: skip
    assert r.code == 0, r.err
    assert r.err == ""
    info = json.loads(r.out)
    assert info["plot"] == str(plot) and info["exr"] is None
    facts = (info["width"], info["height"], info["colourspace"], info["rule"])
    assert facts == (4, 3, "sRGB", "srgb")
    assert info["methods"] == ["jakob2019", "mallett2019"]
    assert (info["interpretation"], info["working_space"], info["white_luminance_cd_m2"]) == (
        "emission", "sRGB", 100.0)  # fmt: skip
    assert info["units"] == "W·m⁻²·sr⁻¹·nm⁻¹"
    np.testing.assert_array_equal(info["wavelengths_nm"], WL_DEFAULT)
    assert [(p["x"], p["y"]) for p in info["pixels"]] == [(0, 0), (1, 1), (3, 2)]
    for p in info["pixels"]:
        rgb = np.array(p["rgb"])
        np.testing.assert_array_equal(rgb, linear[p["y"], p["x"]])
        np.testing.assert_allclose(rgb, _srgb_decode(COLOURS[p["x"], p["y"]]), atol=1e-6)
        assert set(p["spectra"]) == {"jakob2019", "mallett2019"}
        for method, values in p["spectra"].items():
            want = upsample(rgb, method, colourspace="sRGB", wavelengths_nm=WL_DEFAULT,
                            white_luminance_cd_m2=100.0)  # fmt: skip
            np.testing.assert_allclose(values, want, rtol=1e-12, atol=0)
    assert info["upsampling"]["jakob2019"]["n_pixels"] == 3
    # the plot is a real PNG of the documented size
    inp = oiio.ImageInput.open(str(plot))
    assert inp is not None and inp.format_name() == "png"
    assert (inp.spec().width, inp.spec().height) == (960, 560)
    inp.close()
    assert _files(tmp_path) == ["colours.png", "plot.png"]


def test_text_output_and_defaults(cli, png, tmp_path):
    r = cli("spectra", png, "-p", "1,0", "-o", tmp_path / "g.png")
    assert r.code == 0, r.err
    assert r.out == (
        f"wrote {tmp_path / 'g.png'}: 1 pixel(s), jakob2019 (emission, sRGB), "
        "380-780 nm every 5 nm\n"
    )
    assert cli("spectra", png, "-p", "1,0", "-o", tmp_path / "q.png", "-q").out == ""


def test_options_reach_the_library(cli, png, tmp_path):
    """``--json`` is :func:`specsource.write_spectra`'s report; its values per option are
    tested on the library (tests/report/test_pixel_spectra.py)."""
    plot = tmp_path / "r.png"
    r = cli("spectra", png, "-p", "1,1", "-p", "3,2", "-o", plot, "--json", "-m", "MALLETT2019",
            "-m", "smits1999", "--interpretation", "reflectance", "--illuminant", "A",
            "--exposure", "1", "--white-luminance", "250", "--wavelength-range", "400,700",
            "--step", "12.5", "--nan", "zero", "--gamut", "keep")  # fmt: skip
    assert r.code == 0, r.err
    want = specsource.pixel_spectra(
        png, ["1,1", (3, 2)], methods=["mallett2019", "smits1999"], step_nm=12.5,
        interpretation="reflectance", illuminant="A", exposure=1, white_luminance=250,
        wavelength_range="400,700", nan="zero", gamut="keep",
    )  # fmt: skip
    assert json.loads(r.out) == want | {"plot": str(plot)}
    assert want["illuminant"] == "A" and want["exposure_ev"] == 1.0

    r = cli("spectra", png, "-p", "3,2", "-o", tmp_path / "f.png", "--json", "--refine", "1",
            "-m", "jakob2019", "-m", "smits1999", "--working-space", "sRGB",
            "--colourspace", "sRGB")  # fmt: skip
    assert r.code == 0, r.err
    want = specsource.pixel_spectra(png, [(3, 2)], methods=["jakob2019", "smits1999"], refine=1,
                                    working_space="sRGB", colourspace="sRGB")  # fmt: skip
    assert json.loads(r.out) == want | {"plot": str(tmp_path / "f.png")}
    assert want["refine"] == 1


def test_exr_reads_back_with_colour(cli, png, linear, tmp_path):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r'.*"Matplotlib" related API')
        import colour

    out = tmp_path / "spectral.exr"
    r = cli("spectra", png, "--exr", out, "--wavelength-range", "400,700", "--step", "10",
            "-p", "0,1", "--json")  # fmt: skip
    assert r.code == 0, r.err
    info = json.loads(r.out)
    wl = np.arange(400.0, 701.0, 10.0)
    assert info["plot"] is None
    exr = info["exr"]
    facts = (exr["path"], exr["width"], exr["height"], exr["spectral_channels"])
    assert facts == (str(out), 4, 3, 31)
    assert exr["channels"][0] == "S0.400,000000nm" and exr["channels"][-4:] == [
        "S0.700,000000nm", "R", "G", "B"]  # fmt: skip
    assert exr["bytes"] == out.stat().st_size
    comps, spec = colour.io.read_spectral_image_Fichet2021(out, additional_data=True)
    assert spec.is_emissive and list(comps) == ["S0"]
    got_wl, values = comps["S0"]
    np.testing.assert_allclose(got_wl, wl)
    assert values.shape == (3, 4, 31)
    want = upsample(linear, wavelengths_nm=wl, white_luminance_cd_m2=100.0)
    np.testing.assert_allclose(values, want, rtol=1e-6, atol=1e-12)
    assert np.all(values[2, 0] == 0)  # black
    # the JSON's pixel is the EXR's pixel
    np.testing.assert_allclose(info["pixels"][0]["spectra"]["jakob2019"], values[1, 0], rtol=1e-6)
    assert _files(tmp_path) == ["colours.png", "spectral.exr"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-p", "4,0", "-o", "{plot}"], "--pixel: 4,0 is outside the 4×3 image of {png} (x 0..3, y 0..2)"),
        (["-p", "0,3", "--exr", "{exr}"], "--pixel: 0,3 is outside the 4×3 image of {png} (x 0..3, y 0..2)"),
        (["-p", "-1,0", "-o", "{plot}"], "--pixel: -1,0 is outside the 4×3 image of {png} (x 0..3, y 0..2)"),
        (["-p", "1;2", "-o", "{plot}"], "--pixel: expected X,Y (column, row: whole numbers from 0), got '1;2'"),
        (["-p", "0,0"], "--output: give -o PLOT.png (with --pixel) or --exr OUT.exr"),
        (["-p", "0,0", "-o", "{plot}", "--exr", "{exr}"], "--output: give -o PLOT.png (with --pixel) or --exr OUT.exr, not both"),
        (["-o", "{plot}"], "--pixel: no pixels given; expected at least one X,Y for the plot"),
        (["-p", "0,0", "-o", "{exr}"], "--output: {exr}: the plot is a PNG; expected a .png name (--exr writes an EXR)"),
        (["-p", "0,0", "-o", "{plot}", "-m", "magic"], "method: unknown upsampling method 'magic'; expected one of jakob2019, mallett2019, otsu2018, smits1999"),
        (["--exr", "{exr}", "-m", "jakob2019", "-m", "smits1999"], "--method: --exr takes one method, got 2 (jakob2019, smits1999)"),
        (["-p", "0,0", "-o", "{plot}", "-m", "otsu2018"], "--method: otsu2018 takes --interpretation reflectance only, not emission"),
        (["-p", "0,0", "-o", "{plot}", "-m", "mallett2019", "--working-space", "Rec.2020"], "--working-space: mallett2019 is defined for sRGB only, not Rec.2020"),
        (["-p", "0,0", "-o", "{plot}", "--working-space", "ACES2065-1"], "--working-space: 'ACES2065-1' has no spectral model; use sRGB, Rec.2020, ACEScg or Display P3"),
        (["-p", "0,0", "-o", "{plot}", "-m", "smits1999", "--refine", "1"], "--refine: applies to jakob2019 only, not smits1999"),
        (["-p", "0,0", "-o", "{plot}", "--illuminant", "A"], "--illuminant: applies to --interpretation reflectance only"),
        (["-p", "0,0", "-o", "{plot}", "--interpretation", "transmission"], "--interpretation: expected one of emission, reflectance, got 'transmission'"),
        (["-p", "0,0", "-o", "{plot}", "--wavelength-range", "700,400"], "--wavelength-range: expected MIN < MAX within 360-830 nm, got 700,400"),
        (["-p", "0,0", "-o", "{plot}", "--step", "0"], "--step: expected a positive step of at most 400 nm (the range), got 0.0"),
        (["-p", "0,0", "-o", "{plot}", "--step", "0.05"], "--step: 0.05 nm gives 8001 wavelengths over 380-780 nm; expected at most 5000"),
        (["-p", "0,0", "-o", "{nowhere}"], "--output: {nowhere}: directory {nowhere_dir} does not exist"),
        (["--exr", "{nowhere_exr}"], "--exr: {nowhere_exr}: directory {nowhere_dir} does not exist"),
    ],
)  # fmt: skip
def test_errors_are_one_line_exit_2_and_write_nothing(cli, png, tmp_path, args, message):
    names = {
        "plot": tmp_path / "plot.png",
        "exr": tmp_path / "out.exr",
        "png": png,
        "nowhere": tmp_path / "no" / "plot.png",
        "nowhere_exr": tmp_path / "no" / "out.exr",
        "nowhere_dir": tmp_path / "no",
    }
    r = cli("spectra", png, *[a.format(**names) for a in args])
    assert r.code == 2, r.err
    assert r.err == f"specsource: error: {message.format(**names)}\n"
    assert r.out == ""
    assert _files(tmp_path) == ["colours.png"]


def test_unreadable_image_exits_1(cli, tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    r = cli("spectra", bad, "-p", "0,0", "-o", tmp_path / "plot.png")
    assert r.code == 1 and r.err.startswith(f"specsource: error: {bad}: ")
    assert r.err.count("\n") == 1
    # options are checked before the image is read
    r = cli("spectra", bad, "-p", "0,0", "-o", tmp_path / "plot.png", "-m", "otsu2018")
    assert r.code == 2 and r.err.startswith("specsource: error: --method: otsu2018 takes")
    assert _files(tmp_path) == ["bad.png"]


@pytest.mark.parametrize("kind", ["plot", "exr"])
def test_failed_write_leaves_nothing(cli, png, tmp_path, monkeypatch, kind):
    """A failure at the last step (the rename) removes the temporary file."""
    real = os.replace

    def failing(src, dst):
        assert os.path.getsize(src) > 0  # the temporary file was written in full
        raise PermissionError(13, "Permission denied", str(dst))

    monkeypatch.setattr(os, "replace", failing)
    target = tmp_path / ("plot.png" if kind == "plot" else "out.exr")
    args = ["-p", "0,0", "-o", target] if kind == "plot" else ["--exr", target]
    r = cli("spectra", png, *args)
    monkeypatch.setattr(os, "replace", real)
    assert r.code == 1
    assert r.err == f"specsource: error: {target}: Permission denied\n"
    assert _files(tmp_path) == ["colours.png"]


def test_inspect_prints_the_sidecar_upsampling_report(cli, tmp_path):
    from specsource.formats import open_writer, write_sidecar
    from specsource.rays import RayBatch

    path = tmp_path / "rays.sdf"
    z = np.zeros(2)
    with open_writer(path) as w:
        w.write(RayBatch(x_mm=[0, 1], y_mm=z, z_mm=z, l=z, m=z, n=z + 1, flux=[1, 1],
                         wavelength_nm=[500, 600]))  # fmt: skip
    report = {
        "method": "jakob2019", "colourspace": "Rec.2020", "mode": "emission", "n_pixels": 400,
        "n_unreachable": 7, "worst_delta_E": 10.43, "delta_E_threshold": 1.0,
        "n_out_of_range": 0, "min_value": None, "max_value": None, "n_near_black": 0,
        "notes": ["ΔE00 against the 1 nm reference"],
    }  # fmt: skip
    write_sidecar(path, {"spectral": {"upsample": report}})
    r = cli("inspect", path)
    assert r.code == 0, r.err
    lines = r.out.splitlines()
    i = lines.index("sidecar     yes")
    assert lines[i + 1 :] == [
        "upsampling  jakob2019 emission in Rec.2020, 400 pixels: 7 unreachable (ΔE00 > 1), "
        "worst ΔE00 10.4",
        "            ΔE00 against the 1 nm reference",
    ]


def test_top_level_exports():
    import specsource.colourspace as cs
    import specsource.spectra as spectra

    assert specsource.upsample is spectra.upsample
    assert specsource.upsample_coefficients is spectra.upsample_coefficients
    assert specsource.UPSAMPLE_METHODS is spectra.UPSAMPLE_METHODS
    assert specsource.linearise is cs.linearise
    assert {"upsample", "upsample_coefficients", "UPSAMPLE_METHODS", "linearise"} <= set(
        specsource.__all__
    )
