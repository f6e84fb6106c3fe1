"""The spectral OpenEXR, read back by colour-science's Fichet 2021 reader."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.spectra import upsample, write_spectral_exr
from specsource.spectra.exr import channel_name


@pytest.fixture(scope="module")
def image() -> np.ndarray:
    rng = np.random.default_rng(3)
    img = rng.random((5, 7, 3)) * 4.0
    img[0, 0] = 0.0
    img[1, 2] = [1.0, 0.0, 0.0]
    return img


def test_channel_names():
    assert channel_name(550) == "S0.550,000000nm"
    assert channel_name(552.5, "T") == "T.552,500000nm"


def test_read_back_by_colour(colour, image, tmp_path):
    wl = np.arange(400.0, 701.0, 20.0)
    path = write_spectral_exr(image, tmp_path / "s.exr", wavelengths_nm=wl)
    assert path.is_file()
    comps, spec = colour.io.read_spectral_image_Fichet2021(path, additional_data=True)
    assert spec.is_emissive
    assert list(comps) == ["S0"]
    got_wl, values = comps["S0"]
    np.testing.assert_allclose(got_wl, wl)
    assert values.shape == (5, 7, len(wl))
    want = upsample(image, wavelengths_nm=wl, white_luminance_cd_m2=100.0)
    np.testing.assert_allclose(values, want, rtol=1e-6, atol=1e-12)
    assert np.all(values[0, 0] == 0)


def test_attributes_and_preview(image, tmp_path):
    import OpenEXR

    path = write_spectral_exr(image, tmp_path / "a.exr", wavelengths_nm=[450.0, 550.0, 650.0])
    f = OpenEXR.File(str(path), separate_channels=True)
    header = f.header()
    assert header["spectralLayoutVersion"] == "1.0"
    assert header["emissiveUnits"] == "W.m^-2.sr^-1"
    chans = f.channels()
    assert set(chans) == {"R", "G", "B", "S0.450,000000nm", "S0.550,000000nm", "S0.650,000000nm"}
    np.testing.assert_allclose(chans["R"].pixels, image[:, :, 0].astype(np.float32))
    np.testing.assert_allclose(chans["B"].pixels, image[:, :, 2].astype(np.float32))


def test_reflectance_half_zstd(colour, image, tmp_path):
    img = np.clip(image / 4.0, 0, 1)
    path = write_spectral_exr(
        img,
        tmp_path / "r.exr",
        mode="reflectance",
        half=True,
        compression="zstd",
        method="mallett2019",
    )
    comps, spec = colour.io.read_spectral_image_Fichet2021(path, additional_data=True)
    assert not spec.is_emissive
    wl, values = comps["T"]
    assert len(wl) == 81
    want = upsample(img, "mallett2019", mode="reflectance")
    np.testing.assert_allclose(values, want, atol=1e-3)  # float16


def test_bad_arguments(image, tmp_path):
    with pytest.raises(OptionError, match="H, W, 3"):
        write_spectral_exr(image[0], tmp_path / "x.exr")
    with pytest.raises(OptionError, match="compression"):
        write_spectral_exr(image, tmp_path / "x.exr", compression="jpeg")
    with pytest.raises(OptionError, match="white_luminance_cd_m2"):
        write_spectral_exr(image, tmp_path / "x.exr", white_luminance_cd_m2=None)
    assert not list(tmp_path.iterdir())  # nothing half-written
