"""plot_pixel_spectra writes a real PNG with one curve per pixel and method."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.spectra import plot_pixel_spectra


@pytest.fixture(scope="module")
def image() -> np.ndarray:
    img = np.full((4, 6, 3), 0.2)
    img[1, 2] = [0.8, 0.1, 0.05]  # red
    img[3, 5] = [0.05, 0.1, 0.9]  # blue
    return img


def _read(path):
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.spec(), buf.get_pixels(oiio.UINT8)


def test_png_written_with_curves(image, tmp_path):
    out = plot_pixel_spectra(
        image, [(2, 1), (5, 3)], tmp_path / "p.png", methods=("jakob2019", "mallett2019")
    )
    spec, px = _read(out)
    assert (spec.width, spec.height, spec.nchannels) == (960, 560, 3)
    assert spec.format.basetype == spec.format.basetype.UINT8 or px.dtype == np.uint8
    # both curve colours are drawn: reddish and bluish pixels exist
    r, g, b = (px[..., i].astype(int) for i in range(3))
    assert np.sum((r > b + 60) & (r > g + 40)) > 200
    assert np.sum((b > r + 60) & (b > g + 20)) > 200
    assert px.min() < 50  # axes and text


def test_reference_curves_and_normalise(image, tmp_path):
    wl = np.arange(380.0, 781.0, 10.0)
    out = plot_pixel_spectra(
        image,
        [(0, 0)],
        tmp_path / "n.png",
        mode="reflectance",
        methods=("otsu2018",),
        normalise=True,
        reference={"measured": (wl, np.linspace(0.1, 0.6, len(wl)))},
        size_px=(640, 400),
    )
    spec, _ = _read(out)
    assert (spec.width, spec.height) == (640, 400)


def test_pixel_outside_image(image, tmp_path):
    with pytest.raises(OptionError, match="outside the 6×4 image"):
        plot_pixel_spectra(image, [(6, 0)], tmp_path / "x.png")
    with pytest.raises(OptionError, match="method"):
        plot_pixel_spectra(image, [(0, 0)], tmp_path / "x.png", methods=("nope",))
