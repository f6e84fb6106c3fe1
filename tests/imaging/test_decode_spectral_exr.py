"""Spectral OpenEXR (Fichet, Pacanowski & Wilkie 2021) decoded to ``Image.spectral``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from specsource.colourspace import linearise
from specsource.errors import ImageError, OptionError
from specsource.imaging import read_image, select_layer
from specsource.imaging.spectral import SpectralCube, parse_spectral_units, wavelength_to_nm
from specsource.imaging.spectral_exr import parse_exr_channels

EVEN = [400.0 + 10.0 * k for k in range(31)]  # 400-700 nm, 10 nm
UNEVEN = [380.0, 400.0, 455.5, 500.0, 610.25, 780.0, 1000.0, 1100.0]


def _values(h: int, w: int, k: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).random((h, w, k), dtype=np.float32) * 5


def test_emissive_even_grid_with_rgb(tmp_path, write_fichet):
    vals = _values(9, 7, len(EVEN))
    rgb = _values(9, 7, 3, seed=1)
    path = write_fichet(
        tmp_path / "e.exr", {"S0": (EVEN, vals)}, rgb=rgb,
        emissiveUnits="W.m^-2.sr^-1", spectralLayoutVersion="1.0",
    )  # fmt: skip
    img = read_image(path)
    assert img.channel_names == ("R", "G", "B")
    np.testing.assert_array_equal(img.pixels, rgb)
    cube = img.spectral
    assert isinstance(cube, SpectralCube)
    assert (cube.layout, cube.component, cube.quantity) == ("fichet2021", "S0", "radiance")
    assert cube.components == ("S0",)
    assert cube.units == "W.m^-2.sr^-1" and cube.scale == 1.0 and cube.units_source == "file"
    assert cube.wavelengths_nm.dtype == np.float64
    np.testing.assert_array_equal(cube.wavelengths_nm, EVEN)
    assert cube.step_nm == 10.0 and cube.shape == (9, 7, 31) and cube.notes == ()
    assert cube.channel_names[0] == "S0.400,0nm"
    np.testing.assert_array_equal(cube.values(), vals)
    np.testing.assert_array_equal(cube.read_rows(3, 5), vals[3:5])
    starts = [s for s, _ in cube.strips(rows=4)]
    assert starts == [0, 4, 8]
    assert cube.describe() == "S0: 31 wavelengths 400-700 nm (step 10 nm), radiance in W.m^-2.sr^-1"


def test_uneven_grid_sorted_by_value_not_name(tmp_path, write_fichet):
    """Channels are stored as sorted strings (1000 before 380): sorted here by wavelength."""
    vals = _values(4, 5, len(UNEVEN))
    path = write_fichet(tmp_path / "u.exr", {"S0": (UNEVEN, vals)}, fmt="half")
    cube = read_image(path).spectral
    assert cube is not None
    np.testing.assert_array_equal(cube.wavelengths_nm, UNEVEN)
    assert cube.step_nm is None and cube.stored_type == "half"
    np.testing.assert_allclose(cube.values(), vals, rtol=1e-3)
    assert "uneven steps" in cube.describe()
    assert cube.notes == (
        "no spectralLayoutVersion attribute: read as the 2021 layout (1.0)",
        "no emissiveUnits attribute: S0 taken as W.m^-2.sr^-1 per nm, the layout's unit",
    )
    assert cube.units_source == "assumed"


def test_reflective_and_spectral_only(tmp_path, write_fichet):
    vals = _values(3, 4, 5) / 5
    path = write_fichet(tmp_path / "t.exr", {"T": ([400, 500, 600, 700, 800], vals)})
    img = read_image(path)
    assert img.pixels.shape == (3, 4, 0) and img.channel_names == ()
    cube = img.spectral
    assert cube is not None and (cube.component, cube.quantity) == ("T", "reflectance")
    assert cube.units == "reflectance" and cube.scale == 1.0
    msg = (
        f"{path}: the file holds spectra only (T: 5 wavelengths 400-800 nm (step 100 nm), "
        "reflectance) and no RGB channels, which rgb3 mode and the RGB stages need; convert "
        "it in spectral mode, which uses the spectra"
    )
    with pytest.raises(ImageError) as exc:
        linearise(img)
    assert str(exc.value) == msg
    with pytest.raises(ImageError) as exc:
        img.code_values_8bit()  # rgb3
    assert str(exc.value) == msg


def test_layer_chooses_s0_or_t_and_rgb_stays(tmp_path, write_fichet):
    s0, t = _values(5, 6, 4), _values(5, 6, 4, seed=2) / 5
    rgb = _values(5, 6, 3, seed=3)
    wl = [450, 550, 650, 750]
    path = write_fichet(tmp_path / "st.exr", {"S0": (wl, s0), "T": (wl, t)}, rgb=rgb)
    default = read_image(path)
    assert default.spectral is not None and default.spectral.component == "S0"
    assert default.spectral.components == ("S0", "T")
    for layer, values in (("S0", s0), ("T", t)):
        img = read_image(path, layer=layer)
        assert img.spectral is not None and img.spectral.component == layer
        np.testing.assert_array_equal(img.spectral.values(), values)
        np.testing.assert_array_equal(img.pixels, rgb)  # the preview, still converted
        assert linearise(img).rgb.shape == (5, 6, 3)
    again = select_layer(select_layer(default, "T"), "S0").spectral
    assert again is not None
    np.testing.assert_array_equal(again.values(), s0)
    with pytest.raises(OptionError) as exc:
        read_image(path, layer="S1")
    assert str(exc.value) == (
        f"--layer: no layer 'S1' in {path}; expected one of '' or the spectral layers 'S0', 'T'"
    )


def test_ignore_spectra_falls_back_to_rgb(tmp_path, write_fichet):
    rgb = _values(2, 3, 3)
    path = write_fichet(tmp_path / "m.exr", {"S0": ([500, 600], _values(2, 3, 2))}, rgb=rgb)
    img = read_image(path, ignore_spectra=True)
    assert img.spectral is None and img.channel_names == ("R", "G", "B")
    assert img.metadata["specsource:spectral_ignored"] == (
        "2 spectral channels ignored (--ignore-spectra)"
    )
    only = write_fichet(tmp_path / "o.exr", {"S0": ([500, 600], _values(2, 3, 2))})
    with pytest.raises(OptionError) as exc:
        read_image(only, ignore_spectra=True)
    assert str(exc.value) == (
        f"--ignore-spectra: {only} holds only spectral channels: no RGB to fall back on"
    )


def test_polarised_and_bispectral_one_short_note(tmp_path, write_fichet):
    h, w = 2, 2
    wl = [400.0 + 20 * k for k in range(12)]
    extra = {}
    for stokes in ("S1", "S2", "S3"):
        for x in wl:
            extra[f"{stokes}.{str(x).replace('.', ',')}nm"] = np.zeros((h, w), np.float32)
    for i, a in enumerate(wl):
        for b in wl[i + 1 :]:
            name = f"T.{str(a).replace('.', ',')}nm.{str(b).replace('.', ',')}nm"
            extra[name] = np.zeros((h, w), np.float32)
    layers = {"S0": (wl, _values(h, w, 12)), "T": (wl, _values(h, w, 12) / 5)}
    path = write_fichet(tmp_path / "p.exr", layers, rgb=_values(h, w, 3), extra=extra)
    img = read_image(path)
    assert img.channel_names == ("R", "G", "B")  # not 3 + 24 + 36 + 66 channels
    note = (
        "36 polarisation channels (S1-S3) and 66 bi-spectral re-radiation channels "
        "(T.<in>.<out>) ignored; S0 (12 wavelengths) and T (12 wavelengths) read"
    )
    assert img.spectral is not None and note in img.spectral.notes
    lin = linearise(img)
    assert not any("ignored" in line for line in lin.warnings)
    np.testing.assert_array_equal(
        read_image(path, layer="T").spectral.values(),
        layers["T"][1],  # type: ignore[union-attr]
    )


def test_channel_names_with_units_and_frequency():
    names = ("S0.0,4um", "S0.5,5e-7m", "S0.600000pm", "S0.461,5THz", "T.550nm", "R")
    layout = parse_exr_channels("x.exr", names)
    assert layout is not None and layout.frequency
    wl, idx, _ = layout.layers["S0"]
    np.testing.assert_allclose(wl, [400.0, 550.0, 600.0, 649.6], atol=0.01)
    assert idx == (0, 1, 2, 3) and layout.spectral == frozenset(range(5))
    assert parse_exr_channels("x.exr", ("R", "G", "B", "diffuse.R")) is None
    with pytest.raises(ImageError) as exc:
        parse_exr_channels("x.exr", ("S0.550nm", "S0.550,0nm"))
    assert str(exc.value) == (
        "x.exr: channels S0.550nm and S0.550,0nm name the same wavelength (550 nm); "
        "expected one channel per wavelength"
    )
    with pytest.raises(ImageError) as exc:
        parse_exr_channels("x.exr", ("S1.550nm", "S2.550nm"))
    assert str(exc.value) == (
        "x.exr: spectral channels without an S0 or T layer (2 channels); "
        "expected S0.<wavelength> (emissive) or T.<wavelength> (reflective) channels"
    )


@pytest.mark.parametrize(
    ("stated", "option", "units", "scale", "source"),
    [
        ("W.m^-2.sr^-1.nm^-1", None, "W.m^-2.sr^-1.nm^-1", 1.0, "file"),
        ("W/(m2 sr um)", None, "W/(m2 sr um)", 1e-3, "file"),
        ("W.m^-2.sr^-1", "uW/(cm2 sr nm)", "uW/(cm2 sr nm)", 0.01, "option"),
        ("lumens", None, "W.m^-2.sr^-1", 1.0, "assumed"),
    ],
)
def test_emissive_units(tmp_path, write_fichet, stated, option, units, scale, source):
    vals = _values(2, 2, 3)
    path = write_fichet(tmp_path / "u.exr", {"S0": ([500, 550, 600], vals)}, emissiveUnits=stated)
    cube = read_image(path, spectral_units=option).spectral
    assert cube is not None
    assert (cube.units, cube.scale, cube.units_source) == (units, scale, source)
    np.testing.assert_allclose(cube.values(), vals * scale, rtol=1e-6)


def test_reflectance_units_refused_for_s0(tmp_path, write_fichet):
    path = write_fichet(tmp_path / "r.exr", {"S0": ([500, 600], _values(2, 2, 2))})
    with pytest.raises(OptionError) as exc:
        read_image(path, spectral_units="reflectance")
    assert str(exc.value) == (
        f"--spectral-units: {path}: the S0 channels hold emission; expected radiance units "
        "such as 'W/(m2 sr nm)', got 'reflectance' (choose the T layer with --layer T)"
    )


def test_nan_and_negative_values_counted(tmp_path, write_fichet):
    vals = _values(4, 4, 3)
    vals[0, 0, 1] = np.nan
    vals[1, 2, 0] = np.inf
    vals[3, 3, :] = -1.0
    cube = read_image(write_fichet(tmp_path / "n.exr", {"S0": ([500, 550, 600], vals)})).spectral
    assert cube is not None
    s = cube.summary()
    assert (s.nan_samples, s.nan_pixels, s.negative_samples, s.negative_pixels) == (2, 2, 3, 1)
    assert s.minimum == -1.0 and s.maximum == pytest.approx(float(np.nanmax(vals[vals < np.inf])))


def test_tiled_file_reads_in_strips(tmp_path, write_fichet):
    vals = _values(37, 21, 6)
    path = write_fichet(tmp_path / "tiled.exr", {"S0": (EVEN[:6], vals)}, tile=16)
    cube = read_image(path).spectral
    assert cube is not None
    np.testing.assert_array_equal(cube.read_rows(5, 33), vals[5:33])
    np.testing.assert_array_equal(np.concatenate([b for _, b in cube.strips(rows=7)]), vals)


def test_truncated_spectral_data_is_a_clear_error(tmp_path, write_fichet):
    path = write_fichet(tmp_path / "cut.exr", {"S0": (EVEN, _values(64, 64, len(EVEN)))})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    cube = read_image(path).spectral  # the header is whole: values are read on demand
    assert cube is not None
    with pytest.raises(ImageError, match=r"corrupt or truncated spectral data \(openexr, rows "):
        cube.values()


def test_colour_science_writer_round_trip(tmp_path):
    """colour 0.4.7's writer (no layout attributes, ``str(λ)`` names, an RGB preview)."""
    pytest.importorskip("colour")
    from colour.io import Specification_Fichet2021, write_spectral_image_Fichet2021

    wl = np.arange(400, 701, 20).astype(np.float64)
    vals = _values(3, 4, wl.size).astype(np.float64)
    path = tmp_path / "colour.exr"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_spectral_image_Fichet2021(
            {"S0": (wl, vals)}, str(path),
            specification=Specification_Fichet2021(is_emissive=True),
        )  # fmt: skip
    img = read_image(path)
    assert img.channel_names == ("R", "G", "B")
    cube = img.spectral
    assert cube is not None and cube.component == "S0"
    np.testing.assert_allclose(cube.wavelengths_nm, wl)
    np.testing.assert_allclose(cube.values(), vals, rtol=1e-6)


@pytest.mark.parametrize(
    ("text", "quantity", "scale"),
    [
        ("W/(m2 sr nm)", "radiance", 1.0),
        ("uW/(cm2 sr nm)", "radiance", 0.01),
        ("µW/(cm² sr nm)", "radiance", 0.01),
        ("W/(m2 sr um)", "radiance", 1e-3),
        ("mW/(cm2 sr um)", "radiance", 0.01),
        ("W m-2 sr-1 nm-1", "radiance", 1.0),
        ("W.m^-2.sr^-1.nm^-1", "radiance", 1.0),
        ("Reflectance", "reflectance", 1.0),
    ],
)
def test_units_vocabulary(text, quantity, scale):
    u = parse_spectral_units(text)
    assert (u.quantity, u.scale, u.text) == (quantity, scale, text)


@pytest.mark.parametrize("text", ["W/(m2 sr)", "lm/m2", "W/(m2 sr nm nm)", "furlongs"])
def test_units_refused(text):
    with pytest.raises(OptionError) as exc:
        parse_spectral_units(text)
    assert str(exc.value) == (
        f"--spectral-units: cannot read the units {text!r}; expected spectral radiance such as "
        "'W/(m2 sr nm)', 'uW/(cm2 sr nm)', 'W/(m2 sr um)' or 'reflectance'"
    )


def test_wavelength_units():
    np.testing.assert_allclose(wavelength_to_nm([0.4, 2.5], "Micrometers"), [400, 2500])
    np.testing.assert_allclose(wavelength_to_nm([25000.0], "Wavenumber"), [400])
    np.testing.assert_allclose(wavelength_to_nm([545.0], "THz"), [550.08], atol=0.01)
    with pytest.raises(ValueError, match="unknown wavelength unit 'parsecs'"):
        wavelength_to_nm([1.0], "parsecs")
