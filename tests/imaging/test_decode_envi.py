"""ENVI hyperspectral cubes (``.hdr`` + data) decoded through Spectral Python."""

from __future__ import annotations

import builtins
import os
import warnings

import numpy as np
import pytest

from specsource.colourspace import linearise
from specsource.errors import ImageError, OptionError
from specsource.imaging import read_image

WL = [400.0, 450.0, 500.0, 550.0, 600.0, 650.0]
EXAMPLES = "'W/(m2 sr nm)', 'uW/(cm2 sr nm)', 'W/(m2 sr um)' or 'reflectance'"


def _cube(h: int = 7, w: int = 5, k: int = len(WL)) -> np.ndarray:
    y, x, b = np.mgrid[0:h, 0:w, 0:k]
    return (100 * y + 10 * x + b).astype(np.float32)


def _save(envi, path, data, *, interleave="bsq", byteorder=0, dtype=None, **metadata):
    md = {"wavelength": WL[: data.shape[2]], "wavelength units": "nm"} | metadata
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        envi.save_image(
            str(path), data, dtype=dtype or data.dtype, interleave=interleave,
            byteorder=byteorder, force=True, ext=".img", metadata=md,
        )  # fmt: skip
    return path


@pytest.mark.parametrize("interleave", ["bsq", "bil", "bip"])
@pytest.mark.parametrize("byteorder", [0, 1])
def test_interleaves_and_byte_orders(tmp_path, envi, interleave, byteorder):
    data = _cube()
    hdr = _save(
        envi, tmp_path / f"c_{interleave}{byteorder}.hdr", data, interleave=interleave,
        byteorder=byteorder, **{"data units": "W/(m2 sr um)"},
    )  # fmt: skip
    img = read_image(hdr)
    assert img.format == "envi" and img.pixels.shape == (7, 5, 0)
    assert img.metadata["envi:interleave"] == interleave
    assert img.metadata["envi:byte_order"] == byteorder
    cube = img.spectral
    assert cube is not None
    assert (cube.layout, cube.component, cube.quantity) == ("envi", "", "radiance")
    assert (cube.units, cube.scale, cube.units_source) == ("W/(m2 sr um)", 1e-3, "file")
    np.testing.assert_array_equal(cube.wavelengths_nm, WL)
    np.testing.assert_allclose(cube.values(), data * 1e-3, rtol=1e-6)
    np.testing.assert_allclose(cube.read_rows(2, 4), data[2:4] * 1e-3, rtol=1e-6)
    assert cube.describe() == "6 wavelengths 400-650 nm (step 50 nm), radiance in W/(m2 sr um)"


def test_data_file_given_and_mixed_case_interleave(tmp_path, envi):
    """``interleave = Bil`` is BIL (Spectral Python would read it as BSQ)."""
    data = _cube()
    hdr = _save(envi, tmp_path / "m.hdr", data, interleave="bil", **{"data units": "W/(m2 sr nm)"})
    text = hdr.read_text().replace("interleave = bil", "interleave = Bil")
    hdr.write_text(text)
    img = read_image(tmp_path / "m.img")  # the data file: its header is found beside it
    assert img.spectral is not None
    np.testing.assert_array_equal(img.spectral.values(), data)


def test_reflectance_scale_factor_int16_micrometres_uneven(tmp_path, envi):
    wl_um = [0.45, 0.4, 0.55, 0.9, 2.2]  # unsorted, uneven, in micrometres
    data = (_cube(k=5) * 10).astype(np.int16)
    hdr = _save(
        envi, tmp_path / "r.hdr", data, dtype=np.int16,
        **{"wavelength": wl_um, "wavelength units": "Micrometers",
           "reflectance scale factor": 10000, "fwhm": [0.01] * 5},
    )  # fmt: skip
    cube = read_image(hdr).spectral
    assert cube is not None and cube.quantity == "reflectance" and cube.units == "reflectance"
    np.testing.assert_allclose(cube.wavelengths_nm, [400, 450, 550, 900, 2200])
    assert cube.step_nm is None and cube.stored_type == "int16"
    assert cube.fwhm_nm is not None
    np.testing.assert_allclose(cube.fwhm_nm, 10.0)
    expected = data[..., [1, 0, 2, 3, 4]].astype(np.float32) / 10000
    np.testing.assert_allclose(cube.values(), expected, rtol=1e-6)


def test_gain_offset_bbl_and_ignore_value(tmp_path, envi):
    data = _cube(k=4).astype(np.uint16)
    data[0, 0, 2] = 65535
    hdr = _save(
        envi, tmp_path / "g.hdr", data, dtype=np.uint16,
        **{"data gain values": [2, 2, 2, 2], "data offset values": [1, 1, 1, 1],
           "bbl": [1, 0, 1, 1], "data ignore value": 65535, "data units": "uW/(cm2 sr nm)"},
    )  # fmt: skip
    cube = read_image(hdr).spectral
    assert cube is not None
    np.testing.assert_array_equal(cube.wavelengths_nm, [400, 500, 550])
    v = cube.values()
    expected = (data[..., [0, 2, 3]].astype(np.float32) * 2 + 1) * 0.01
    assert np.isnan(v[0, 0, 1])
    expected[0, 0, 1] = np.nan
    np.testing.assert_allclose(v, expected, rtol=1e-6)
    assert cube.notes == (
        "1 bands marked bad (bbl) dropped",
        "samples equal to the data ignore value 65535 read as NaN",
        "data gain/offset values applied",
    )
    s = cube.summary()
    assert (s.nan_samples, s.nan_pixels) == (1, 1)


def test_unknown_units_refused_unless_stated(tmp_path, envi):
    hdr = _save(envi, tmp_path / "u.hdr", _cube())
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: the cube does not state its units (no 'reflectance scale factor' or "
        f"'data units' in the header); give --spectral-units, e.g. {EXAMPLES}"
    )
    cube = read_image(hdr, spectral_units="uW/(cm2 sr nm)").spectral
    assert cube is not None and (cube.scale, cube.units_source) == (0.01, "option")
    np.testing.assert_allclose(cube.values(), _cube() * 0.01, rtol=1e-6)
    refl = read_image(hdr, spectral_units="reflectance").spectral
    assert refl is not None and refl.quantity == "reflectance"
    bad = _save(envi, tmp_path / "b.hdr", _cube(), **{"data units": "counts"})
    with pytest.raises(ImageError) as exc:
        read_image(bad)
    assert str(exc.value) == (
        f"{bad}: ENVI header: data units = 'counts' not understood; give --spectral-units, "
        f"e.g. {EXAMPLES}"
    )


def test_truncated_data_file(tmp_path, envi):
    hdr = _save(envi, tmp_path / "t.hdr", _cube(), **{"data units": "W/(m2 sr nm)"})
    os.truncate(tmp_path / "t.img", 100)
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: ENVI data file t.img is truncated: 100 bytes, expected 840 "
        "(7 lines x 5 samples x 6 bands of float32)"
    )


def test_header_problems(tmp_path, envi):
    hdr = _save(envi, tmp_path / "h.hdr", _cube(), **{"data units": "W/(m2 sr nm)"})
    text = hdr.read_text()
    hdr.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("byte order")))
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: ENVI header lacks 'byte order'; expected samples, lines, bands, data type, "
        "interleave and byte order"
    )
    hdr.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("wavelength")))
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: ENVI header has no 'wavelength' list; expected one wavelength per band"
    )
    os.remove(tmp_path / "h.img")
    hdr.write_text(text)
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: no ENVI data file beside the header; expected the header's name without "
        ".hdr, or with .img, .dat, .raw, .bin or the interleave"
    )


def test_layer_and_ignore_spectra_refused(tmp_path, envi):
    hdr = _save(envi, tmp_path / "o.hdr", _cube(), **{"data units": "W/(m2 sr nm)"})
    with pytest.raises(OptionError) as exc:
        read_image(hdr, layer="S0")
    assert str(exc.value) == (
        f"--layer: {hdr} is an ENVI cube, with one layer; --layer applies to OpenEXR files"
    )
    with pytest.raises(OptionError) as exc:
        read_image(hdr, ignore_spectra=True)
    assert str(exc.value) == (
        f"--ignore-spectra: {hdr} is an ENVI cube: it has no RGB channels to fall back on"
    )
    img = read_image(hdr)
    with pytest.raises(ImageError, match="the file holds spectra only"):
        linearise(img)


def test_without_spectral_python(tmp_path, envi, monkeypatch):
    hdr = _save(envi, tmp_path / "n.hdr", _cube(), **{"data units": "W/(m2 sr nm)"})
    real = builtins.__import__

    def no_spectral(name, *args, **kwargs):
        if name == "spectral" or name.startswith("spectral."):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_spectral)
    with pytest.raises(ImageError) as exc:
        read_image(hdr)
    assert str(exc.value) == (
        f"{hdr}: reading ENVI cubes needs Spectral Python: pip install 'specsource[envi]'"
    )


def test_radiance_hdr_is_not_envi(tmp_path, write_oiio):
    """A Radiance ``.hdr`` picture is still an RGB image."""
    path = write_oiio(tmp_path / "pic.hdr", np.full((2, 3, 3), 0.5, np.float32))
    img = read_image(path)
    assert img.format == "hdr" and img.spectral is None


def test_probe_image_reads_the_header_only(tmp_path, envi):
    from specsource.imaging import probe_image

    hdr = _save(envi, tmp_path / "p.hdr", _cube())  # no units: probing does not need them
    info = probe_image(hdr)
    assert (info.format, info.width, info.height, info.channels, info.frames) == (
        "envi", 5, 7, 0, 1,
    )  # fmt: skip
    assert info.bit_depth == 32 and info.is_float
