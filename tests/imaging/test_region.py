"""Crop and downsample: pixels keep their place in the scene; block means in linear light."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.geometry import Scene
from specsource.imaging.region import crop_region, crop_scene, downsample

#: A tilted, off-centre scene: nothing lines up with the axes by accident.
SCENE = Scene(
    width_mm=1600.0,
    height_mm=900.0,
    origin_mm=(12.0, -30.0, -5000.0),
    normal=(0.1, -0.2, 1.0),
    up=(0.3, 1.0, 0.0),
)


def _points(scene: Scene, nx: int, ny: int, rows, cols, a, b) -> np.ndarray:
    return np.asarray(scene.pixel_points_mm(nx, ny, rows, cols, a, b))


def test_crop_keeps_every_pixel_in_its_place():
    rng = np.random.default_rng(1)
    nx, ny, crop = 16, 12, (4, 5, 6, 3)
    x, y, w, h = crop
    part = crop_scene(SCENE, nx, ny, crop)
    assert (part.normal, part.up) == (SCENE.normal, SCENE.up)
    assert part.width_mm == pytest.approx(SCENE.width_mm * w / nx)
    assert part.height_mm == pytest.approx(SCENE.height_mm * h / ny)
    rows, cols = np.divmod(np.arange(w * h), w)
    a, b = rng.random(w * h), rng.random(w * h)
    np.testing.assert_allclose(
        _points(part, w, h, rows, cols, a, b),
        _points(SCENE, nx, ny, rows + y, cols + x, a, b),
        rtol=0,
        atol=1e-9,
    )


def test_crop_region_crops_pixels_mask_and_scene():
    pixels = np.arange(12 * 16 * 3, dtype=np.uint8).reshape(12, 16, 3)
    alpha = np.linspace(0, 1, 12 * 16, dtype=np.float32).reshape(12, 16)
    out, out_alpha, scene = crop_region(pixels, alpha, SCENE, (4, 5, 6, 3))
    np.testing.assert_array_equal(out, pixels[5:8, 4:10])
    np.testing.assert_array_equal(out_alpha, alpha[5:8, 4:10])
    assert scene == crop_scene(SCENE, 16, 12, (4, 5, 6, 3))
    grey, none, _ = crop_region(pixels[..., 0], None, SCENE, (0, 0, 16, 12))
    assert none is None and grey.shape == (12, 16)
    assert crop_region(pixels, None, SCENE, (0, 0, 16, 12))[2] == SCENE


@pytest.mark.parametrize("crop", [(10, 10, 10, 10), (0, 0, 17, 1), (15, 11, 1, 2)])
def test_crop_outside_the_image_is_refused(crop):
    x, y, w, h = crop
    with pytest.raises(OptionError) as info:
        crop_region(np.zeros((12, 16, 3)), None, SCENE, crop)
    assert str(info.value) == f"--crop: {x},{y},{w},{h} reaches outside the 16 x 12 image"


def test_downsample_averages_in_linear_light_and_drops_edge_blocks():
    # 5 x 7 pixels, factor 2: 2 x 3 blocks; the last row and column are dropped.
    rgb = np.zeros((5, 7, 3), np.float32)
    rgb[0, 0] = (1.0, 2.0, 3.0)  # block (0, 0): one lit pixel of four
    rgb[2:4, 2:4] = (0.5, 0.25, 1.0)  # block (1, 1): four lit pixels
    rgb[0, 2] = (9.0, 9.0, 9.0)  # block (0, 1): bright but not emitting: counts as black
    rgb[4, :] = 7.0  # dropped row
    rgb[:, 6] = 7.0  # dropped column
    mask = rgb.max(axis=2) > 0
    mask[0, 2] = False
    out, lit, scene = downsample(rgb, mask, SCENE, 2)
    assert out.shape == (2, 3, 3) and out.dtype == np.float32
    expected = np.zeros((2, 3, 3), np.float32)
    expected[0, 0] = (0.25, 0.5, 0.75)
    expected[1, 1] = (0.5, 0.25, 1.0)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-7)
    assert lit.tolist() == [[True, False, False], [False, True, False]]
    # The scene shrank with the dropped edges: block (I, J) covers the pixels it averages.
    assert scene == crop_scene(SCENE, 7, 5, (0, 0, 6, 4))
    rows, cols = np.divmod(np.arange(6), 3)
    a, b = np.full(6, 0.3), np.full(6, 0.8)
    np.testing.assert_allclose(
        _points(scene, 3, 2, rows, cols, a, b),
        _points(SCENE, 7, 5, 2 * rows, 2 * cols, 2 * a, 2 * b),
        rtol=0,
        atol=1e-9,
    )


def test_downsample_keeps_the_power_of_lit_pixels():
    rng = np.random.default_rng(2)
    rgb = rng.random((12, 8, 3)).astype(np.float64)
    mask = rng.random((12, 8)) > 0.3
    out, lit, scene = downsample(rgb, mask, SCENE, 4)
    assert out.dtype == np.float64 and lit.shape == (3, 2)
    # Power: radiance x area; the block's area is 16 pixels.
    np.testing.assert_allclose(out.sum(axis=(0, 1)) * 16, (rgb * mask[..., None]).sum(axis=(0, 1)))
    assert (scene.width_mm, scene.height_mm) == (SCENE.width_mm, SCENE.height_mm)


def test_downsample_larger_than_the_image_is_refused():
    with pytest.raises(OptionError) as info:
        downsample(np.zeros((6, 8, 3), np.float32), np.ones((6, 8), bool), SCENE, 7)
    assert str(info.value) == "--downsample: 7 is larger than the 8 x 6 image"
