"""The bundled example is what its generator script makes."""

from __future__ import annotations

import numpy as np


def test_bundled_png_matches_its_generator(example_png, example_code):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(example_png))
    assert inp is not None
    pixels = inp.read_image(oiio.UINT8)
    inp.close()
    assert pixels.shape == (100, 150, 3)
    np.testing.assert_array_equal(pixels, example_code)


def test_example_toml_holds_the_manuals_wizard_values(example_toml):
    from specsource.config import build_config, load_toml

    cfg = build_config(load_toml(example_toml))
    scene = cfg.scene.resolve(150, 100)
    assert (scene.width_mm, scene.height_mm, scene.origin_mm) == (3000, 2000, (0, 0, -10000))
    assert (scene.normal, scene.up) == ((0, 0, 1), (0, 1, 0))
    t = cfg.target
    assert (t.shape, t.radius_mm, t.center_mm) == ("circle", 50, (0, 0, 8))
    assert cfg.rgb3.rays_per_pixel == 1


def test_examples_dir_holds_the_example_and_its_settings(example_png, example_toml):
    from specsource.examples import EXAMPLE_IMAGE, MANUAL_SETTINGS, examples_dir

    d = examples_dir()
    assert (d / EXAMPLE_IMAGE).read_bytes() == example_png.read_bytes()
    assert (d / MANUAL_SETTINGS).read_bytes() == example_toml.read_bytes()
