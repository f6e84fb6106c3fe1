"""Spectral mode physics: colour fidelity, flux, units, budget, sampling (DESIGN.md §5)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from specsource.config import build_config
from specsource.geometry import Scene, Target
from specsource.rays import RayBatch
from specsource.sampling.spectral import iter_spectral_rays
from specsource.sampling.spectral_plan import plan_spectral
from specsource.spectra.image_model import upsample_image


def plan_image(
    rgb, mask, *, working_space, white_luminance_cd_m2, scene, target, config, photometric
):
    """Upsample (the job's stage 3) and allocate (stage 4), as :class:`specsource.job.Job` does."""
    pixels = upsample_image(rgb, mask, working_space=working_space,
                            white_luminance_cd_m2=white_luminance_cd_m2, options=config.upsampling)  # fmt: skip
    return plan_spectral(pixels, scene=scene, target=target, budget=config.budget,
                         wavelengths=config.wavelengths, sampling=config.sampling, photometric=photometric)  # fmt: skip


def cie_1931(wavelengths_nm: np.ndarray) -> np.ndarray:
    """x̄ȳz̄ from colour-science's 1 nm table (independent of specsource's tables)."""
    import colour

    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl = np.asarray(wavelengths_nm, np.float64)
    return np.stack([np.interp(wl, cmfs.wavelengths, cmfs.values[:, i]) for i in range(3)], axis=-1)


def generate(rgb, *, scene, target, options, working_space="sRGB", white=100.0, photometric=False, seed=1,
             mask=None, chunk_rays=1 << 18):  # fmt: skip
    rgb = np.asarray(rgb, np.float64)
    mask = (rgb.max(axis=2) > 0) if mask is None else mask
    cfg = build_config(options)
    plan, info = plan_image(
        rgb, mask, working_space=working_space, white_luminance_cd_m2=white, scene=scene, target=target,
        config=cfg, photometric=photometric,
    )  # fmt: skip
    batches = iter_spectral_rays(plan, scene, target, seed=seed, chunk_rays=chunk_rays)
    return plan, info, RayBatch.concatenate(batches)


def trace_back(rays: RayBatch, scene: Scene, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns (float) where the rays came from on the scene plane."""
    pos = rays.positions_mm().astype(np.float64)
    d = rays.directions().astype(np.float64)
    o, n = np.asarray(scene.origin_mm), scene.n_hat
    t = ((pos - o) @ n) / (d @ n)
    hit = pos - t[:, None] * d - o
    col = (hit @ scene.h_hat / scene.width_mm + 0.5) * nx
    row = (0.5 - hit @ scene.u_hat / scene.height_mm) * ny
    return row, col


SCENE = Scene(width_mm=40, height_mm=20, origin_mm=(0, 0, -2000))
TARGET = Target(center_mm=(0, 0, 0), radius_mm=25)


def two_patches(left, right, ny=6, nx=12):
    rgb = np.zeros((ny, nx, 3))
    rgb[:, : nx // 2] = left
    rgb[:, nx // 2 :] = right
    return rgb


def patch_ratios(rays: RayBatch, scene: Scene, nx: int, ny: int):
    """Per patch (left, right): rays' X/Y and Z/Y (point CMFs at the ray wavelengths), found by
    tracing the rays back to the scene plane; plus the per-ray terms for error estimates."""
    _, col = trace_back(rays, scene, nx, ny)
    cmf = cie_1931(rays.wavelength_nm)
    phi = rays.flux.astype(np.float64)[:, None] * cmf
    out = []
    for side in (col < nx / 2, col >= nx / 2):
        x, y, z = phi[side].sum(axis=0)
        out.append((np.array([x / y, z / y]), phi[side]))
    return out


def xyz_of(rgb, space: str):
    from specsource.spectra._colorimetry import colorimetry

    return np.asarray(colorimetry(space).rgb_to_xyz) @ np.asarray(rgb, np.float64)


COLOURS = {"sRGB": ((0.6, 0.2, 0.1), (0.05, 0.3, 0.5))}
WIDE = {
    "Display P3": ((0.7, 0.3, 0.1), (0.1, 0.2, 0.6)),
    "Rec.2020": ((0.5, 0.3, 0.1), (0.1, 0.4, 0.3)),
}


@pytest.mark.parametrize("method", ["jakob2019", "mallett2019", "smits1999"])
@pytest.mark.parametrize("bands", [8, 31])
def test_band_mode_rays_have_exactly_the_patch_colour(method, bands):
    left, right = COLOURS["sRGB"]
    rgb = two_patches(left, right)
    _, _, rays = generate(
        rgb,
        scene=SCENE,
        target=TARGET,
        options={"bands": bands, "rays-per-pixel": 120, "method": method},
    )
    assert len(np.unique(rays.wavelength_nm)) <= bands
    for (ratios, _), colour in zip(patch_ratios(rays, SCENE, 12, 6), (left, right), strict=True):
        xyz = xyz_of(colour, "sRGB")
        np.testing.assert_allclose(ratios, [xyz[0] / xyz[1], xyz[2] / xyz[1]], rtol=1e-6)


def test_band_mode_reflectance_under_an_illuminant_matches_the_spectrum_colour():
    """otsu2018 is reflectance-only: the rays reproduce the XYZ of the reflectance under FL2."""
    import colour

    left, right = (0.5, 0.3, 0.2), (0.2, 0.3, 0.4)
    opts = {
        "bands": 31,
        "rays-per-pixel": 120,
        "method": "otsu2018",
        "interpretation": "reflectance",
        "illuminant": "FL2",
    }
    plan, _, rays = generate(two_patches(left, right), scene=SCENE, target=TARGET, options=opts)
    wl = np.arange(360.0, 781.0)
    for (ratios, _), pixel in zip(patch_ratios(rays, SCENE, 12, 6), (0, 11), strict=True):
        spectrum = plan.model.evaluate(wl, index=[pixel])[0]
        xyz = spectrum @ cie_1931(wl)
        np.testing.assert_allclose(ratios, [xyz[0] / xyz[1], xyz[2] / xyz[1]], rtol=1e-6)
        # Under D65 the same reflectance has another colour: the illuminant really entered.
        d65 = colour.SDS_ILLUMINANTS["D65"][wl] / colour.SDS_ILLUMINANTS["FL2"][wl]
        xyz_d65 = (spectrum * d65) @ cie_1931(wl)
        assert abs(xyz_d65[2] / xyz_d65[1] - xyz[2] / xyz[1]) > 0.01 * xyz[2] / xyz[1]


@pytest.mark.slow
@pytest.mark.parametrize("space", list(WIDE))
def test_band_mode_is_exact_for_wide_gamut_working_spaces(space):
    left, right = WIDE[space]
    _, _, rays = generate(two_patches(left, right), scene=SCENE, target=TARGET, working_space=space,
                          options={"bands": 16, "rays-per-pixel": 120, "working-space": space})  # fmt: skip
    for (ratios, _), colour in zip(patch_ratios(rays, SCENE, 12, 6), (left, right), strict=True):
        xyz = xyz_of(colour, space)
        np.testing.assert_allclose(ratios, [xyz[0] / xyz[1], xyz[2] / xyz[1]], rtol=1e-6)


@pytest.mark.parametrize("sampler", ["stratified", "random"])
def test_continuous_mode_colour_within_monte_carlo_error(sampler):
    left, right = COLOURS["sRGB"]
    _, _, rays = generate(two_patches(left, right), scene=SCENE, target=TARGET,
                          options={"rays-per-pixel": 400, "sampler": sampler})  # fmt: skip
    assert len(np.unique(rays.wavelength_nm)) > 1000  # a continuum, not bands
    for (ratios, phi), colour in zip(patch_ratios(rays, SCENE, 12, 6), (left, right), strict=True):
        xyz = xyz_of(colour, "sRGB")
        expected = np.array([xyz[0] / xyz[1], xyz[2] / xyz[1]])
        ysum = phi[:, 1].sum()
        # Delta-method standard error of a ratio of sums.
        for i, col in enumerate((0, 2)):
            sigma = math.sqrt(np.sum((phi[:, col] - ratios[i] * phi[:, 1]) ** 2)) / ysum
            assert abs(ratios[i] - expected[i]) < 4 * sigma + 2e-3 * expected[i], (
                ratios,
                expected,
                sigma,
            )


def psa_point_to_disk(d: float, rho: float, radius: float) -> float:
    a = d * d + rho * rho
    return (
        math.pi
        * 0.5
        * (1 - (a - radius**2) / math.sqrt((a + radius**2) ** 2 - 4 * radius**2 * rho**2))
    )


@pytest.mark.parametrize("options", [{}, {"bands": 8}, {"sampler": "random"}])
def test_total_flux_is_the_closed_form_power_through_the_target(options):
    """Uniform grey patch off axis: Σ Φ = ∫L dλ · Σ_p ∫_pixel PSA(x) dA (configuration factor), 4σ."""
    ny, nx, d, radius = 2, 3, 300.0, 30.0
    scene = Scene(width_mm=30, height_mm=20, origin_mm=(40, 0, -d))
    target = Target(center_mm=(0, 0, 0), radius_mm=radius)
    rgb = np.full((ny, nx, 3), 0.5)
    plan, _, rays = generate(
        rgb, scene=scene, target=target, options={"rays-per-pixel": 3000, **options}
    )
    # Radiance integral of one pixel over the range, from the spectral model (its own tests check it).
    wl = np.linspace(380, 780, 4001)
    radiance = np.trapezoid(plan.model.evaluate(wl, index=[0])[0], wl)  # W m^-2 sr^-1
    exact = 0.0
    for i in range(ny):
        for j in range(nx):
            x0, y0 = 40 - (-15 + 10 * j), 10 - 10 * i  # h = (-1,0,0): columns run towards -x
            val, _ = integrate.dblquad(lambda y, x: psa_point_to_disk(d, math.hypot(x, y), radius),
                                       x0 - 10, x0, y0 - 10, y0, epsabs=1e-14, epsrel=1e-10)  # fmt: skip
            exact += val * 1e-6 * radiance  # mm² → m²
    pixel = rays.row.astype(np.int64) * nx + rays.col
    total = rays.total_flux()
    sigma = math.sqrt(
        sum(
            np.var(rays.flux[pixel == p].astype(np.float64)) * np.sum(pixel == p)
            for p in range(nx * ny)
        )
    )
    tol = 4 * sigma
    assert abs(total - exact) < tol, (total, exact, sigma)
    assert sigma < 0.01 * exact


def test_photometric_flux_is_683_ybar_times_radiometric():
    rgb = two_patches(*COLOURS["sRGB"])
    opts = {"rays-per-pixel": 50}
    _, _, watts = generate(rgb, scene=SCENE, target=TARGET, options=opts, seed=3)
    _, _, lumens = generate(
        rgb,
        scene=SCENE,
        target=TARGET,
        options={**opts, "units": "photometric"},
        seed=3,
        photometric=True,
    )
    np.testing.assert_array_equal(watts.wavelength_nm, lumens.wavelength_nm)
    expected = watts.flux.astype(np.float64) * 683.0 * cie_1931(watts.wavelength_nm)[:, 1]
    np.testing.assert_allclose(
        lumens.flux, expected, rtol=2e-3
    )  # 1 nm tables interpolated two ways
    # Luminous flux of the whole source equals 683 ∫ Φ_λ ȳ: the same quantity summed two ways.
    assert lumens.total_flux() == pytest.approx(float(expected.sum()), rel=1e-3)


def test_rays_are_allocated_in_proportion_to_pixel_power():
    rgb = np.zeros((2, 4, 3))
    rgb[0, :2] = 0.2
    rgb[0, 2:] = 0.8
    rgb[1, 1] = 0.4
    plan, info, rays = generate(rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 100})
    counts = plan.counts
    assert counts.sum() == 500 == len(rays)  # mean 100 over the 5 lit pixels
    assert counts[1, 0] == counts[1, 2] == counts[1, 3] == 0  # black: no rays
    # Power ∝ grey level (and a nearly constant solid angle): 0.2 : 0.8 : 0.4.
    assert counts[0, 2] / counts[0, 0] == pytest.approx(4, rel=0.05)
    assert counts[1, 1] / counts[0, 0] == pytest.approx(2, rel=0.05)
    # Every ray of a pixel carries nearly the same flux (equal-flux allocation).
    per_ray = [
        rays.flux[(rays.row == r) & (rays.col == c)].mean() for r, c in [(0, 0), (0, 2), (1, 1)]
    ]
    assert max(per_ray) / min(per_ray) < 1.1
    assert info.lit_pixels == 5


def test_black_and_masked_pixels_emit_nothing():
    rgb = np.full((4, 6, 3), 0.5)
    rgb[0] = 0.0
    mask = np.ones((4, 6), bool)
    mask[:, 0] = False  # e.g. fully transparent
    _, _, rays = generate(
        rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 20}, mask=mask
    )
    row, col = trace_back(rays, SCENE, 6, 4)
    assert np.all(np.floor(row + 1e-6) >= 1) and np.all(np.floor(col + 1e-6) >= 1)
    assert np.all(rays.row >= 1) and np.all(rays.col >= 1)


def test_rays_trace_back_to_their_pixel():
    rgb = np.random.default_rng(0).uniform(0, 1, (5, 7, 3))
    _, _, rays = generate(
        rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 30, "bands": 8}
    )
    row, col = trace_back(rays, SCENE, 7, 5)
    assert np.mean(np.floor(row) == rays.row) > 0.999 and np.mean(np.floor(col) == rays.col) > 0.999


def test_strata_put_one_sample_in_each_stratum_per_pixel_and_dimension():
    """Stratified rays: in every pixel and dimension (pixel a, b; aperture u1, u2), the n rays
    fill the n strata once each — traced back from the recorded rays."""
    rgb = np.full((3, 4, 3), 0.5)
    plan, _, rays = generate(
        rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 37, "bands": 8}
    )
    row, col = trace_back(rays, SCENE, 4, 3)
    for p in range(12):
        sel = (rays.row.astype(np.int64) * 4 + rays.col) == p
        n = int(sel.sum())
        assert n == plan.counts.reshape(-1)[p]
        for frac in (col[sel] - rays.col[sel], row[sel] - rays.row[sel]):
            strata = np.floor(np.clip(frac, 0, 1 - 1e-9) * n).astype(int)
            # float32 positions blur a stratum edge now and then: nearly all strata are hit once.
            assert len(np.unique(strata)) >= n - 2


def test_stratum_permutations_are_bijections_and_uniform():
    from specsource.sampling.order import STRATUM_ROUNDS, round_keys
    from specsource.sampling.spectral import _strata_of

    keys = round_keys(3, 0, 4, 0, STRATUM_ROUNDS)
    for n in (1, 2, 3, 7, 64, 100, 1000):
        for pixel in (0, 5, 123456):
            s = _strata_of(np.arange(n), n, keys, pixel)
            assert sorted(s.tolist()) == list(range(n))
    # Over many pixels, sample 0 lands in each of 10 strata equally often.
    first = np.array([_strata_of(np.array([0]), 10, keys, p)[0] for p in range(5000)])
    assert stats.chisquare(np.bincount(first, minlength=10)).pvalue > 1e-3


def test_stratified_sampling_has_less_noise_than_random():
    """Per-pixel flux estimates scatter less across seeds with stratified sampling.

    A small pixel close to a wide target: G varies strongly across the aperture, mostly
    with the radius, which the stratification of u1 = (r/R)² captures."""
    scene = Scene(width_mm=1, height_mm=1, origin_mm=(0, 0, -80))
    target = Target(center_mm=(0, 0, 0), radius_mm=40)
    rgb = np.full((1, 1, 3), 0.5)
    spread = {}
    for sampler in ("stratified", "random"):
        totals = [generate(rgb, scene=scene, target=target, options={"rays-per-pixel": 64, "sampler": sampler}, seed=s)[2].total_flux()
                  for s in range(16)]  # fmt: skip
        spread[sampler] = np.std(totals)
    assert spread["stratified"] < 0.5 * spread["random"], spread


def test_continuous_wavelengths_follow_the_pixel_spectrum():
    rgb = np.full((2, 2, 3), (0.7, 0.4, 0.1))
    plan, _, rays = generate(
        rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 5000, "sampler": "random"}
    )
    edges = np.arange(380, 781, 20.0)
    observed = np.histogram(rays.wavelength_nm, bins=edges)[0]
    wl = np.linspace(380, 780, 4001)
    spec = plan.model.evaluate(wl, index=[0])[0]
    cdf = np.concatenate([[0], np.cumsum(0.5 * (spec[1:] + spec[:-1]) * np.diff(wl))])
    expected = np.diff(np.interp(edges, wl, cdf)) / cdf[-1] * len(rays)
    assert stats.chisquare(observed, expected).pvalue > 1e-3


def test_output_does_not_depend_on_chunking_or_threads():
    rgb = np.random.default_rng(2).uniform(0, 1, (70, 66, 3))
    rgb[10:20] = 0
    cfg = build_config({"rays-per-pixel": 3, "bands": 8})
    plan, _ = plan_image(rgb, rgb.max(axis=2) > 0, working_space="sRGB", white_luminance_cd_m2=100,
                         scene=SCENE, target=TARGET, config=cfg, photometric=False)  # fmt: skip

    def run(chunk: int, workers: int) -> bytes:
        parts = iter_spectral_rays(plan, SCENE, TARGET, seed=5, chunk_rays=chunk, workers=workers)
        return RayBatch.concatenate(parts).to_records().tobytes()

    ref = run(1 << 18, 1)
    assert run(97, 2) == ref
    assert run(5000, 3) == ref


@pytest.mark.slow
def test_auto_bands_fit_the_scene():
    """Smooth emission spectra need few bands; a line-spectrum illuminant needs many more."""
    rgb = two_patches(*COLOURS["sRGB"])
    smooth, _, _ = generate(
        rgb, scene=SCENE, target=TARGET, options={"bands": "auto", "rays-per-pixel": 5}
    )
    spiky, _, _ = generate(rgb, scene=SCENE, target=TARGET,
                           options={"bands": "auto", "rays-per-pixel": 5, "interpretation": "reflectance", "illuminant": "FL2"})  # fmt: skip
    assert 3 <= smooth.bands.n < spiky.bands.n
    loose, _, _ = generate(
        rgb,
        scene=SCENE,
        target=TARGET,
        options={"bands": "auto", "tolerance": 0.2, "rays-per-pixel": 5},
    )
    assert loose.bands.n < smooth.bands.n


def test_auto_bands_grey_needs_fewer_than_saturated_and_meets_its_tolerance():
    grey, _, _ = generate(
        np.full((4, 4, 3), 0.5),
        scene=SCENE,
        target=TARGET,
        options={"bands": "auto", "rays-per-pixel": 5},
    )
    saturated_rgb = two_patches((0.9, 0.02, 0.01), (0.01, 0.05, 0.9))
    saturated, info, _ = generate(
        saturated_rgb, scene=SCENE, target=TARGET, options={"bands": "auto", "rays-per-pixel": 5}
    )
    assert grey.bands.n < saturated.bands.n
    auto = info.auto
    assert auto.error <= auto.tolerance == 0.05
    assert auto.error_one_fewer is None or auto.error_one_fewer > auto.tolerance
    # The reported error is what N bands make of the scene's spectra: recomputed here, finer,
    # on one pixel of each patch, weighted by power like the scene's pixels.
    lo, hi = saturated.bands.edges_nm[0], saturated.bands.edges_nm[-1]
    wl = np.arange(lo, hi + 0.5, 0.25)
    errors, powers = [], []
    for pixel in (0, 11):
        s = saturated.model.evaluate(wl, index=[pixel])[0]
        which = np.clip(
            np.searchsorted(saturated.bands.edges_nm, wl, side="right") - 1,
            0,
            saturated.bands.n - 1,
        )
        means = np.array([s[which == b].mean() for b in range(saturated.bands.n)])
        powers.append(np.trapezoid(s, wl))
        errors.append(np.trapezoid(np.abs(s - means[which]), wl) / powers[-1])
    assert np.average(errors, weights=powers) == pytest.approx(auto.error, abs=2e-3)


@pytest.mark.parametrize("bands", [None, pytest.param(16, marks=pytest.mark.slow)])
def test_chunks_of_one_block_seven_blocks_or_the_whole_image_give_the_same_rays(bands):
    """Chunk sizes in blocks (64 x 64 pixels): one block's rays, seven blocks' rays, everything."""
    rgb = np.random.default_rng(4).uniform(0, 1, (130, 260, 3))  # 3 x 5 blocks
    cfg = build_config({"rays-per-pixel": 2, **({"bands": bands} if bands else {})})
    plan, _ = plan_image(rgb, rgb.max(axis=2) > 0, working_space="sRGB", white_luminance_cd_m2=100,
                         scene=SCENE, target=TARGET, config=cfg, photometric=False)  # fmt: skip
    one_block = int(plan.counts[:64, :64].sum())

    def run(chunk: int) -> bytes:
        parts = iter_spectral_rays(plan, SCENE, TARGET, seed=7, chunk_rays=chunk)
        return RayBatch.concatenate(parts).to_records().tobytes()

    whole = run(plan.n_rays)
    assert run(one_block) == whole
    assert run(7 * one_block) == whole


def test_band_mode_aperture_points_follow_the_geometric_weight():
    """Band mode draws (scene point, aperture point) with density ∝ G, each ray carrying its
    group's constant flux: for a tiny pixel 80 mm from a 40 mm disk, s = (ρ/R)² has density
    ∝ 1/(d² + R² s)² (G = A d²/r⁴), not the uniform density of the proposals (chi-square)."""
    d, radius = 80.0, 40.0
    scene = Scene(width_mm=0.01, height_mm=0.01, origin_mm=(0, 0, -d))
    target = Target(center_mm=(0, 0, 0), radius_mm=radius)
    _, _, rays = generate(np.full((1, 1, 3), 0.5), scene=scene, target=target,
                          options={"rays-per-pixel": 20_000, "bands": 8, "sampler": "random"})  # fmt: skip
    s = (rays.x_mm.astype(np.float64) ** 2 + rays.y_mm.astype(np.float64) ** 2) / radius**2
    edges = np.linspace(0, 1, 21)
    cdf = 1 - 1 / (1 + radius**2 * edges / d**2)  # ∫ ds/(d² + R² s)², normalised below
    expected = np.diff(cdf) / cdf[-1] * len(rays)
    observed = np.histogram(s, bins=edges)[0]
    assert stats.chisquare(observed, expected).pvalue > 1e-3
    assert stats.chisquare(observed).pvalue < 1e-10  # the uniform proposal would fail
    # One band, one flux: rays of a (pixel, band) group carry the same flux.
    for wl in np.unique(rays.wavelength_nm):
        flux = rays.flux[rays.wavelength_nm == wl]
        assert flux.min() == flux.max()


def test_band_counts_follow_the_band_weights_with_systematic_sampling():
    """Over a uniform patch, rays per band are n·w_b/Σw (chi-square), and per pixel each band
    gets ⌊·⌋ or ⌈·⌉ of its expected count (systematic sampling)."""
    from specsource.sampling.bands import xyz_matched_weights
    from specsource.spectra._colorimetry import cmfs_at

    rgb = np.full((4, 5, 3), (0.6, 0.3, 0.2))
    plan, _, rays = generate(
        rgb, scene=SCENE, target=TARGET, options={"rays-per-pixel": 333, "bands": 12}
    )
    bands = plan.bands
    spectra = plan.model.evaluate(plan.grid_nm, index=np.arange(20)).astype(np.float64)
    w0, _ = xyz_matched_weights(spectra @ bands.integration_matrix(plan.grid_nm).T, plan.target_xyz[:20],
                                cmfs_at(bands.centres_nm))  # fmt: skip
    share = w0 / w0.sum(axis=1, keepdims=True)
    which = np.argmin(np.abs(rays.wavelength_nm[:, None] - bands.centres_nm[None, :]), axis=1)
    pixel = rays.row.astype(np.int64) * 5 + rays.col
    n = plan.counts.reshape(-1)
    for p in range(20):
        got = np.bincount(which[pixel == p], minlength=bands.n)
        assert np.all(np.abs(got - n[p] * share[p]) < 1 + 1e-9)
    observed = np.bincount(which, minlength=bands.n)
    expected = (n[:, None] * share).sum(axis=0)
    keep = expected > 0
    assert (
        stats.chisquare(
            observed[keep], expected[keep] * observed.sum() / expected[keep].sum()
        ).pvalue
        > 1e-3
    )
