"""The projected solid angle in closed form against quadrature, Monte Carlo and DESIGN.md §3,
and the compiled kernels against the NumPy implementation they replaced
(``geometric_reference.py``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometric_reference import pixel_centre_psa_numpy, projected_solid_angle_numpy

from specsource.geometry import Scene, Target
from specsource.sampling.geometric import (
    pixel_power,
    pixel_projected_solid_angle,
    projected_solid_angle,
    ray_geometry,
)


def quadrature(points_mm, scene, target, order):
    """The former implementation: Gauss–Legendre over the aperture's area coordinates."""
    g, w = np.polynomial.legendre.leggauss(order)
    t, wt = 0.5 * (g + 1.0), 0.5 * w
    if target.shape == "circle":
        u1 = np.repeat(t, 2 * order)
        u2 = np.tile((np.arange(2 * order) + 0.5) / (2 * order), order)
        weights = np.repeat(wt, 2 * order) / (2 * order)
    else:
        u1, u2 = np.repeat(t, order), np.tile(t, order)
        weights = np.outer(wt, wt).reshape(-1)
    nodes = target.sample_points_mm(u1, u2)  # (K, 3)
    out = []
    for x in np.asarray(points_mm, np.float64):
        d = nodes - x
        r2 = np.einsum("ij,ij->i", d, d)
        cos_t = np.abs(d @ scene.n_hat) / np.sqrt(r2)
        cos_a = np.abs(d @ target.n_hat) / np.sqrt(r2)
        out.append((cos_t * cos_a / r2) @ weights * target.area_mm2)
    return np.array(out)


def off_axis_parallel_disk(d, rho, radius):
    """DESIGN.md §3: point to a parallel disk at height d, offset rho (times π)."""
    a = d * d + rho * rho
    return (
        0.5
        * math.pi
        * (1 - (a - radius**2) / math.sqrt((a + radius**2) ** 2 - 4 * radius**2 * rho**2))
    )


def centred_parallel_rectangle(d, width, height):
    """Four corner rectangles of the classic differential-area-to-rectangle factor (times π)."""
    a, b = width / 2 / d, height / 2 / d
    corner = (a / math.hypot(1, a)) * math.atan(b / math.hypot(1, a)) + (
        b / math.hypot(1, b)
    ) * math.atan(a / math.hypot(1, b))
    return 4 * corner / 2


SCENE = Scene(width_mm=400, height_mm=300, origin_mm=(0, 0, -1000))


def scene_points(n=40, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-200, 200, n)
    y = rng.uniform(-150, 150, n)
    return np.stack([x, y, np.full(n, -1000.0)], axis=1)


@pytest.mark.parametrize("rho", [0.0, 10.0, 49.9, 50.0, 80.0, 500.0, 1e5])
@pytest.mark.parametrize("d", [1.0, 100.0, 1e4])
def test_disk_equals_the_off_axis_configuration_factor(d, rho):
    target = Target(center_mm=(rho, 0, d), radius_mm=50)
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, 0))
    got = projected_solid_angle(np.zeros((1, 3)), scene, target)[0]
    assert got == pytest.approx(off_axis_parallel_disk(d, rho, 50.0), rel=1e-9)


@pytest.mark.parametrize("d", [1.0, 37.0, 1e4])
def test_rectangle_on_axis_equals_the_closed_form(d):
    target = Target(shape="rectangle", center_mm=(0, 0, d), width_mm=60, height_mm=20)
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, 0))
    got = projected_solid_angle(np.zeros((1, 3)), scene, target)[0]
    assert got == pytest.approx(centred_parallel_rectangle(d, 60, 20), rel=1e-10)


def test_on_axis_disk():
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, 0))
    for d in (0.5, 8.0, 10008.0):
        target = Target(center_mm=(0, 0, d), radius_mm=50)
        got = projected_solid_angle(np.zeros((1, 3)), scene, target)[0]
        assert got == pytest.approx(math.pi * 2500 / (2500 + d * d), rel=1e-12)


TILTED = [
    Target(center_mm=(30, -20, 0), normal=(0.3, -0.2, 1), radius_mm=50),
    Target(center_mm=(0, 0, 500), normal=(1, 1, 0.4), radius_mm=25),
    Target(
        shape="rectangle",
        center_mm=(10, 40, -200),
        normal=(0.5, 0, 1),
        up=(0, 1, 0.3),
        width_mm=80,
        height_mm=30,
    ),
    Target(
        shape="rectangle", center_mm=(0, 0, 2000), normal=(0, 1, 0.2), width_mm=40, height_mm=90
    ),
]


@pytest.mark.parametrize(
    "target", TILTED, ids=["disk-near", "disk-steep", "rect-near", "rect-steep"]
)
def test_tilted_apertures_equal_converged_quadrature(target):
    pts = scene_points()
    got = projected_solid_angle(pts, SCENE, target)
    ref = quadrature(pts, SCENE, target, order=48)
    np.testing.assert_allclose(got, ref, rtol=1e-6)
    # ... and the quadrature of the previous version (order 6) within its stated 1e-4.
    np.testing.assert_allclose(got, quadrature(pts, SCENE, target, order=6), rtol=1e-4)


@pytest.mark.parametrize(
    "target", TILTED, ids=["disk-near", "disk-steep", "rect-near", "rect-steep"]
)
def test_the_ray_weights_average_to_it(target):
    """G of rays to uniform aperture points is an unbiased estimate of F (DESIGN.md §3)."""
    rng = np.random.default_rng(11)
    x = np.array([[35.0, -60.0, -1000.0]])
    n = 400_000
    y = target.sample_points_mm(rng.random(n), rng.random(n)).T
    _, g = ray_geometry(np.repeat(x.T, n, axis=1), y.copy(), SCENE, target)
    f = projected_solid_angle(x, SCENE, target)[0]
    assert abs(g.mean() - f) < 5 * g.std() / math.sqrt(n)


def test_numerical_extremes_stay_finite_and_bounded():
    # target 1 mm from the scene plane, scene point just beside its rim
    near = Target(center_mm=(0, 0, 1), radius_mm=50)
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, 0))
    pts = np.array([[0, 0, 0], [49.999, 0, 0], [50.001, 0, 0], [1e6, 0, 0]], np.float64)
    f = projected_solid_angle(pts, scene, near)
    assert np.all(np.isfinite(f)) and np.all(f >= 0) and np.all(f <= math.pi)
    assert f[0] == pytest.approx(math.pi * 2500 / 2501, rel=1e-12)
    # a grazing target, nearly edge-on to the rays
    grazing = Target(center_mm=(0, 0, 1000), normal=(1, 0, 1e-4), radius_mm=50)
    g = projected_solid_angle(np.zeros((1, 3)), scene, grazing)[0]
    assert 0 < g < 1e-6 * 2 and g == pytest.approx(
        quadrature(np.zeros((1, 3)), scene, grazing, 48)[0], rel=1e-6
    )
    # far away (scene origin 1e9 mm): π R² cos cos / d²
    far = Target(center_mm=(0, 0, 1e9), radius_mm=50)
    h = projected_solid_angle(np.zeros((1, 3)), scene, far)[0]
    assert h == pytest.approx(math.pi * 2500 / 1e18, rel=1e-9)


def test_shape_and_dtype():
    target = Target(center_mm=(0, 0, 8), radius_mm=50)
    assert projected_solid_angle(np.zeros((0, 3)), SCENE, target).shape == (0,)
    assert projected_solid_angle(scene_points(5), SCENE, target).dtype == np.float64


# -- the compiled closed forms against the NumPy implementation they replaced ---------------
AXIS_ALIGNED = [
    Target(center_mm=(0, 0, 8), radius_mm=50),  # the default target
    Target(center_mm=(12, -7, 300), radius_mm=20),
    Target(shape="rectangle", center_mm=(0, 0, 8), width_mm=40, height_mm=30),
]


@pytest.mark.parametrize("target", TILTED + AXIS_ALIGNED)
@pytest.mark.parametrize("order", ["C", "F"])
def test_compiled_closed_forms_equal_the_numpy_reference(target, order):
    """Within a few units in the last place (dot products are summed in another order
    than NumPy's BLAS and ``arctan2`` is libm's): far below the 1e-6 of quadrature."""
    pts = np.asarray(scene_points(2000, seed=9), order=order)
    got = projected_solid_angle(pts, SCENE, target)
    ref = projected_solid_angle_numpy(pts, SCENE, target)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)


@pytest.mark.parametrize("target", TILTED + AXIS_ALIGNED)
@pytest.mark.parametrize(("a", "b"), [(0.5, 0.5), (0.2113, 0.7887), (0.0, 0.999)])
def test_pixel_points_and_closed_form_in_one_pass(target, a, b):
    """From flat pixel indices, as the planning did: pixel points, then the closed form."""
    nx, ny = 37, 23
    pixels = np.random.default_rng(4).permutation(nx * ny)[:700].astype(np.int32)
    got = pixel_projected_solid_angle(SCENE, target, nx, ny, pixels, a, b)
    ref = pixel_centre_psa_numpy(SCENE, target, nx, ny, pixels, a, b)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(
        got, pixel_projected_solid_angle(SCENE, target, nx, ny, pixels.astype(np.int64), a, b)
    )


def test_the_default_disk_is_bit_identical_to_the_numpy_reference():
    """Axis-aligned frames: the same operations in the same order, to the last bit (the ray
    counts of the default geometry do not move)."""
    scene = Scene()  # 3000 × 2000 mm, 10 m from the default target
    nx, ny = 640, 360
    pixels = np.arange(nx * ny, dtype=np.int32)
    for target in AXIS_ALIGNED[:2]:
        got = pixel_projected_solid_angle(scene, target, nx, ny, pixels)
        np.testing.assert_array_equal(got, pixel_centre_psa_numpy(scene, target, nx, ny, pixels))
        rows, cols = np.divmod(pixels, nx)
        half = np.full(pixels.size, 0.5)
        pts = scene.pixel_points_mm(nx, ny, rows, cols, half, half)
        np.testing.assert_array_equal(projected_solid_angle(pts, scene, target), got)


def test_pixel_power_scatters_radiance_times_area_times_f():
    nx, ny = 9, 7
    target = TILTED[0]
    pixels = np.array([60, 3, 17, 0], np.int32)
    radiance = np.array([2.0, 0.5, 7.0, 1e-3])
    out = np.full(nx * ny, -1.0)
    pixel_power(SCENE, target, nx, ny, pixels, radiance, 0.25, out)
    f = pixel_projected_solid_angle(SCENE, target, nx, ny, pixels)
    np.testing.assert_array_equal(out[pixels], (radiance * 0.25) * f)
    assert np.all(np.delete(out, pixels) == -1.0)  # the others keep their value
    with pytest.raises(ValueError, match="outside"):
        pixel_power(SCENE, target, nx, ny, np.array([nx * ny]), [1.0], 1.0, out)
    with pytest.raises(ValueError, match="radiances"):
        pixel_power(SCENE, target, nx, ny, pixels, [1.0], 1.0, out)
    with pytest.raises(ValueError, match="C-contiguous"):
        pixel_power(SCENE, target, nx, ny, pixels, radiance, 1.0, np.zeros(nx * ny + 1))


def test_results_do_not_depend_on_the_threads(monkeypatch):
    nx, ny = 800, 700  # several blocks
    pixels = np.arange(nx * ny, dtype=np.int32)
    target = TILTED[1]
    many = pixel_projected_solid_angle(SCENE, target, nx, ny, pixels)
    monkeypatch.setenv("SPECSOURCE_THREADS", "1")
    np.testing.assert_array_equal(pixel_projected_solid_angle(SCENE, target, nx, ny, pixels), many)
