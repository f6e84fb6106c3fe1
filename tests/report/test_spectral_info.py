"""``info`` / ``image_info`` on spectral images: the ``spectral`` key and what ``info`` prints."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from specsource.cli.main import main
from specsource.errors import ImageError
from specsource.report.image import INFO_KEYS, image_info


def _fichet(path, layers, rgb=None, extra=(), **attrs):
    """A spectral OpenEXR: ``layers`` = {layer: (wavelengths nm, (H, W, K) values)}."""
    import OpenImageIO as oiio

    names, planes = [], []
    if rgb is not None:
        names += ["R", "G", "B"]
        planes += [rgb[..., i] for i in range(3)]
    for layer, (wl, values) in layers.items():
        for k, w in enumerate(wl):
            names.append(f"{layer}.{str(float(w)).replace('.', ',')}nm")
            planes.append(values[..., k])
    shape = planes[0].shape
    for name in extra:
        names.append(name)
        planes.append(np.zeros(shape, np.float32))
    data = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], "float")
    spec.channelnames = tuple(names)
    for key, value in attrs.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(data) and out.close()
    return path


def _run(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(["info", *args])
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


@pytest.fixture
def mixed_exr(tmp_path):
    """4 x 3 pixels: RGB preview, S0 at 400-700 nm in 50 nm steps, T at the same."""
    wl = [400, 450, 500, 550, 600, 650, 700]
    s0 = np.full((3, 4, 7), 0.25, np.float32)
    s0[0, 0, 0] = np.nan
    s0[2, 3, :] = -0.5
    t = np.full((3, 4, 7), 0.5, np.float32)
    rgb = np.full((3, 4, 3), 0.2, np.float32)
    return _fichet(
        tmp_path / "mixed.exr", {"S0": (wl, s0), "T": (wl, t)}, rgb=rgb,
        emissiveUnits="W.m^-2.sr^-1", spectralLayoutVersion="1.0",
    )  # fmt: skip


def test_spectral_key_of_a_mixed_file(mixed_exr):
    info = image_info(mixed_exr)
    assert list(info)[: len(INFO_KEYS)] == list(INFO_KEYS)
    assert info["channels"] == 3 and info["channel_names"] == ["R", "G", "B"]
    assert info["colourspace"] == "Linear sRGB"  # the RGB preview is still linearised
    s = info["spectral"]
    assert {k: s[k] for k in s if k != "wavelengths_nm"} == {
        "layout": "fichet2021",
        "component": "S0",
        "components": ["S0", "T"],
        "quantity": "radiance",
        "count": 7,
        "min_nm": 400.0,
        "max_nm": 700.0,
        "step_nm": 50.0,
        "uneven": False,
        "units": "W.m^-2.sr^-1",
        "units_source": "file",
        "scale": 1.0,
        "stored_type": "float",
        "value_min": -0.5,
        "value_max": 0.25,
        "nan_samples": 1,
        "nan_pixels": 1,
        "negative_samples": 7,
        "negative_pixels": 1,
        "summary": "S0: 7 wavelengths 400-700 nm (step 50 nm), radiance in W.m^-2.sr^-1",
    }
    assert s["wavelengths_nm"] == [400.0, 450.0, 500.0, 550.0, 600.0, 650.0, 700.0]
    assert info["warnings"][0] == (
        "convert uses the measured spectra (--ignore-spectra converts the RGB channels)"
    )
    t = image_info(mixed_exr, layer="T")["spectral"]
    assert (t["component"], t["quantity"], t["value_max"]) == ("T", "reflectance", 0.5)
    plain = image_info(mixed_exr, ignore_spectra=True)
    assert plain["spectral"] is None
    assert "14 spectral channels ignored (--ignore-spectra)" in plain["warnings"]


def test_bispectral_note_is_short(tmp_path):
    wl = [400.0 + 10 * k for k in range(41)]
    bi = [
        f"T.{str(a).replace('.', ',')}nm.{str(b).replace('.', ',')}nm"
        for i, a in enumerate(wl)
        for b in wl[i + 1 :]
    ]
    values = np.full((2, 2, 41), 0.5, np.float32)
    path = _fichet(tmp_path / "bi.exr", {"T": (wl, values)}, rgb=np.zeros((2, 2, 3)), extra=bi)
    info = image_info(path)
    assert info["channels"] == 3  # 864 in the file
    notes = [w for w in info["warnings"] if "ignored" in w]
    assert notes == [
        "820 bi-spectral re-radiation channels (T.<in>.<out>) ignored; T (41 wavelengths) read"
    ]


def test_spectral_only_file_has_no_linear_facts(tmp_path):
    path = _fichet(tmp_path / "s.exr", {"S0": ([500, 510, 530], np.ones((2, 3, 3), np.float32))})
    info = image_info(path)
    assert list(info)[: len(INFO_KEYS)] == list(INFO_KEYS)
    assert info["channels"] == 0
    assert all(info[k] is None for k in INFO_KEYS[6:] if k != "working_space")
    assert info["spectral"]["uneven"] is True and info["spectral"]["step_nm"] is None
    assert info["warnings"][-1] == (
        "convert uses the measured spectra; the file has no RGB channels"
    )


def test_envi_units_option(tmp_path):
    envi = pytest.importorskip("spectral.io.envi")
    hdr = tmp_path / "c.hdr"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        envi.save_image(
            str(hdr), np.ones((3, 2, 4), np.float32), interleave="bip", ext=".img",
            metadata={"wavelength": [0.4, 0.5, 0.6, 0.7], "wavelength units": "um"},
        )  # fmt: skip
    with pytest.raises(ImageError, match="give --spectral-units"):
        image_info(hdr)
    s = image_info(hdr, spectral_units="W/(m2 sr um)")["spectral"]
    assert (s["layout"], s["units"], s["units_source"], s["scale"]) == (
        "envi", "W/(m2 sr um)", "option", 1e-3,
    )  # fmt: skip
    assert (s["min_nm"], s["max_nm"], s["value_max"]) == (400.0, 700.0, pytest.approx(1e-3))


def test_info_prints_spectral_lines(mixed_exr, capsys):
    code, out, _ = _run(capsys, str(mixed_exr))
    assert code == 0
    lines = {ln.split()[0]: ln.split(None, 1)[1] for ln in out.splitlines() if ln.strip()}
    assert lines["spectral"] == (
        "S0: 7 wavelengths 400-700 nm (step 50 nm), radiance in W.m^-2.sr^-1"
    )
    assert lines["spectral_layers"] == "S0, T"
    assert lines["spectral_values"] == (
        "-0.5 to 0.25 W/(m2 sr nm); NaN/Inf in 1 pixels, negative in 1 pixels"
    )
    code, out, _ = _run(capsys, str(mixed_exr), "--layer", "T", "--json")
    assert code == 0 and json.loads(out)["spectral"]["component"] == "T"
    code, out, _ = _run(capsys, str(mixed_exr), "--layer", "S0")
    assert code == 0 and "S0: 7 wavelengths" in out
