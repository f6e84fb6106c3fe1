"""The paraxial ideal lens: perfect imaging at any field angle, and the chromatic thin lens."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.preview.base import MISSED, OK, best_focus_z, propagate_to_plane
from specsource.preview.geometry import RenderGeometry
from specsource.preview.glass import FRAUNHOFER_NM, get_glass
from specsource.preview.ideal import IdealLens, ideal_lens_transfer


def _rays_from(point, n, radius, rng):
    r = radius * np.sqrt(rng.random(n))
    phi = 2 * np.pi * rng.random(n)
    start = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros(n)])
    d = start - point
    return start, d / np.linalg.norm(d, axis=1, keepdims=True)


def test_every_object_point_is_imaged_onto_its_conjugate():
    rng = np.random.default_rng(0)
    lens = IdealLens(80.0)
    lens.prepare(RenderGeometry(object_distance_mm=1000.0))
    s_i = 80.0 * 1000.0 / 920.0
    assert lens.image_z_mm == pytest.approx(s_i)
    assert lens.magnification == pytest.approx(-s_i / 1000.0)
    for obj in ([0.0, 0.0], [300.0, -200.0], [-900.0, 700.0]):  # up to 48° off axis
        point = np.array([*obj, -1000.0])
        start, d = _rays_from(point, 500, 40.0, rng)
        out = lens.trace(start, d, np.full(500, 550.0))
        x, y, reaches = propagate_to_plane(out, lens.image_z_mm)
        assert reaches.all()
        np.testing.assert_allclose(x, lens.magnification * obj[0], atol=1e-9)
        np.testing.assert_allclose(y, lens.magnification * obj[1], atol=1e-9)


def test_collimated_beams_focus_at_f_tan_theta_and_backward_rays_are_missed():
    lens = IdealLens(50.0)
    lens.prepare(RenderGeometry())  # object at infinity
    assert lens.image_z_mm == 50.0
    theta = np.radians(20.0)
    start = np.column_stack([np.linspace(-5, 5, 11), np.zeros(11), np.zeros(11)])
    d = np.tile([0.0, np.sin(theta), np.cos(theta)], (11, 1))
    out = lens.trace(start, d, np.full(11, 500.0))
    x, y, _ = propagate_to_plane(out, 50.0)
    np.testing.assert_allclose(y, 50.0 * np.tan(theta), atol=1e-12)
    np.testing.assert_allclose(x, 0.0, atol=1e-12)
    back = lens.trace(np.zeros((2, 3)), np.array([[0, 0, -1.0], [0, 0, 1.0]]), np.full(2, 500.0))
    assert back.status.tolist() == [MISSED, OK]
    p, dd, fwd = ideal_lens_transfer(np.array([[1.0, 0, -10]]), np.array([[0, 0, 1.0]]), 10.0)
    np.testing.assert_allclose(p, [[1.0, 0.0, 0.0]])
    np.testing.assert_allclose(dd[0] / dd[0, 2], [-0.1, 0.0, 1.0])
    assert fwd.all()


@pytest.mark.parametrize("glass", ["N-BK7", "F2", "N-SF11"])
def test_chromatic_thin_lens_focal_shift_is_minus_f_over_v(glass):
    f = 100.0
    lens = IdealLens(f, glass=glass)
    lens.prepare(RenderGeometry())
    g = get_glass(glass)
    assert lens.focal_length_at(FRAUNHOFER_NM["d"]) == pytest.approx(f)
    start = np.column_stack([np.linspace(-1, 1, 21), np.zeros(21), np.zeros(21)])
    d = np.tile([0.0, 0.0, 1.0], (21, 1))
    focus = {}
    for line in "FC":
        out = lens.trace(start, d, np.full(21, FRAUNHOFER_NM[line]))
        focus[line] = best_focus_z(out)
    shift = focus["F"] - focus["C"]
    n_f, n_d, n_c = g.n(np.array([FRAUNHOFER_NM[k] for k in "FdC"]))
    exact = f * (n_d - 1) * (1 / (n_f - 1) - 1 / (n_c - 1))
    assert shift == pytest.approx(exact, rel=1e-9)
    assert shift == pytest.approx(-f / g.abbe_number, rel=0.05)
    assert lens.describe()["glass"]["glass"] == g.name


def test_object_inside_the_focal_length_is_refused():
    lens = IdealLens(100.0)
    with pytest.raises(
        OptionError, match=r"--object-distance: the object .* inside the focal length"
    ):
        lens.prepare(RenderGeometry(object_distance_mm=80.0))
    with pytest.raises(OptionError, match="--focal-length"):
        IdealLens(-5.0)
    with pytest.raises(OptionError, match="--object-distance"):
        RenderGeometry(object_distance_mm=-1.0)
