"""The compiled band kernels against the NumPy pseudo-inverse reference they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.sampling.bands import integrate_bands, uniform_bands, xyz_matched_weights


def reference_weights(band_power, target_xyz, cmf_at_centres, *, max_passes=4, preserve_power=True):
    """The NumPy implementation of :func:`xyz_matched_weights` (pseudo-inverse per pixel),
    and the largest condition number of each pixel's systems."""
    p = np.asarray(band_power, np.float64)
    xyz = np.asarray(target_xyz, np.float64)
    a = np.asarray(cmf_at_centres, np.float64).T
    if preserve_power and a.shape[1] >= 4:
        a = np.vstack([a, np.ones(a.shape[1])])
        xyz = np.hstack([xyz, p.sum(axis=1, keepdims=True)])
    active = p > 0
    w = p.copy()
    cond = np.ones(p.shape[0])
    for _ in range(max_passes):
        d = np.where(active, p, 0.0)
        m = np.einsum("in,pn,jn->pij", a, d, a)
        with np.errstate(all="ignore"):
            k = np.nan_to_num(np.linalg.cond(m), nan=np.inf, posinf=np.inf)
        cond = np.maximum(cond, k)
        r = xyz - d @ a.T
        lam = np.einsum("pij,pj->pi", np.linalg.pinv(m, hermitian=True), r)
        w = d * (1.0 + lam @ a)
        negative = w < 0
        if not negative.any():
            break
        active &= ~negative
    w = np.maximum(w, 0.0)
    err = np.abs(w @ a.T - xyz)[:, :3]
    rel = err.max(axis=1) / np.maximum(np.abs(xyz[:, 1]), 1e-300)
    return w, int((rel > 1e-6).sum()), float(rel.max(initial=0.0)), cond


def cmfs(wl):
    import colour

    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    return cmf[np.asarray(wl)]


def smooth_inputs(n, pixels, seed):
    rng = np.random.default_rng(seed)
    bands = uniform_bands(n, (380, 780))
    grid = np.arange(380.0, 781.0, 1.0)
    x = (grid - 580) / 200
    spectra = np.exp(
        rng.normal(0, 1.0, (pixels, 1)) * x + rng.normal(0, 1.0, (pixels, 1)) * x**2
    ) * rng.uniform(1e-3, 1e3, (pixels, 1))
    xyz = np.trapezoid(spectra[:, :, None] * cmfs(grid)[None], grid, axis=1)
    return spectra @ bands.integration_matrix(grid).T, xyz, cmfs(bands.centres_nm)


def assert_same(power, xyz, c, **kw):
    w, report = xyz_matched_weights(power, xyz, c, **kw)
    w_ref, unmatched, max_err, cond = reference_weights(power, xyz, c, **kw)
    scale = np.maximum(np.abs(w_ref).max(axis=1, keepdims=True), 1e-300)
    # Both solve the same small system: they agree to ~1e-12 on well-conditioned pixels and
    # to cond·ε beyond (the compiled path hands near-singular ones to the pseudo-inverse).
    tol = np.maximum(1e-12, 1e-14 * np.minimum(cond, 1e8))
    close = np.abs(w - w_ref).max(axis=1) / scale[:, 0] <= tol
    # A band whose weight comes out at zero up to round-off may stay in one active set and
    # leave the other (a tie): then the compiled weights must fit the colour as well, unless
    # neither matches it (the active-set passes ran out: both keep a best effort).
    a = np.asarray(c, np.float64).T
    y = np.maximum(np.abs(np.asarray(xyz, np.float64)[:, 1]), 1e-300)
    fit = np.abs(w @ a.T - xyz).max(axis=1) / y
    fit_ref = np.abs(w_ref @ a.T - xyz).max(axis=1) / y
    assert np.all(close | (fit <= np.maximum(fit_ref, 1e-9)) | (fit_ref > 1e-6))
    assert (~close).sum() <= max(1, 0.02 * close.size)
    if close.all():
        assert report.unmatched == unmatched
        # Round-off level errors (matched pixels) differ; a real mismatch is the same.
        got = report.max_relative_error
        assert got == pytest.approx(max_err, rel=1e-6) or max(got, max_err) < 1e-9
    else:
        assert abs(report.unmatched - unmatched) <= (~close).sum()
    assert np.all(w >= 0)
    return w


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8, 16, 31, 81])
@pytest.mark.parametrize("preserve_power", [True, False])
def test_compiled_weights_match_the_pseudo_inverse_on_smooth_spectra(n, preserve_power):
    power, xyz, c = smooth_inputs(n, 300, n)
    assert_same(power, xyz, c, preserve_power=preserve_power)


@pytest.mark.parametrize("n", [3, 4, 8, 31])
def test_compiled_weights_match_on_random_counts_and_extreme_pixels(n):
    rng = np.random.default_rng(100 + n)
    power, xyz, c = smooth_inputs(n, 200, n)
    # Sparse priors (a few rays per pixel: most bands empty), as in the second correction.
    counts = rng.poisson(rng.uniform(0.05, 3.0, (200, 1)), (200, n)).astype(float)
    prior = counts * power.sum(axis=1, keepdims=True) / np.maximum(counts.sum(axis=1), 1)[:, None]
    assert_same(prior, xyz, c)
    extreme = np.vstack(
        [
            np.zeros((1, n)),  # zero power
            np.eye(n)[:1] * 5.0,  # a single band
            np.eye(n)[-1:] * 1e-30,  # a single, tiny band
            np.full((1, n), 1e30),  # huge power
            np.where(np.arange(n) < max(1, n // 4), 1.0, 0.0)[None],  # saturated blue
            np.where(np.arange(n) >= n - max(1, n // 4), 1.0, 0.0)[None],  # saturated red
            np.where(np.arange(n) % 2 == 0, 1.0, 1e-14)[None],  # near singular
        ]
    )
    target = np.vstack(
        [
            np.zeros(3),
            c[0] * 5.0,
            c[n // 2] * 1e-30,
            np.full(3, 1e32),
            c[0],
            c[-1] * 2.0,
            extreme[-1] @ c * 1.01,
        ]
    )
    assert_same(extreme, target, c)
    assert_same(extreme, extreme @ c, c)


def test_band_integrals_match_the_matrix_product():
    rng = np.random.default_rng(3)
    bands = uniform_bands(31, (380, 780))
    grid = np.arange(360.0, 831.0, 1.0)
    mat = bands.integration_matrix(grid)
    values = rng.normal(1.0, 1.0, (50, grid.size))
    np.testing.assert_allclose(
        integrate_bands(values, mat), np.maximum(values, 0) @ mat.T, rtol=1e-12
    )
    v32 = values.astype(np.float32)
    np.testing.assert_allclose(
        integrate_bands(v32, mat), np.maximum(v32.astype(np.float64), 0) @ mat.T, rtol=1e-12
    )
    assert integrate_bands(values[:0], mat).shape == (0, 31)


@pytest.mark.parametrize("n", [8, 31])
def test_pixels_their_few_bands_cannot_match_keep_their_powers_without_the_pseudo_inverse(n):
    """unreachable_as_given: a pixel with one or two bands of power whose XYZ lies far off
    their span gets its powers back (the pseudo-inverse's weights leave it unmatched too);
    pixels those bands can match, and every pixel with more bands, are solved as before."""
    power, xyz, cmf = smooth_inputs(n, 600, seed=5)
    rng = np.random.default_rng(6)
    sparse = np.zeros_like(power)
    for q in range(power.shape[0]):  # one or two bands with power, as one or two rays give
        k = rng.integers(1, 3)
        sel = rng.choice(n, size=k, replace=False)
        sparse[q, sel] = power[q, sel]
    # pixels 0–9: an XYZ their two bands reach exactly (positive combinations)
    for q in range(10):
        b1, b2 = rng.choice(n, size=2, replace=False)
        sparse[q] = 0.0
        sparse[q, [b1, b2]] = [1.0, 2.0]
        xyz[q] = 1.3 * cmf[b1] + 1.7 * cmf[b2]
    fast, fast_report = xyz_matched_weights(sparse, xyz, cmf, unreachable_as_given=True)
    slow, slow_report = xyz_matched_weights(sparse, xyz, cmf)
    err = np.abs(slow @ cmf - xyz).max(axis=1) / xyz[:, 1]
    kept = np.all(fast == sparse, axis=1) & ~np.all(slow == sparse, axis=1)
    assert kept[10:].mean() > 0.9  # nearly all the sparse pixels skip the pseudo-inverse
    assert not kept[:10].any()  # reachable ones are solved
    assert np.all(err[kept] > 1e-6)  # and those kept were unmatched by it too
    np.testing.assert_array_equal(fast[~kept], slow[~kept])
    assert fast_report.unmatched == slow_report.unmatched


def test_a_sparse_band_plan_gives_the_same_tables_with_and_without_the_shortcut(
    monkeypatch, tmp_path
):
    """About one ray per pixel (a large frame's case): counts, fluxes, the inexact pixels and
    the report of the band tables are those of the pseudo-inverse path, bit for bit."""
    import OpenImageIO as oiio

    import specsource
    import specsource.sampling.spectral as spectral

    rng = np.random.default_rng(9)
    img = tmp_path / "noise.exr"
    out = oiio.ImageOutput.create(str(img))
    assert out.open(str(img), oiio.ImageSpec(80, 60, 3, "float"))
    out.write_image(rng.uniform(0.0, 4.0, (60, 80, 3)).astype(np.float32))
    out.close()
    job = specsource.plan(img, rays=6000, bands=31, seed=4)
    gen = job._generator
    pixels = np.flatnonzero(job.allocation.counts.reshape(-1) > 0)
    fast = gen._build(pixels)
    fast_inexact, fast_err = gen._inexact.copy(), gen._max_err
    real = spectral.xyz_matched_weights
    monkeypatch.setattr(
        spectral,
        "xyz_matched_weights",
        lambda *a, unreachable_as_given=False, **k: real(*a, **k),
    )
    slow = gen._build(pixels)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(gen._inexact, fast_inexact)
    assert gen._max_err == fast_err and fast_inexact.sum() > 0
