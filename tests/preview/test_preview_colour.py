"""Colour of rendered irradiance: CMFs per ray, sRGB display, PNG and spectral EXR output."""

from __future__ import annotations

import numpy as np
import pytest
from previewkit import read_png

from specsource.colourspace._colour import import_colour
from specsource.errors import SpecsourceError
from specsource.preview.colour import (
    SRGB_FROM_XYZ,
    auto_exposure_ev,
    cmfs_at,
    srgb_encode,
    write_png,
    xyz_to_srgb8,
)
from specsource.preview.exr import fichet_channel_name, write_spectral_exr


def test_cmfs_are_colour_sciences_table_interpolated():
    colour = import_colour()
    table = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    np.testing.assert_allclose(
        cmfs_at(np.array([555.0, 600.0])), table[np.array([555, 600])], rtol=1e-12
    )
    mid = cmfs_at(np.array([555.5]))[0]
    np.testing.assert_allclose(mid, 0.5 * (table[555] + table[556]), rtol=1e-12)
    np.testing.assert_array_equal(cmfs_at(np.array([300.0, 900.0])), 0.0)


def test_white_maps_to_white_and_exposure():
    colour = import_colour()
    white = colour.xy_to_XYZ([0.3127, 0.3290])  # D65, Y = 1
    img, ev = xyz_to_srgb8(np.broadcast_to(white, (2, 3, 3)), 0.0)
    assert ev == 0.0
    np.testing.assert_array_less(np.abs(img.astype(int) - 255), 2)
    half, _ = xyz_to_srgb8(np.broadcast_to(white, (1, 1, 3)), -1.0)
    assert int(half[0, 0, 1]) == round(255 * float(srgb_encode(0.5)))
    xyz = np.zeros((4, 4, 3))
    xyz[..., 1] = np.arange(16).reshape(4, 4) * 1e-3
    ev = auto_exposure_ev(xyz)
    assert 2**ev * np.percentile(xyz[..., 1][xyz[..., 1] > 0], 99) == pytest.approx(1.0)
    assert auto_exposure_ev(np.zeros((2, 2, 3))) == 0.0
    assert np.allclose(SRGB_FROM_XYZ @ white, 1.0, atol=1e-3)


def test_png_is_written_atomically_with_its_shape(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (5, 7, 3)).astype(np.uint8)
    out = write_png(tmp_path / "a.png", img)
    np.testing.assert_array_equal(read_png(out), img)
    grey = write_png(tmp_path / "g.png", img[..., 0])  # a 2-D array is written as (H, W, 1)
    np.testing.assert_array_equal(read_png(grey)[..., 0], img[..., 0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "g.png"]
    with pytest.raises(SpecsourceError, match="does not exist"):
        write_png(tmp_path / "missing" / "a.png", img)


def test_spectral_exr_layout_and_strided_input(tmp_path):
    import OpenEXR

    assert fichet_channel_name(550) == "S0.550,000000nm"
    assert fichet_channel_name(463.25) == "S0.463,250000nm"
    rng = np.random.default_rng(1)
    cube = rng.random((4, 6, 3)).astype(np.float32).transpose(2, 0, 1)  # strided bands
    rgb = rng.random((4, 6, 3)).astype(np.float32)
    path = write_spectral_exr(
        tmp_path / "s.exr", cube, [464.0, 549.0, 611.0], rgb=rgb, attributes={"EV": 1.5}
    )
    f = OpenEXR.File(str(path), separate_channels=True)
    header, channels = f.header(), f.channels()
    assert header["spectralLayoutVersion"] == "1.0" and header["emissiveUnits"] == "W.m^-2"
    assert header["EV"] == pytest.approx(1.5)
    for k, wl in enumerate((464.0, 549.0, 611.0)):
        np.testing.assert_array_equal(channels[fichet_channel_name(wl)].pixels, cube[k])
    np.testing.assert_array_equal(channels["G"].pixels, rgb[..., 1])
    with pytest.raises(ValueError, match="twice"):
        write_spectral_exr(tmp_path / "d.exr", cube[:2], [500.0, 500.0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.exr"]
