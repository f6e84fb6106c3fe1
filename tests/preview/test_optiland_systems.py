"""Real systems through optiland (the ``verify`` extra): skipped only when optiland is absent.

Prism deviation against the textbook prism formula (Snell's law at both faces, computed here
independently of the tracer's geometry), the singlet's longitudinal chromatic aberration
against the thin-lens value −f/V, and the energy balance of every system.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("optiland")

from previewkit import asymmetric_image, write_png

from specsource import convert
from specsource.preview import make_system, render
from specsource.preview.base import OK, best_focus_z
from specsource.preview.geometry import RenderGeometry
from specsource.preview.glass import FRAUNHOFER_NM
from specsource.rays import RayBatch


def _f2_index(wavelength_nm):
    from optiland.materials import Material

    return np.ravel(Material("F2", "schott").n(np.asarray(wavelength_nm, float) * 1e-3))


def _collimated(wavelengths_nm, per_band=64, radius=5.0):
    n = per_band * len(wavelengths_nm)
    k = np.arange(n)
    r = radius * np.sqrt((k % per_band + 0.5) / per_band)
    phi = k * 2.399963
    ones = np.ones(n)
    return RayBatch(
        x_mm=r * np.cos(phi),
        y_mm=r * np.sin(phi),
        z_mm=0 * ones,
        l=0 * ones,
        m=0 * ones,
        n=ones,
        flux=ones,
        wavelength_nm=np.repeat(wavelengths_nm, per_band),
    )


def test_prism_deviation_per_wavelength_is_snells_law():
    wavelengths = np.array([404.66, 486.13, 587.56, 656.27, 706.52])
    res = render(
        _collimated(wavelengths), "prism", geometry=RenderGeometry(), grid="auto", size_px=64
    )
    # the textbook prism: incidence θ1 at minimum deviation for the d line, apex A = 60°
    a = math.radians(60.0)
    n_d = float(_f2_index(FRAUNHOFER_NM["d"])[0])
    theta1 = math.asin(n_d * math.sin(a / 2))
    n = _f2_index(wavelengths)
    theta2 = a - np.arcsin(math.sin(theta1) / n)
    expected = np.degrees(theta1 + np.arcsin(n * np.sin(theta2)) - a)
    got = np.array([res.deviation_by_band()[f"{wl:g}"] for wl in np.float32(wavelengths)])
    np.testing.assert_allclose(got, expected, atol=1e-4)
    assert got[2] == pytest.approx(math.degrees(2 * theta1 - a), abs=1e-4)  # minimum deviation
    assert res.system["minimum_deviation_deg"] == pytest.approx(expected[2], abs=1e-4)
    assert res.stats.n_lost == 0 and 0 < res.stats.flux_absorbed < 0.02 * res.stats.flux_in
    assert set(res.to_dict()["deviation_deg"]) == {f"{wl:g}" for wl in np.float32(wavelengths)}


def test_singlet_chromatic_focal_shift_is_minus_f_over_v():
    from optiland.materials import Material

    system = make_system("singlet")
    system.prepare(RenderGeometry())  # object at infinity
    start = np.column_stack([np.linspace(-1, 1, 41), np.zeros(41), np.zeros(41)])  # paraxial zone
    d = np.tile([0.0, 0.0, 1.0], (41, 1))
    focus = {}
    for line in "FC":
        out = system.trace(start, d, np.full(41, FRAUNHOFER_NM[line]))
        assert np.all(out.status == OK)
        focus[line] = best_focus_z(out)
    n_f, n_d, n_c = np.ravel(
        Material("N-BK7", "schott").n(np.array([FRAUNHOFER_NM[k] for k in "FdC"]) * 1e-3)
    )
    f, v = 100.0, (n_d - 1) / (n_f - n_c)
    assert focus["F"] - focus["C"] == pytest.approx(-f / v, rel=0.05)
    # the focus at infinity is the thick-lens back focus R/(n−1) − t/n after the rear vertex
    assert system.image_z_mm - 5.0 == pytest.approx(
        100.0 - 5.0 / n_d, abs=0.8
    )  # spherical aberration


@pytest.fixture(scope="module")
def manual_source(tmp_path_factory):
    """A small picture in the manual's geometry (scene 3 m at 10 m, target r = 50 mm at z = 8)."""
    tmp = tmp_path_factory.mktemp("optiland")
    png = write_png(tmp / "asym.png", asymmetric_image(16, 12))
    out = tmp / "manual.npy"
    convert(png, out, rays_per_pixel=60, seed=4, mode="rgb3")
    return out


@pytest.mark.parametrize("name", ["singlet", "triplet", "prism"])
def test_energy_out_never_exceeds_energy_in_and_losses_add_up(manual_source, name):
    res = render(manual_source, name, grid="auto", size_px=64)
    s = res.stats
    assert s.flux_out <= s.flux_in
    assert s.flux_in == pytest.approx(
        s.flux_out + s.flux_missed + s.flux_vignetted + s.flux_absorbed, rel=1e-9
    )
    assert s.n_rays == s.n_missed + s.n_vignetted + s.n_reached
    assert s.flux_absorbed >= 0
    if name == "singlet":  # stop radius 10 mm on a 50 mm target: about (10/50)² of the rays
        assert 0.03 < s.n_reached / s.n_rays < 0.05
        assert s.n_vignetted > 0.9 * s.n_rays
    if name == "triplet":  # rays outside the 22 mm front radius miss it
        assert s.n_missed > 0 and s.n_vignetted > 0
    if name == "prism":
        assert s.n_lost == 0 and s.flux_absorbed > 0


def test_singlet_source_grid_has_the_paraxial_magnification(manual_source):
    res = render(manual_source, "singlet", grid="source")
    s_o = 10008.0
    m = 100.0 / (s_o - 100.0)  # thin lens; the thick lens's principal plane is at its front vertex
    assert res.grid.shape == (12, 16)
    assert res.grid.pixel_width_mm == pytest.approx(m * 3000.0 / 16, rel=0.01)
    assert res.stats.n_outside < 0.05 * res.stats.n_reached


def test_a_zmx_file_traces_like_the_built_in_triplet(manual_source, tmp_path):
    from optiland.fileio import save_zemax_file
    from optiland.samples.objectives import CookeTriplet

    path = tmp_path / "cooke.zmx"
    save_zemax_file(CookeTriplet(), str(path))
    a = render(manual_source, "triplet", grid="source")
    b = render(manual_source, path, grid="source")
    assert b.system["name"] == "cooke.zmx"
    assert (a.stats.n_missed, a.stats.n_vignetted) == (b.stats.n_missed, b.stats.n_vignetted)
    assert a.grid.nx == b.grid.nx and a.grid.pixel_width_mm == pytest.approx(
        b.grid.pixel_width_mm, rel=1e-9
    )
    np.testing.assert_allclose(a.xyz, b.xyz, rtol=1e-9, atol=1e-12 * a.xyz.max())
