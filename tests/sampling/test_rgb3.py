"""Three-colour compatibility mode (DESIGN.md §4): counts, flux physics, geometry, determinism."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import integrate

from specsource.geometry import Scene, Target
from specsource.rays import RayBatch
from specsource.sampling.options import Rgb3Options
from specsource.sampling.rgb3 import iter_rgb3_rays, luminance, plan_rgb3, rays_per_channel


def manual_count(code: int, m: int) -> int:
    """The manual's rule, with exact rational arithmetic: max(1, floor(C*M/255 + 1/2)) for C > 0."""
    if code == 0:
        return 0
    return max(1, math.floor(Fraction(code * m, 255) + Fraction(1, 2)))


@pytest.mark.parametrize("m", [1, 2, 3, 7, 10, 100, 150, 255, 256, 1500])
def test_count_rule_on_every_code_value(m):
    codes = np.arange(256)
    expected = [manual_count(int(c), m) for c in codes]
    assert rays_per_channel(codes, m).tolist() == expected


def test_count_rule_landmarks():
    # Full scale gets exactly M; any positive value at least one ray; half-way rounds up.
    assert rays_per_channel(np.array([255, 1, 0]), 150).tolist() == [150, 1, 0]
    assert rays_per_channel(np.array([51]), 5).tolist() == [1]  # 51*5/255 = 1.0
    assert rays_per_channel(np.array([153]), 5).tolist() == [3]  # 3.0
    assert rays_per_channel(np.array([128]), 2).tolist() == [1]  # 1.0039 -> 1
    assert rays_per_channel(np.array([51]), 10).tolist() == [2]  # 2.0


def psa_point_to_disk(d: float, rho: float, radius: float) -> float:
    """Projected solid angle of a parallel disk from a point (configuration factor × π)."""
    a = d * d + rho * rho
    f = 0.5 * (1.0 - (a - radius**2) / math.sqrt((a + radius**2) ** 2 - 4 * radius**2 * rho**2))
    return math.pi * f


def generate(code, scene, target, options, *, seed=1, chunk_rays=1 << 20, alpha=None) -> RayBatch:
    plan = plan_rgb3(np.asarray(code, np.uint8), alpha, options)
    batches = list(iter_rgb3_rays(plan, scene, target, options, seed=seed, chunk_rays=chunk_rays))
    return RayBatch.concatenate(batches)


@pytest.mark.parametrize("rho_mm", [0.0, 60.0])
def test_pixel_flux_matches_the_configuration_factor(rho_mm):
    """Monte Carlo mean of a pixel's flux = w·L(C)/π × pixel-averaged projected solid angle (4σ)."""
    d, radius, side = 100.0, 20.0, 4.0
    scene = Scene(width_mm=side, height_mm=side, origin_mm=(rho_mm, 0.0, -d))
    target = Target(center_mm=(0, 0, 0), radius_mm=radius)
    options = Rgb3Options(rays_per_pixel=60_000, weights=(1.0, 0.5, 2.0))
    rays = generate([[[255, 255, 255]]], scene, target, options)
    area = side * side
    exact, _ = integrate.dblquad(
        lambda y, x: psa_point_to_disk(d, math.hypot(x, y), radius),
        rho_mm - side / 2,
        rho_mm + side / 2,
        -side / 2,
        side / 2,
        epsabs=1e-12,
        epsrel=1e-10,
    )
    exact /= area
    for wl, w in zip(options.wavelengths_nm, options.weights, strict=True):
        flux = rays.flux[rays.wavelength_nm == np.float32(wl)].astype(np.float64)
        assert flux.size == 60_000
        total = flux.sum()
        sigma = flux.std(ddof=1) * math.sqrt(flux.size)
        expected = w * 1.0 * exact / math.pi
        assert sigma < 0.01 * expected  # the test has the power to see a few-percent error
        assert abs(total - expected) < 4 * sigma, (total, expected, sigma)


def test_luminance_mapping_and_weights_enter_the_flux():
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, -500))
    target = Target(center_mm=(0, 0, 0), radius_mm=5)
    options = Rgb3Options(
        rays_per_pixel=40_000,
        weights=(0.25, 1, 3),
        luminance_scale=3,
        luminance_gamma=2.2,
        luminance_offset=0.1,
    )
    rays = generate([[[128, 64, 255]]], scene, target, options)
    psa = psa_point_to_disk(500, 0, 5)  # a 1 mm pixel at 500 mm: the point value to ~1e-6
    for code, wl, w in zip((128, 64, 255), options.wavelengths_nm, options.weights, strict=True):
        flux = rays.flux[rays.wavelength_nm == np.float32(wl)].astype(np.float64)
        assert flux.size == manual_count(code, 40_000)
        ell = 3 * (code / 255) ** 2.2 + 0.1
        expected = w * ell * psa / math.pi
        sigma = flux.std(ddof=1) * math.sqrt(flux.size)
        assert abs(flux.sum() - expected) < 4 * sigma + 1e-6 * expected
    np.testing.assert_allclose(luminance(np.array([0, 255]), options), [0.1, 3.1])


def test_rays_start_on_the_target_and_trace_back_to_their_pixel():
    scene = Scene(
        width_mm=300, height_mm=200, origin_mm=(10, -20, -1000), normal=(0.1, 0, 1), up=(0, 1, 0)
    )
    target = Target(center_mm=(0, 0, 8), normal=(0, 0.2, 1), radius_mm=50)
    code = np.random.default_rng(0).integers(0, 256, (20, 30, 3)).astype(np.uint8)
    rays = generate(code, scene, target, Rgb3Options(rays_per_pixel=4))
    pos = rays.positions_mm().astype(np.float64)
    rel = pos - np.asarray(target.center_mm)
    assert np.abs(rel @ target.n_hat).max() < 1e-3
    assert np.linalg.norm(rel, axis=1).max() <= 50 * (1 + 1e-6)
    d = rays.directions().astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6)
    # Back along -d to the scene plane, then into pixel coordinates.
    o, n = np.asarray(scene.origin_mm), scene.n_hat
    t = ((pos - o) @ n) / (d @ n)
    hit = pos - t[:, None] * d
    col = ((hit - o) @ scene.h_hat / 300 + 0.5) * 30
    row = (0.5 - (hit - o) @ scene.u_hat / 200) * 20
    # float32 positions blur the pixel edges by ~1e-4 pixel: all but a handful land exactly.
    assert np.mean(np.floor(col) == rays.col) > 0.999
    assert np.mean(np.floor(row) == rays.row) > 0.999
    assert np.all(np.abs(col - (rays.col + 0.5)) <= 0.5 + 1e-3)
    assert np.all(np.abs(row - (rays.row + 0.5)) <= 0.5 + 1e-3)
    # Every ray heads from the scene towards the target side.
    assert np.all(d @ n > 0)


def test_rays_per_pixel_and_channel_follow_the_count_rule():
    code = (
        np.random.default_rng(5).integers(0, 256, (9, 70, 3)).astype(np.uint8)
    )  # spans two blocks
    options = Rgb3Options(rays_per_pixel=13)
    rays = generate(code, Scene(), Target(), options)
    wl = np.asarray(options.wavelengths_nm, np.float32)
    channel = np.argmax(rays.wavelength_nm[:, None] == wl[None, :], axis=1)
    got = np.zeros(code.shape, np.int64)
    np.add.at(got, (rays.row, rays.col, channel), 1)
    np.testing.assert_array_equal(got, rays_per_channel(code, 13))


def test_black_transparent_and_non_positive_channels_emit_nothing():
    code = np.array([[[0, 0, 0], [200, 0, 10]], [[255, 255, 255], [90, 90, 90]]], np.uint8)
    alpha = np.array([[1.0, 1.0], [0.0, 0.5]])
    plan = plan_rgb3(code, alpha, Rgb3Options(rays_per_pixel=10))
    assert plan.counts[0, 0].tolist() == [0, 0, 0]
    assert plan.counts[0, 1].tolist() == [8, 0, 1]
    assert plan.counts[1, 0].tolist() == [0, 0, 0]  # fully transparent
    assert plan.counts[1, 1].tolist() == [4, 4, 4]  # partial alpha multiplies nothing
    # L0 < 0 makes dim channels non-positive: no (zero- or negative-flux) rays for them.
    dim = plan_rgb3(code, None, Rgb3Options(rays_per_pixel=10, luminance_offset=-0.5))
    assert dim.counts[0, 1].tolist() == [8, 0, 0]
    assert dim.counts[1, 1].tolist() == [0, 0, 0]
    assert dim.counts[1, 0].tolist() == [10, 10, 10]


def test_manual_example_counts(example_code):
    """The manual: at most 45,000 rays at one ray per pixel; about 2.7 million at 150."""
    one = plan_rgb3(example_code, None, Rgb3Options(rays_per_pixel=1)).n_rays
    assert one <= 45_000
    assert one == int(np.count_nonzero(example_code))
    many = plan_rgb3(example_code, None, Rgb3Options(rays_per_pixel=150)).n_rays
    assert 2.5e6 <= many <= 2.9e6


def test_same_seed_same_rays_whatever_the_chunk_size():
    code = np.random.default_rng(6).integers(0, 256, (70, 130, 3)).astype(np.uint8)
    options = Rgb3Options(rays_per_pixel=3)
    a = generate(code, Scene(), Target(), options, seed=11, chunk_rays=1 << 20).to_records()
    b = generate(code, Scene(), Target(), options, seed=11, chunk_rays=997).to_records()
    assert a.tobytes() == b.tobytes()
    c = generate(code, Scene(), Target(), options, seed=12).to_records()
    assert a.shape == c.shape and a.tobytes() != c.tobytes()


def test_output_does_not_depend_on_the_number_of_threads():
    code = np.random.default_rng(7).integers(0, 256, (100, 140, 3)).astype(np.uint8)
    options = Rgb3Options(rays_per_pixel=2)
    plan = plan_rgb3(code, None, options)

    def run(workers: int, chunk: int) -> bytes:
        parts = iter_rgb3_rays(
            plan, Scene(), Target(), options, seed=4, chunk_rays=chunk, workers=workers
        )
        return b"".join(b.to_records().tobytes() for b in parts)

    one = run(1, 1 << 20)
    assert run(3, 1 << 20) == one
    whole = RayBatch.concatenate(
        iter_rgb3_rays(plan, Scene(), Target(), options, seed=4, chunk_rays=500, workers=2)
    )
    ref = RayBatch.concatenate(iter_rgb3_rays(plan, Scene(), Target(), options, seed=4, workers=1))
    assert whole.to_records().tobytes() == ref.to_records().tobytes()
