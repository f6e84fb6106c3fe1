"""Geometry (DESIGN.md §3): frames, pixel mapping, orientation, target sampling, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from specsource.errors import OptionError
from specsource.geometry import Scene, Target


def corner_points(scene: Scene, nx: int = 150, ny: int = 100) -> dict[str, np.ndarray]:
    """Centres of the four corner pixels, by their place in the image."""
    rows = np.array([0, 0, ny - 1, ny - 1])
    cols = np.array([0, nx - 1, 0, nx - 1])
    half = np.full(4, 0.5)
    pts = scene.pixel_points_mm(nx, ny, rows, cols, half, half)
    return dict(zip(["top-left", "top-right", "bottom-left", "bottom-right"], pts, strict=True))


def test_default_frame_is_the_manuals():
    s = Scene()
    np.testing.assert_allclose(s.h_hat, [-1, 0, 0])
    np.testing.assert_allclose(s.u_hat, [0, 1, 0])
    np.testing.assert_allclose(s.n_hat, [0, 0, 1])


@pytest.mark.parametrize(
    ("normal", "up", "top_left_sign"),
    [
        # Defaults: seen from the lens (looking along -z, +y up) +x is on the left, so the
        # top-left pixel sits at +x, +y: the picture as seen from the lens side.
        ((0, 0, 1), (0, 1, 0), (+1, +1)),
        # Up flipped: rotated by 180 degrees (the lens's inversion then shows it upright).
        ((0, 0, 1), (0, -1, 0), (-1, -1)),
        # Normal flipped: mirrored left-right.
        ((0, 0, -1), (0, 1, 0), (-1, +1)),
    ],
)
def test_orientation_of_corners(normal, up, top_left_sign):
    s = Scene(width_mm=3000, height_mm=2000, origin_mm=(0, 0, -10000), normal=normal, up=up)
    c = corner_points(s)
    sx, sy = top_left_sign
    # Pixel centres of a 150 x 100 image: 10 mm from each edge.
    np.testing.assert_allclose(c["top-left"], [sx * 1490, sy * 990, -10000])
    np.testing.assert_allclose(c["bottom-right"], [-sx * 1490, -sy * 990, -10000])
    np.testing.assert_allclose(c["top-right"], [-sx * 1490, sy * 990, -10000])
    np.testing.assert_allclose(c["bottom-left"], [sx * 1490, -sy * 990, -10000])


def test_up_is_made_orthogonal_to_the_normal():
    s = Scene(normal=(0, 0, 2), up=(0, 3, 5))
    np.testing.assert_allclose(s.u_hat, [0, 1, 0])
    assert abs(np.dot(s.h_hat, s.u_hat)) < 1e-15
    np.testing.assert_allclose(np.cross(s.n_hat, s.u_hat), s.h_hat)


def test_pixel_points_fill_the_pixel_uniformly():
    s = Scene(width_mm=30, height_mm=20, origin_mm=(5, -3, 100), normal=(1, 1, 1), up=(0, 0, 1))
    rng = np.random.default_rng(1)
    n = 40_000
    a, b = rng.random(n), rng.random(n)
    row, col = np.full(n, 7), np.full(n, 11)
    p = s.pixel_points_mm(15, 10, row, col, a, b)
    # Back to in-pixel coordinates along h and -u.
    rel = p - np.asarray(s.origin_mm)
    aa = (rel @ s.h_hat / 30 + 0.5) * 15 - 11
    bb = (0.5 - rel @ s.u_hat / 20) * 10 - 7
    assert np.all((aa >= -1e-9) & (aa < 1 + 1e-9) & (bb >= -1e-9) & (bb < 1 + 1e-9))
    assert np.allclose(rel @ s.n_hat, 0, atol=1e-9)
    counts = np.histogram2d(aa, bb, bins=10, range=[[0, 1], [0, 1]])[0].ravel()
    assert stats.chisquare(counts).pvalue > 1e-3


def test_disk_points_are_uniform_on_the_disk():
    t = Target(center_mm=(1, 2, 3), normal=(0, 1, 1), radius_mm=7)
    rng = np.random.default_rng(2)
    p = t.sample_points_mm(rng.random(50_000), rng.random(50_000))
    rel = p - np.asarray(t.center_mm)
    assert np.allclose(rel @ t.n_hat, 0, atol=1e-12)
    r = np.linalg.norm(rel, axis=1)
    assert r.max() <= 7 * (1 + 1e-12)
    phi = np.arctan2(rel @ t.u_hat, rel @ t.h_hat)
    # Uniform on a disk <=> (r/R)^2 and phi uniform and independent: equal-area cells.
    counts = np.histogram2d((r / 7) ** 2, phi, bins=[8, 8], range=[[0, 1], [-np.pi, np.pi]])[
        0
    ].ravel()
    assert stats.chisquare(counts).pvalue > 1e-3


def test_a_radius_linear_in_u_would_fail_the_disk_test():
    """The chi-square test has power: points with r = R*u (denser at the centre) are rejected."""
    rng = np.random.default_rng(3)
    r = rng.random(50_000)
    counts = np.histogram(r**2, bins=8, range=(0, 1))[0]
    assert stats.chisquare(counts).pvalue < 1e-6


def test_rectangle_points_are_uniform():
    t = Target(
        shape="rectangle",
        center_mm=(0, 0, 5),
        normal=(0, 0, 1),
        up=(1, 1, 0),
        width_mm=4,
        height_mm=2,
    )
    rng = np.random.default_rng(4)
    p = t.sample_points_mm(rng.random(40_000), rng.random(40_000))
    rel = p - np.asarray(t.center_mm)
    s, u = rel @ t.h_hat, rel @ t.u_hat
    assert np.all(np.abs(s) <= 2) and np.all(np.abs(u) <= 1)
    counts = np.histogram2d(s, u, bins=[8, 4], range=[[-2, 2], [-1, 1]])[0].ravel()
    assert stats.chisquare(counts).pvalue > 1e-3
    assert t.area_mm2 == 8


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"normal": (0, 0, 0)},
            "--scene-normal: expected a non-zero direction vector, got (0, 0, 0)",
        ),
        ({"up": (0, 0, 0)}, "--scene-up: expected a non-zero direction vector, got (0, 0, 0)"),
        ({"up": (0, 0, 5)}, "--scene-up: up vector (0.0, 0.0, 5.0) is parallel to --scene-normal"),
        ({"width_mm": 0}, "--scene-width: expected a positive number (mm), got 0"),
        ({"height_mm": -2}, "--scene-height: expected a positive number (mm), got -2"),
        ({"origin_mm": (0, 1)}, "--scene-origin: expected three numbers X,Y,Z, got (0, 1)"),
    ],
)
def test_bad_scene(kwargs, message):
    with pytest.raises(OptionError) as err:
        Scene(**kwargs)
    assert str(err.value).startswith(message)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"radius_mm": 0}, "--target-radius: expected a positive number (mm), got 0"),
        (
            {"shape": "rectangle", "width_mm": 5},
            "--target-height: required with --target rectangle (mm)",
        ),
        (
            {"shape": "rectangle", "radius_mm": 5, "width_mm": 1, "height_mm": 1},
            "--target-radius: applies to --target circle only",
        ),
        ({"width_mm": 5}, "--target-width: applies to --target rectangle only"),
        ({"shape": "hexagon"}, "--target: expected circle or rectangle, got 'hexagon'"),
        (
            {"shape": "rectangle", "width_mm": 1, "height_mm": 1, "up": (0, 0, 1)},
            "--target-up: up vector (0.0, 0.0, 1.0) is parallel to --target-normal",
        ),
    ],
)
def test_bad_target(kwargs, message):
    with pytest.raises(OptionError) as err:
        Target(**kwargs)
    assert str(err.value).startswith(message)


def test_circle_up_parallel_to_normal_is_harmless():
    t = Target(normal=(0, 0, 1), up=(0, 0, 1))
    assert abs(np.dot(t.u_hat, t.n_hat)) < 1e-15


def test_target_straddling_the_scene_plane_is_refused():
    scene = Scene(origin_mm=(0, 0, 0))
    # Tilted disk of radius 50 whose centre is 10 mm in front of the plane: reaches across it.
    t = Target(center_mm=(0, 0, 10), normal=(1, 0, 0), radius_mm=50)
    with pytest.raises(
        OptionError, match=r"^--target-center: the target straddles or touches the scene plane"
    ):
        t.check_one_side_of(scene)
    assert (
        Target(center_mm=(0, 0, 60), normal=(1, 0, 0), radius_mm=50).check_one_side_of(scene) == 60
    )
    assert Target(center_mm=(0, 0, -8), radius_mm=50).check_one_side_of(scene) == -8
