"""Spectral images in: rays that carry the file's measured spectra (issue 12, the rays half).

The scenes are spectra no RGB upsampling can make: a narrow emission line on a dim floor,
and a flat spectrum with a deep notch.  Fixtures are written by the tests.
"""

from __future__ import annotations

import json
import os
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

import specsource
from specsource.errors import ImageError, OptionError
from specsource.formats import read_rays, sidecar_path
from specsource.sampling.geometric import projected_solid_angle
from specsource.spectra.measured import hat_product_integrals

WL = np.array([380.0, 420, 460, 500, 540, 549, 550, 551, 560, 580, 600, 610, 620, 640, 700, 780])
H, W = 4, 6


def _write(
    path: Path,
    layers: dict[str, tuple[np.ndarray, np.ndarray]],
    rgb: np.ndarray | None = None,
    **attrs: object,
) -> Path:
    """A Fichet 2021 spectral EXR (channels ``<layer>.<λ,comma>nm``), values ``(H, W, K)``."""
    import OpenImageIO as oiio

    names, planes = [], []
    if rgb is not None:
        names += ["R", "G", "B"]
        planes += [rgb[..., i] for i in range(3)]
    for layer, (wl, vals) in layers.items():
        for k, w in enumerate(wl):
            names.append(f"{layer}.{str(float(w)).replace('.', ',')}nm")
            planes.append(vals[..., k])
    data = np.ascontiguousarray(np.stack(planes, axis=-1), np.float32)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], "float")
    spec.channelnames = tuple(names)
    spec.attribute("spectralLayoutVersion", "1.0")
    spec.attribute("emissiveUnits", "W.m^-2.sr^-1")
    for k, v in attrs.items():
        spec.attribute(k, v)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(data) and out.close()
    return path


def _scene_values() -> np.ndarray:
    """Left half: a 2 nm-wide line at 550 nm on a floor; right half: flat with a notch at 600 nm."""
    v = np.zeros((H, W, WL.size), np.float32)
    v[:, :3] = 0.002
    v[:, :3, WL == 550] = 0.5
    v[:, 3:] = 0.02
    v[:, 3:, WL == 600] = 0.0005
    v[0, 0] *= 3  # pixels differ in power
    return v


@pytest.fixture
def scene_exr(tmp_path: Path) -> Path:
    return _write(tmp_path / "scene.exr", {"S0": (WL, _scene_values())})


def _closed_form_power(
    job: specsource.job.Job, values: np.ndarray, wl: np.ndarray, factor: float = 1.0
) -> np.ndarray:
    """Per-pixel ``∫L dλ · A_p · F_p`` from the file's radiance (trapezoid over its samples)."""
    sc = job.scene
    ny, nx = values.shape[:2]
    rows, cols = np.divmod(np.arange(ny * nx), nx)
    pts = sc.pixel_points_mm(nx, ny, rows, cols, np.full(rows.size, 0.5), np.full(rows.size, 0.5))
    psa = projected_solid_angle(pts, sc, job.config.target)
    radiance = np.trapezoid(values.reshape(-1, wl.size).astype(np.float64), wl, axis=1) * factor
    return radiance * sc.pixel_area_mm2(nx, ny) * 1e-6 * psa


def _rays(job, tmp_path: Path, name: str = "r.npy"):
    job.write(tmp_path / name)
    return read_rays(tmp_path / name)


def test_measured_path_skips_linearise_and_upsample(scene_exr, tmp_path):
    job = specsource.plan(scene_exr, rays=60000, seed=1)
    assert job.measured and job.linear is None
    assert job.model is not None and job.model.model.method == "measured"
    assert "linearise" not in job.timings and "upsample" in job.timings
    rays = _rays(job, tmp_path)
    power = _closed_form_power(job, _scene_values(), WL)
    assert job.expected_flux == pytest.approx(power.sum(), rel=1e-6)
    assert float(rays.flux.sum()) == pytest.approx(power.sum(), rel=5e-3)
    # the sidecar says the spectra were measured, their grid and units
    record = json.loads(sidecar_path(tmp_path / "r.npy").read_text())
    m = record["spectral"]["measured"]
    assert record["spectral"]["method"] == "measured"
    assert (m["count"], m["range_nm"], m["step_nm"], m["uneven"]) == (
        16,
        [380.0, 780.0],
        None,
        True,
    )
    assert m["units"] == "W.m^-2.sr^-1" and m["quantity"] == "radiance"


def test_continuous_wavelengths_follow_each_region_spectrum(scene_exr, tmp_path):
    job = specsource.plan(scene_exr, rays=120000, seed=2)
    rays = _rays(job, tmp_path)
    vals = _scene_values()
    edges = np.array([380.0, 460, 540, 548, 549.5, 550.5, 552, 580, 598, 602, 640, 700, 780])
    for cols in (slice(0, 3), slice(3, 6)):
        sel = (rays.col >= cols.start) & (rays.col < cols.stop)
        lam, flux = rays.wavelength_nm[sel].astype(np.float64), rays.flux[sel].astype(np.float64)
        got, _ = np.histogram(lam, edges, weights=flux)
        var, _ = np.histogram(lam, edges, weights=flux**2)
        # expected: the region's spectrum (power-weighted sum of its pixels) integrated per bin
        spec = vals[:, cols].reshape(-1, WL.size).astype(np.float64)
        weights = _closed_form_power(job, vals, WL).reshape(H, W)[:, cols].reshape(-1)
        shape = (spec / np.trapezoid(spec, WL, axis=1)[:, None] * weights[:, None]).sum(axis=0)
        expect = np.array(
            [hat_product_integrals(WL, WL, shape, (a, b)).sum() for a, b in pairwise(edges)]
        )
        expect *= flux.sum() / expect.sum()
        live = var > 0
        chi2 = float((((got - expect) ** 2)[live] / var[live]).sum())
        assert chi2 < 3 * live.sum(), (chi2, got / expect)
        assert np.all(got[~live] == 0) and np.all(expect[~live] < 1e-9 * expect.sum())
    # the line: its share of the left region's power lies within ±1 nm of 550 nm
    left = rays.col < 3
    near = np.abs(rays.wavelength_nm[left] - 550) <= 1
    spec = vals[1, 1].astype(np.float64)
    share = hat_product_integrals(WL, WL, spec, (549, 551)).sum() / np.trapezoid(spec, WL)
    assert share > 0.35
    assert rays.flux[left][near].sum() / rays.flux[left].sum() == pytest.approx(share, rel=0.03)
    # the notch: almost nothing at 600 nm on the right
    right = (rays.col >= 3) & (np.abs(rays.wavelength_nm - 600) < 0.5)
    assert rays.flux[right].sum() < 2e-3 * rays.flux[rays.col >= 3].sum()


def test_bands_integrate_the_file_spectrum_exactly(scene_exr, tmp_path):
    job = specsource.plan(scene_exr, rays=40000, bands=8, seed=3)
    p = job.allocation
    model = job.model.model
    # what the generator integrates: the spectra on its grid (1 nm ∪ the file's samples)
    grid = p.grid_nm
    assert set(WL[(WL > grid[0]) & (WL < grid[-1])]) <= set(grid)
    got = (
        np.asarray(model.evaluate(grid, index=np.arange(H * W)), np.float64)
        @ p.bands.integration_matrix(grid).T
    )
    vals = _scene_values().reshape(-1, WL.size).astype(np.float64)
    e = p.bands.edges_nm
    band = np.stack(
        [vals @ hat_product_integrals(WL, WL, np.ones(WL.size), (a, b)) for a, b in pairwise(e)],
        axis=1,
    )
    np.testing.assert_allclose(got, band, rtol=1e-5, atol=1e-12)
    rays = _rays(job, tmp_path)
    power = _closed_form_power(job, _scene_values(), WL)
    assert float(rays.flux.sum()) == pytest.approx(power.sum(), rel=5e-3)
    # band fluxes: the band integrals (colour-corrected by at most a few per cent)
    per_band = np.array([rays.flux[rays.wavelength_nm == c].sum() for c in p.bands.centres_nm])
    share = band.sum(axis=0) / band.sum()
    np.testing.assert_allclose(per_band / per_band.sum(), share, atol=0.02)


def test_bands_auto_decides_from_the_measured_spectra(scene_exr):
    job = specsource.plan(scene_exr, rays=20000, bands="auto", seed=4)
    auto = job._info.auto
    # the 2 nm line and the notch need narrow bands: far more than a smooth scene's ~20
    assert auto is not None and auto.bands.n > 40
    assert any("--bands auto chose" in n for n in job.notes)


def test_photometric_is_683_ybar(scene_exr, tmp_path):
    job = specsource.plan(scene_exr, rays=60000, units="photometric", seed=5)
    rays = _rays(job, tmp_path)
    xyz = job.model.model.xyz(index=np.arange(H * W))
    power = _closed_form_power(job, _scene_values(), WL)
    radiance = np.trapezoid(_scene_values().reshape(-1, WL.size).astype(np.float64), WL, axis=1)
    lm = (683.0 * xyz[:, 1] / radiance * power).sum()
    assert float(rays.flux.sum()) == pytest.approx(lm, rel=1e-2)


def test_wavelength_range_cut_and_refused(scene_exr):
    job = specsource.plan(scene_exr, rays=1000, wavelength_range=(500, 800), seed=1)
    assert job.allocation.range_nm == (500.0, 780.0)
    assert any("cut to 500-780 nm" in n for n in job.notes)
    path = _write(scene_exr.parent / "narrow.exr", {"S0": (WL[6:9], _scene_values()[..., 6:9])})
    with pytest.raises(OptionError, match="does not overlap the spectral image's 550-560 nm"):
        specsource.plan(path, rays=1000, wavelength_range=(380, 540))


def test_white_luminance_refused_exposure_applies(scene_exr):
    with pytest.raises(OptionError, match=r"--white-luminance: .* states its spectral radiance"):
        specsource.plan(scene_exr, rays=1000, white_luminance=200)
    base = specsource.plan(scene_exr, rays=1000, seed=1).expected_flux
    job = specsource.plan(scene_exr, rays=1000, exposure=1.5, seed=1)
    assert job.expected_flux == pytest.approx(base * 2**1.5, rel=1e-9)
    assert any("2^1.5" in n for n in job.notes)


def test_nan_and_negative_policy(tmp_path):
    v = _scene_values()
    v[1, 2, 3] = np.nan
    v[2, 4, 5] = -0.5
    path = _write(tmp_path / "bad.exr", {"S0": (WL, v)})
    with pytest.raises(ImageError) as exc:
        specsource.plan(path, rays=1000)
    assert str(exc.value) == (
        f"{path}: 1 pixel holds NaN or Inf spectral values (first at row 1, column 2); "
        "pass --nan zero to set them to 0"
    )
    job = specsource.plan(path, rays=1000, nan="zero", seed=1)
    assert "1 pixels held NaN or Inf spectral values; set to 0 (--nan zero)" in job.notes
    assert "1 pixels held negative spectral radiance; clipped to 0 (--gamut clip)" in job.notes
    fixed = v.copy()
    fixed[1, 2, 3] = 0
    fixed[2, 4, 5] = 0
    assert job.expected_flux == pytest.approx(_closed_form_power(job, fixed, WL).sum(), rel=1e-6)
    for gamut in ("error", "keep"):
        with pytest.raises(
            ImageError, match=r"1 pixel holds negative spectral radiance .*row 2, column 4"
        ):
            specsource.plan(path, rays=1000, nan="zero", gamut=gamut)


def test_crop_and_downsample_on_the_cube(scene_exr):
    full = specsource.plan(scene_exr, rays=1000, seed=1)
    job = specsource.plan(scene_exr, rays=1000, crop=(2, 0, 4, 4), downsample=2, seed=1)
    assert job.model.shape == (2, 2)
    vals = _scene_values()[:, 2:6]
    blocks = vals.reshape(2, 2, 2, 2, WL.size).mean(axis=(1, 3))
    assert job.expected_flux == pytest.approx(_closed_form_power(job, blocks, WL).sum(), rel=1e-6)
    assert job.scene.width_mm == pytest.approx(full.scene.width_mm * 4 / 6)


def test_reflectance_cube_is_reflectance_times_illuminant(tmp_path):
    rng = np.random.default_rng(7)
    refl = rng.uniform(0.05, 0.9, (H, W, WL.size)).astype(np.float32)
    path = _write(tmp_path / "t.exr", {"T": (WL, refl)})
    job = specsource.plan(path, rays=80000, seed=6)
    assert any("converted with --interpretation reflectance under D65" in n for n in job.notes)
    assert job.model.interpretation == "reflectance"
    from specsource.spectra._colorimetry import K_M_LM_PER_W, illuminant_spd

    rays = _rays(job, tmp_path)
    # every ray's flux density follows R(λ)·E(λ): flux-weighted histogram against it
    fine = np.linspace(380, 780, 4001)
    spec = np.stack(
        [np.interp(fine, WL, refl[r, c]) for r in range(H) for c in range(W)]
    ) * illuminant_spd("D65", fine)
    spec *= 100.0 / K_M_LM_PER_W
    power = _closed_form_power(
        job, np.ones((H, W, 2), np.float32), np.array([0.0, 1.0])
    )  # A·F per pixel
    total = (np.trapezoid(spec, fine, axis=1) * power).sum()
    assert job.expected_flux == pytest.approx(total, rel=1e-4)
    assert float(rays.flux.sum()) == pytest.approx(total, rel=5e-3)
    edges = np.linspace(380, 780, 21)
    got, _ = np.histogram(rays.wavelength_nm, edges, weights=rays.flux)
    dens = (spec * power[:, None]).sum(axis=0)
    expect = np.array(
        [
            np.trapezoid(dens[(fine >= a) & (fine <= b)], fine[(fine >= a) & (fine <= b)])
            for a, b in pairwise(edges)
        ]
    )
    np.testing.assert_allclose(got / got.sum(), expect / expect.sum(), atol=3e-3)
    # the illuminant is an option; a radiance cube refuses the reflectance interpretation
    a = specsource.plan(path, rays=1000, interpretation="reflectance", illuminant="A", seed=1)
    assert a.model.model.illuminant == "A"


def test_radiance_cube_refuses_reflectance_interpretation(scene_exr):
    with pytest.raises(OptionError, match=r"--interpretation: .* holds spectral radiance"):
        specsource.plan(scene_exr, rays=1000, interpretation="reflectance")


def test_rgb_preview_still_available_and_rgb3_error(tmp_path, scene_exr):
    rgb = np.full((H, W, 3), 0.5, np.float32)
    both = _write(tmp_path / "both.exr", {"S0": (WL, _scene_values())}, rgb=rgb)
    job = specsource.plan(both, rays=1000, ignore_spectra=True, seed=1)
    assert not job.measured and job.linear is not None
    with pytest.raises(ImageError, match=r"holds spectra only .* which rgb3 mode"):
        specsource.plan(scene_exr, mode="rgb3")


def test_convert_cli(cli, scene_exr, tmp_path):
    out = tmp_path / "c.npy"
    res = cli("convert", scene_exr, "-o", out, "--rays", "5000", "--seed", "1")
    assert res.code == 0, res.err + res.out
    assert (
        out.exists()
        and json.loads(sidecar_path(out).read_text())["spectral"]["measured"]["count"] == 16
    )


def test_envi_cube(tmp_path):
    envi = pytest.importorskip("spectral.io.envi")
    vals = _scene_values()
    hdr = tmp_path / "c.hdr"
    envi.save_image(
        str(hdr),
        vals,
        dtype=np.float32,
        interleave="bil",
        metadata={
            "wavelength": [float(w) for w in WL],
            "wavelength units": "nm",
            "data units": "uW/(cm2 sr nm)",
        },
    )
    job = specsource.plan(hdr, rays=20000, seed=1)
    rays = _rays(job, tmp_path)
    power = _closed_form_power(job, vals, WL, factor=0.01)
    assert job.expected_flux == pytest.approx(power.sum(), rel=1e-5)
    assert float(rays.flux.sum()) == pytest.approx(power.sum(), rel=1e-2)


def _colour_resource(name: str) -> Path:
    colour = pytest.importorskip("colour")
    path = Path(colour.__path__[0]) / "io" / "tests" / "resources" / name
    if not path.exists():
        pytest.skip(f"colour-science's {name} is not installed")
    return path


def test_colour_science_ohta1997_colorchecker(tmp_path):
    """The ColorChecker reflectances of Ohta (1997), as colour-science ships them."""
    path = _colour_resource("Ohta1997.exr")
    img = specsource.imaging.read_image(path)
    cube = img.spectral
    assert cube is not None and cube.quantity == "reflectance"
    job = specsource.plan(path, rays=200000, seed=2, target_radius=500.0)
    rays = _rays(job, tmp_path, "ohta.npy")
    refl = cube.values().reshape(-1, cube.n_wavelengths).astype(np.float64)
    wl = cube.wavelengths_nm
    # patch by patch, the rays' spectra are R·D65: mean wavelength and flux against closed forms
    from specsource.spectra._colorimetry import K_M_LM_PER_W, illuminant_spd

    fine = np.linspace(wl[0], wl[-1], 3001)
    e = illuminant_spd("D65", fine) * 100.0 / K_M_LM_PER_W
    af = _closed_form_power(
        job, np.ones((cube.height, cube.width, 2), np.float32), np.array([0.0, 1.0])
    )
    for p in range(refl.shape[0]):
        r, c = divmod(p, cube.width)
        sel = (rays.row == r) & (rays.col == c)
        s = np.interp(fine, wl, refl[p]) * e
        mean = np.trapezoid(s * fine, fine) / np.trapezoid(s, fine)
        got = np.average(rays.wavelength_nm[sel], weights=rays.flux[sel])
        assert got == pytest.approx(mean, abs=2.0), p
        assert rays.flux[sel].sum() == pytest.approx(np.trapezoid(s, fine) * af[p], rel=0.03), p


@pytest.mark.skipif(os.environ.get("SPECSOURCE_SKIP_SLOW") == "1", reason="slow")
def test_colour_science_d65_emissive(tmp_path):
    """colour-science's D65.exr: one pixel of emissive D65 (S0, 300-780 nm)."""
    path = _colour_resource("D65.exr")
    job = specsource.plan(path, rays=20000, seed=1, scene_width=10.0)  # F constant over the pixel
    assert job.model.model.range_nm == (300.0, 780.0) and job.allocation.range_nm == (380.0, 780.0)
    rays = _rays(job, tmp_path, "d65.npy")
    assert float(rays.flux.sum()) == pytest.approx(job.expected_flux, rel=1e-2)


def test_spectra_pixel_measured_beside_upsampled(cli, scene_exr, tmp_path):
    """``spectra --pixel`` on a spectral image: the measured spectrum and each method's
    spectrum of its RGB (the same XYZ, but no line and no notch)."""
    from specsource.report.spectra import pixel_spectra

    res = pixel_spectra(
        scene_exr, [(1, 1), (4, 2)], methods=["jakob2019", "smits1999"], step_nm=1.0
    )
    wl = np.array(res["wavelengths_nm"])
    line, notch = res["pixels"]
    m = np.array(line["measured"])
    assert m[wl == 550][0] == pytest.approx(0.5, rel=1e-6) and m[wl == 548][0] == pytest.approx(
        0.002, rel=1e-5
    )
    for name in ("jakob2019", "smits1999"):
        up = np.array(line["spectra"][name])
        assert up.max() < 0.2 * m.max()  # smooth: the line is spread over the spectrum
        dip = np.array(notch["spectra"][name])
        assert dip[wl == 600][0] > 10 * np.array(notch["measured"])[wl == 600][0]
    assert np.allclose(np.array(line["rgb"]) >= 0, True)  # the RGB the methods were given
    png = tmp_path / "p.png"
    out = cli("spectra", scene_exr, "--pixel", "1,1", "--pixel", "4,2", "-o", png)
    assert out.code == 0, out.err + out.out
    assert png.stat().st_size > 0
