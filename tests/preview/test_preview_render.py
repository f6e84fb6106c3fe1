"""The render engine: energy accounting, colour conservation, bands, grids and errors."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.preview import ImageGrid, render
from specsource.preview.colour import cmfs_at
from specsource.preview.geometry import RenderGeometry
from specsource.rays import RayBatch


def _beam(n, wavelengths, rng, *, z=0.0, backward=0):
    """Rays from a small object at 500 mm through a 10 mm aperture at the plane z."""
    obj = np.column_stack([rng.uniform(-20, 20, n), rng.uniform(-10, 10, n), np.full(n, z - 500.0)])
    r = 10 * np.sqrt(rng.random(n))
    phi = 2 * np.pi * rng.random(n)
    start = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, z)])
    d = start - obj
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:backward] *= -1
    return RayBatch(
        x_mm=start[:, 0],
        y_mm=start[:, 1],
        z_mm=start[:, 2],
        l=d[:, 0],
        m=d[:, 1],
        n=d[:, 2],
        flux=rng.uniform(0.5, 1.5, n),
        wavelength_nm=wavelengths,
    )


def test_energy_and_colour_are_accounted_for():
    rng = np.random.default_rng(0)
    n = 5000
    batch = _beam(n, rng.choice([450.0, 550.0, 650.0], n), rng, z=8.0, backward=7)
    geometry = RenderGeometry(lens_center_mm=(0, 0, 8.0), object_distance_mm=500.0)
    grid = ImageGrid(-1.5, 1.0, 0.05, 0.05, 50, 30)  # smaller than the image: some rays outside
    res = render(batch, "ideal", geometry=geometry, grid=grid, spectral=True, chunk_rays=1234)
    s = res.stats
    assert s.n_rays == n and s.n_missed == 7 and s.n_vignetted == 0
    assert s.flux_in == pytest.approx(float(batch.flux.astype(float).sum()), rel=1e-12)
    assert s.flux_out <= s.flux_in
    assert s.flux_in == pytest.approx(
        s.flux_out + s.flux_missed + s.flux_vignetted + s.flux_absorbed, rel=1e-12
    )
    assert 0 < s.n_outside < n and s.flux_imaged == pytest.approx(s.flux_out - s.flux_outside)
    # colour: Σ XYZ·A = Σ Φ·cmf(λ) of the imaged rays; band images add up to the total flux
    area = grid.pixel_area_m2
    assert res.band_flux_image().sum() == pytest.approx(s.flux_imaged, rel=1e-12)
    per_band = res.band_flux_image().sum(axis=(1, 2))
    expect = (res.xyz * area).sum(axis=(0, 1))
    got = (per_band[:, None] * cmfs_at(res.band_wavelengths_nm)).sum(axis=0)
    np.testing.assert_allclose(expect, got, rtol=1e-12)
    assert res.ray_count.sum() == s.n_reached - s.n_outside
    assert res.band_flux_in.sum() == pytest.approx(s.flux_in, rel=1e-12)
    assert res.band_deviation_deg is None and res.deviation_by_band() == {}
    report = res.to_dict()
    for key in (
        "rays_traced",
        "rays_lost",
        "flux_in",
        "flux_out",
        "image_plane",
        "bands",
        "flux_lost",
    ):
        assert key in report
    assert report["image_plane"]["size_mm"] == pytest.approx([2.5, 1.5])
    assert [b["wavelength_nm"] for b in report["bands"]] == [450.0, 550.0, 650.0]


def test_many_wavelengths_fall_into_5nm_bins_even_midway():
    rng = np.random.default_rng(1)
    few = _beam(300, rng.choice([464.0, 549.0, 611.0], 300), rng)
    many = _beam(3000, rng.uniform(380, 780, 3000), rng)
    geometry = RenderGeometry(object_distance_mm=500.0)
    res = render([few, many], "ideal", geometry=geometry, grid="auto", size_px=40, spectral=True)
    assert (
        res.band_edges_nm is not None
        and res.band_edges_nm[0] == 360
        and res.band_edges_nm[-1] == 830
    )
    assert len(res.band_wavelengths_nm) == 94
    assert res.band_rays.sum() == 3300
    k = int(np.searchsorted(res.band_edges_nm, 549.0, side="right") - 1)
    assert res.band_rays[k] >= np.sum(few.wavelength_nm == 549.0)
    assert res.band_flux_image().sum() == pytest.approx(res.stats.flux_imaged, rel=1e-12)
    assert res.to_dict()["bands"][0]["range_nm"][1] - res.to_dict()["bands"][0]["range_nm"][0] == 5


def test_auto_grid_frames_the_hits_and_the_default_lens_sits_at_the_first_ray():
    rng = np.random.default_rng(2)
    batch = _beam(4000, np.full(4000, 550.0), rng, z=8.0)
    res = render(batch, "ideal", object_distance_mm=500.0, grid="auto", size_px=100)
    assert res.geometry.lens_center_mm == (0.0, 0.0, 8.0)
    assert max(res.grid.nx, res.grid.ny) == 100
    w, h = res.grid.size_mm
    # the image of the 40 × 20 mm object at m = −f/(s_o − f) = −0.111, plus the 2 % margins
    assert w == pytest.approx(40 * 50 / 450, rel=0.06) and h == pytest.approx(
        20 * 50 / 450, rel=0.1
    )
    assert res.stats.n_outside <= 0.002 * 4000


def test_render_options_are_checked():
    batch = _beam(10, np.full(10, 550.0), np.random.default_rng(3))
    with pytest.raises(OptionError, match="--grid: expected source or auto"):
        render(batch, "ideal", grid="fine")
    with pytest.raises(OptionError, match="--grid: source needs the ray file's JSON sidecar"):
        render(batch, "ideal", grid="source", object_distance_mm=500.0)
    with pytest.raises(OptionError, match="--chunk-rays"):
        render(batch, "ideal", chunk_rays=0)
    with pytest.raises(OptionError, match="--size"):
        render(batch, "ideal", size_px=0)
    with pytest.raises(
        OptionError, match="--system: expected one of ideal, singlet, prism, triplet"
    ):
        render(batch, "mirror")
    with pytest.raises(OptionError, match="--glass: applies to --system ideal only"):
        render(batch, "triplet", glass="F2")
    with pytest.raises(
        OptionError, match="--focal-length: applies to --system ideal, singlet or prism"
    ):
        render(batch, "triplet", focal_length_mm=20.0)
    from specsource.preview.ideal import IdealLens

    with pytest.raises(
        OptionError, match="--focal-length: applies only when the system is given by name"
    ):
        render(batch, IdealLens(), focal_length_mm=20.0)


@pytest.mark.parametrize("name", ["singlet", "prism", "triplet", "lens.zmx"])
def test_real_systems_without_optiland_name_the_extra(monkeypatch, name):
    import sys

    from specsource.preview.systems import MissingDependencyError, make_system

    monkeypatch.setitem(sys.modules, "optiland", None)  # import optiland → ImportError
    with pytest.raises(
        MissingDependencyError, match=r"needs optiland 0\.6\.3.*pip install 'specsource\[verify\]'"
    ):
        make_system(name)
    # the ideal lens needs nothing
    assert make_system("ideal").name == "ideal"


def test_rays_without_wavelengths_are_refused():
    from specsource.errors import SpecsourceError

    batch = _beam(10, np.zeros(10), np.random.default_rng(4))
    with pytest.raises(SpecsourceError, match="rays without a wavelength"):
        render(batch, "ideal", object_distance_mm=500.0)
