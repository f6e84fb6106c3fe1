"""GIF transparency: OpenImageIO returns straight (unassociated) colour, and ``info`` says so."""

from __future__ import annotations

import json

import numpy as np


def _gif(path):
    from PIL import Image

    # Index 0: bright red, transparent; index 1: opaque grey 128.
    palette = [255, 0, 0, 128, 128, 128] + [0] * (254 * 3)
    im = Image.fromarray(np.array([[0, 0, 1, 1], [0, 1, 1, 0]], np.uint8), "P")
    im.putpalette(palette)
    im.save(path, transparency=0)
    return path


def test_oiio_gif_reader_keeps_the_colour_of_transparent_pixels(tmp_path):
    from specsource.imaging import read_image

    image = read_image(_gif(tmp_path / "t.gif"))
    assert image.format == "gif"
    assert image.channel_names == ("R", "G", "B", "A")
    px = np.asarray(image.pixels).reshape(-1, 4)
    # Not multiplied by alpha: the transparent red keeps its red (straight alpha).
    assert px[0].tolist() == [255, 0, 0, 0]
    assert px[2].tolist() == [128, 128, 128, 255]


def test_gif_alpha_is_straight_and_transparent_pixels_emit_nothing(cli, tmp_path):
    from specsource.colourspace import linearise
    from specsource.imaging import read_image

    gif = _gif(tmp_path / "t.gif")
    lin = linearise(read_image(gif))
    rgb = np.asarray(lin.rgb).reshape(-1, 3)
    assert np.all(rgb[[0, 1, 4, 7]] == 0)  # the transparent red emits nothing
    assert np.allclose(rgb[2], rgb[2][0]) and rgb[2][0] > 0
    r = cli("info", gif, "--json")
    assert r.code == 0, r.err
    assert json.loads(r.out)["alpha"] == "straight"
