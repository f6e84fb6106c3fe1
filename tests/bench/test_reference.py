"""The references of the round trip: true colour, rgb3 colour, infinite-ray limits, units."""

from __future__ import annotations

import math

import numpy as np
import pytest

from specsource.bench import metrics, reference
from specsource.bench.scene import GEOMETRY_OPTIONS
from specsource.colourspace._colour import import_colour
from specsource.config import Rgb3Options, build_config


def test_decode_srgb_is_iec_61966():
    colour = import_colour()
    code = np.arange(256)
    np.testing.assert_allclose(
        reference.decode_srgb(code), colour.cctf_decoding(code / 255.0, "sRGB"), atol=1e-12
    )


def test_true_colour_of_white_is_the_reference_white():
    white = reference.white_xyz()
    assert white[1] == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(reference.true_colour(np.full(3, 255)), white, atol=1e-12)
    np.testing.assert_array_equal(reference.true_colour(np.zeros(3)), 0.0)


def test_rgb3_colour_is_the_sum_of_the_three_lines():
    from specsource.preview.colour import cmfs_at

    opts = Rgb3Options()
    code = np.array([[[255, 255, 255], [255, 0, 0], [0, 0, 0], [51, 102, 204]]], np.uint8)
    got, white, white_y = reference.rgb3_colour(code, opts)
    cmf = cmfs_at(np.array(opts.wavelengths_nm))
    assert white_y == pytest.approx(cmf[:, 1].sum())
    np.testing.assert_allclose(got[0, 0], white, atol=1e-12)
    assert white[1] == pytest.approx(1.0)
    np.testing.assert_allclose(got[0, 1], cmf[0] / white_y)  # red: the 611 nm line alone
    np.testing.assert_array_equal(got[0, 2], 0.0)
    # flux proportional to the code value, not linearised (the manual's L(C) = C/255)
    np.testing.assert_allclose(got[0, 3], (np.array([51, 102, 204]) / 255.0) @ cmf / white_y)


def test_mean_projected_solid_angle_on_axis():
    """A small pixel at the centre of the manual's geometry: F = π R² / (R² + d²)."""
    cfg = build_config({**GEOMETRY_OPTIONS, "scene_width": 10.0})
    scene = cfg.scene.resolve(1, 1)
    f = reference.mean_projected_solid_angle(scene, cfg.target, 1, 1)
    r, d = 50.0, 10008.0
    assert f[0, 0] == pytest.approx(math.pi * r * r / (r * r + d * d), rel=1e-6)


def test_a_perfect_render_has_no_error_and_infinite_psnr():
    """The units: a render that carries exactly each pixel's colour comes back as that colour."""
    rng = np.random.default_rng(4)
    code = rng.integers(1, 256, (6, 5, 3))
    truth = reference.true_colour(code)
    f = rng.uniform(1e-5, 2e-5, (6, 5))
    area, image_area, k = 4e-4, 2.5e-9, 100.0 / 683.0
    render = truth * (area * f * k / image_area)[..., None]  # Φ = XYZ·A_p·F_p·k, per image area
    got = reference.render_colour(render, image_area, f, scene_pixel_area_m2=area, radiance_scale=k)
    np.testing.assert_allclose(got, truth, rtol=1e-12)
    white = reference.white_xyz()
    de = metrics.ciede2000(metrics.xyz_to_lab(got, white), metrics.xyz_to_lab(truth, white))
    assert float(de.max()) < 1e-9
    assert metrics.psnr_db(truth, truth) == math.inf
    with pytest.raises(ValueError, match="radiance_scale"):
        reference.render_colour(render, image_area, f)


def test_rgb3_render_units():
    opts = Rgb3Options()
    code = np.full((2, 2, 3), 255, np.uint8)
    limit, white, white_y = reference.rgb3_colour(code, opts)
    f = np.full((2, 2), 3e-5)
    flux_xyz = white * white_y * f[..., None] / math.pi  # Σ_c L_c·G/π·cmf(λ_c)
    got = reference.render_colour(flux_xyz / 1e-8, 1e-8, f, rgb3_white_y=white_y)
    np.testing.assert_allclose(got, limit, rtol=1e-12)
