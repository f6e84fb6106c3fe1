"""jakob2019: oracle (colour-science), round trips, extremes, tables and cache."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.spectra import upsample, upsample_coefficients
from specsource.spectra._sigmoid import sigmoid_spectra, to_dimensional, to_dimensionless
from specsource.spectra.jakob2019 import (
    Jakob2019Table,
    build_jakob2019_table,
    jakob2019_table,
    lightness_scale,
    load_table,
    packaged_table_path,
    upsample_jakob2019,
)


# --------------------------------------------------------------------------
# colour-science as the oracle
# --------------------------------------------------------------------------
def test_lightness_scale_and_dimensions_match_colour(colour):
    from colour.recovery.jakob2019 import dimensionalise_coefficients
    from colour.recovery.jakob2019 import lightness_scale as colour_scale

    for n in (3, 12, 64):
        np.testing.assert_allclose(lightness_scale(n), colour_scale(n), rtol=0, atol=1e-15)
    c = np.random.default_rng(0).normal(0, 50, (20, 3))
    shape = colour.SpectralShape(360, 780, 1)
    ref = np.array([dimensionalise_coefficients(ci, shape) for ci in c])
    np.testing.assert_allclose(to_dimensional(c), ref, rtol=1e-12)
    np.testing.assert_allclose(to_dimensionless(ref), c, rtol=1e-9, atol=1e-9)


def test_lookup_equals_colour_lut(colour, small_table, tmp_path):
    """Same table (a .coeff file): our lookup and spectra equal colour's LUT3D_Jakob2019."""
    path = small_table.write_coeff(tmp_path / "srgb.coeff")
    lut = colour.recovery.LUT3D_Jakob2019().read(path)
    ours = Jakob2019Table.read_coeff(path)
    rng = np.random.default_rng(1)
    # colour divides by (max + 1e-10): stay well away from black
    rgb = np.concatenate([rng.random((300, 3)) * 0.98 + 0.01, np.eye(3), [[1.0, 1.0, 0.5]]])
    # compared in the dimensionless form (t in [0, 1]), where 1e-6 moves S by < 1e-6
    np.testing.assert_allclose(
        ours.lookup(rgb), to_dimensionless(lut.RGB_to_coefficients(rgb)), rtol=1e-6, atol=1e-6
    )
    shape = colour.SpectralShape(360, 780, 5)
    model = upsample_jakob2019(rgb, mode="reflectance", table=ours, dark="table")
    mine = model.evaluate(shape.wavelengths)
    theirs = np.array([lut.RGB_to_sd(c, shape).values for c in rgb])
    # greys are closed-form here, colour interpolates them: compare non-greys
    grey = np.ptp(rgb, -1) == 0
    np.testing.assert_allclose(mine[~grey], theirs[~grey], rtol=0, atol=1e-6)


def test_table_nodes_reach_their_colours_by_colours_own_objective(colour, small_table):
    """colour's own Jakob 2019 error function (ΔE76) at our node coefficients."""
    from colour.recovery.jakob2019 import error_function

    shape = colour.SpectralShape(360, 780, 1)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    ill = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    from specsource.spectra._colorimetry import colorimetry

    cm = colorimetry("sRGB")
    n = small_table.size
    ls = lightness_scale(n)
    s = np.linspace(0, 1, n)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(40):
        i, L, j, k = rng.integers(3), rng.integers(1, n), rng.integers(n), rng.integers(n)
        rgb = np.zeros(3)
        rgb[i], rgb[(i + 2) % 3], rgb[(i + 1) % 3] = ls[L], ls[L] * s[j], ls[L] * s[k]
        xyz_n = colour.sd_to_XYZ(ill, cmfs, method="Integration") / 100
        target = colour.XYZ_to_Lab(cm.rgb_to_xyz @ rgb, colour.XYZ_to_xy(xyz_n))
        err, _ = error_function(small_table.coefficients[i, L, j, k], target, cmfs, ill)
        worst = max(worst, float(err))
    assert worst < 1e-3


def test_sigmoid_matches_colour_sd(colour):
    c = np.random.default_rng(4).normal(0, 30, (10, 3))
    shape = colour.SpectralShape(360, 830, 10)
    ref = np.array([colour.recovery.sd_Jakob2019(d, shape).values for d in to_dimensional(c)])
    np.testing.assert_allclose(sigmoid_spectra(c, shape.wavelengths), ref, atol=1e-9)


# --------------------------------------------------------------------------
# Round trips (CIE 1931 2°, 1 nm, CIEDE2000 against the input)
# --------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["emission", "reflectance"])
def test_round_trip_grid_plain(harness, grid17, srgb_reflectance_table, mode):
    model = upsample_coefficients(grid17, "jakob2019", mode=mode)
    dE = harness.round_trip(model, grid17)
    assert dE.max() <= 0.11
    assert dE.mean() <= 0.01


@pytest.mark.parametrize("mode", ["emission", "reflectance"])
def test_round_trip_colorchecker_plain(harness, colorchecker_rgb, srgb_reflectance_table, mode):
    dE = harness.round_trip(upsample_coefficients(colorchecker_rgb, mode=mode), colorchecker_rgb)
    assert dE.max() <= 0.11
    assert dE.mean() <= 0.01


def test_round_trip_paper_lookup(harness, grid17, colorchecker_rgb, srgb_reflectance_table):
    """dark="table" (the paper's 3-D lookup everywhere): the grid target holds; on the
    mid-dark, near-neutral ColorChecker patches its mean is 0.022 (lightness
    interpolation) — pinned so that a regression shows."""
    grid = harness.round_trip(
        upsample_coefficients(grid17, mode="reflectance", dark="table"), grid17
    )
    assert grid.max() <= 0.11
    assert grid.mean() <= 0.01
    cc = harness.round_trip(
        upsample_coefficients(colorchecker_rgb, mode="reflectance", dark="table"), colorchecker_rgb
    )
    assert cc.max() <= 0.11
    assert cc.mean() <= 0.025


def test_dark_reflectances_keep_their_luminance(harness, srgb_reflectance_table):
    rng = np.random.default_rng(21)
    chroma = rng.random((300, 3))
    chroma /= chroma.max(-1, keepdims=True)
    for v in (1e-6, 3e-5, 1e-3, 0.02, 0.3, 0.5):
        rgb = chroma * v
        err = _luminance_error(harness, upsample_coefficients(rgb, mode="reflectance"), rgb)
        assert err.max() < 1e-3, v
    # the paper's lookup loses luminance in the dark (why "scaled" is the default)
    rgb = chroma * 1e-4
    paper = _luminance_error(
        harness, upsample_coefficients(rgb, mode="reflectance", dark="table"), rgb
    )
    assert paper.mean() > 0.05


def test_scaled_and_table_paths_meet_at_half(srgb_reflectance_table):
    rng = np.random.default_rng(22)
    chroma = rng.random((50, 3))
    chroma /= chroma.max(-1, keepdims=True)
    wl = np.arange(380.0, 781.0, 10.0)
    below = upsample(chroma * 0.5, mode="reflectance", wavelengths_nm=wl)
    above = upsample(chroma * 0.5000001, mode="reflectance", wavelengths_nm=wl)
    assert np.abs(below - above).max() < 0.01


@pytest.mark.parametrize("mode", ["emission", "reflectance"])
def test_round_trip_refined(harness, grid17, colorchecker_rgb, srgb_reflectance_table, mode):
    for rgb in (grid17, colorchecker_rgb):
        model = upsample_coefficients(rgb, mode=mode, refine=1)
        dE = harness.round_trip(model, rgb)
        assert dE.max() <= 0.002
        assert dE.mean() <= 1e-4


def test_refinement_at_1nm_is_exact_enough(harness, colorchecker_rgb, srgb_reflectance_table):
    model = upsample_coefficients(colorchecker_rgb, mode="reflectance", refine=2, refine_step_nm=1)
    assert harness.round_trip(model, colorchecker_rgb).max() <= 1e-3


# --------------------------------------------------------------------------
# Extremes
# --------------------------------------------------------------------------
def test_reflectance_bounded(grid17, srgb_reflectance_table):
    wl = np.arange(360.0, 831.0, 2.0)
    for refine in (0, 1):
        s = upsample(grid17, mode="reflectance", wavelengths_nm=wl, refine=refine)
        assert s.min() >= 0.0
        assert s.max() <= 1.0


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_no_nan_or_inf_for_any_finite_input(dtype):
    vals = [0.0, 1e-30, 1e-9, 1e-6, 0.5, 1.0, 65504.0, 1e30]
    rgb = np.array(np.meshgrid(vals, vals, vals, indexing="ij")).reshape(3, -1).T
    rgb = rgb.astype(dtype)
    for refine in (0, 1):
        s = upsample(rgb, wavelengths_nm=np.arange(360.0, 831.0, 10.0), refine=refine)
        assert s.dtype == dtype
        assert np.all(np.isfinite(s))
        assert np.all(s >= 0)
    assert np.all(upsample(np.zeros((2, 3))) == 0.0)


@pytest.mark.parametrize("refine", [0, 1])
def test_emission_scale_invariance(refine):
    rng = np.random.default_rng(8)
    c = rng.random((64, 3)) * rng.random((64, 1))
    c[0] = [1.0, 0.0, 0.0]
    c[1] = [0.3, 0.3, 0.3]
    wl = np.arange(380.0, 781.0, 5.0)
    base = upsample(c, wavelengths_nm=wl, refine=refine)
    for k in (1e-6, 1e-3, 0.5, 3.0, 1e3, 1e6):
        scaled = upsample(k * c, wavelengths_nm=wl, refine=refine)
        np.testing.assert_allclose(scaled, k * base, rtol=1e-6, atol=0)


def _luminance_error(harness, model, rgb):
    spectra = model.evaluate(harness.wl)
    if model.mode == "emission":
        Y = harness.xyz_emission(spectra)[:, 1]
    else:
        Y = harness.xyz_reflectance(spectra)[:, 1]
    want = harness.rgb_to_xyz(rgb)[:, 1]
    return np.abs(Y / want - 1.0)


EXTREMES = np.array(
    [
        [1, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [0, 1, 1],
        [1, 0, 1],
        [1, 1, 0],
        [1, 1, 1],
        [0.18, 0.18, 0.18],
        [1e-6, 1e-6, 1e-6],
        [1e-6, 0, 0],
        [1e-6, 5e-7, 2e-6],
        [1e-6, 1e-6, 0],
    ],
    float,
)


def test_extremes_emission(harness):
    model = upsample_coefficients(EXTREMES)
    assert harness.round_trip(model, EXTREMES).max() < 0.01
    assert _luminance_error(harness, model, EXTREMES).max() < 1e-4
    refined = upsample_coefficients(EXTREMES, refine=1)
    assert _luminance_error(harness, refined, EXTREMES).max() < 1e-5


def test_extremes_reflectance(harness, srgb_reflectance_table):
    model = upsample_coefficients(EXTREMES, mode="reflectance")
    dE = harness.round_trip(model, EXTREMES)
    assert dE.max() < 0.01
    # relative luminance, not only ΔE: 1e-6 blacks keep their luminance
    assert _luminance_error(harness, model, EXTREMES).max() < 1e-3
    white = model.evaluate(harness.wl)[6]
    np.testing.assert_allclose(white, 1.0, rtol=1e-15)  # closed-form grey: exactly flat


def test_exact_black_and_greys_are_closed_form():
    rgb = np.array([[0, 0, 0], [0.25, 0.25, 0.25], [4.0, 4.0, 4.0]])
    s = upsample(rgb, wavelengths_nm=[400.0, 550.0, 700.0], white_luminance_cd_m2=683.0)
    assert np.all(s[0] == 0.0)
    from specsource.spectra import illuminant_spd

    d65 = illuminant_spd("D65", [400.0, 550.0, 700.0])
    np.testing.assert_allclose(s[1], 0.25 * d65, rtol=1e-14)
    np.testing.assert_allclose(s[2], 4.0 * d65, rtol=1e-14)


# --------------------------------------------------------------------------
# Wide gamut: unreachable colours are counted, never hidden
# --------------------------------------------------------------------------
@pytest.mark.parametrize(("space", "cname"), [("Rec.2020", "ITU-R BT.2020")])
def test_wide_gamut_unreachable_counted(make_harness, space, cname):
    h = make_harness(cname)
    from specsource.spectra._colorimetry import colorimetry

    cm = colorimetry(space)
    srgb = colorimetry("sRGB")
    rng = np.random.default_rng(11)
    inside = (rng.random((30, 3)) * 0.8 + 0.1) @ (cm.xyz_to_rgb @ srgb.rgb_to_xyz).T
    rgb = np.concatenate([inside, np.eye(3)])  # + the Rec.2020 primaries
    model = upsample_coefficients(
        rgb, colourspace=space, mode="reflectance", table_size=16, slice_size=32
    )
    dE = h.round_trip(model, rgb)
    rep = model.report
    assert rep.n_unreachable == int(np.sum(dE > rep.delta_E_threshold))
    assert rep.n_unreachable >= 3  # the primaries are far outside reflectance
    assert rep.worst_delta_E == pytest.approx(dE.max(), rel=0.02)
    assert rep.worst_delta_E > 10
    # in emission the sRGB-gamut colours are reached; the count is still reported
    em = upsample_coefficients(rgb, colourspace=space, slice_size=32)
    dEm = h.round_trip(em, rgb)
    assert em.report.n_unreachable == int(np.sum(dEm > 1.0))
    assert dEm[:30].max() < 1.0


def test_srgb_gamut_check_on_request(grid17):
    model = upsample_coefficients(grid17, check_gamut=True)
    assert model.report.n_unreachable == 0
    assert model.report.worst_delta_E < 0.02
    assert upsample_coefficients(grid17).report.n_unreachable is None


# --------------------------------------------------------------------------
# Tables: shipped, cached, keyed; .coeff interchange
# --------------------------------------------------------------------------
def test_shipped_emission_table_is_current():
    path = packaged_table_path("sRGB", "emission", 256)
    assert path.is_file()
    assert path.stat().st_size < 3_000_000
    table = jakob2019_table("sRGB", "emission")
    shipped = load_table(path)
    assert shipped is not None
    assert shipped.key == table.key  # stale data/ would fail here: rerun data/make_jakob_tables.py
    assert table.worst_residual < 1e-4


def test_cache_is_keyed_and_reused(table_cache, monkeypatch):
    import specsource.spectra.jakob2019 as j

    # a registry of its own: clearing the session's would make every later user of the
    # 64³ table rebuild it (~25 s) when it was loaded from another cache directory
    monkeypatch.setattr(j, "_TABLES", {})
    first = jakob2019_table("Display P3", "reflectance", 8)
    files = sorted(table_cache.glob("jakob2019_DisplayP3_reflectance8-*.npz"))
    assert len(files) == 1
    assert first.key in files[0].name
    j._TABLES.clear()

    def no_build(*a, **k):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(j, "build_jakob2019_table", no_build)
    again = jakob2019_table("Display P3", "reflectance", 8)
    np.testing.assert_array_equal(again.coefficients, first.coefficients)
    # another size or space is another key
    assert first.key != j.input_key(j._table_inputs(j.colorimetry("Display P3"), "reflectance", 9))
    assert first.key != j.input_key(j._table_inputs(j.colorimetry("sRGB"), "reflectance", 8))


def test_corrupt_cache_file_is_rebuilt(table_cache):
    import specsource.spectra.jakob2019 as j

    key = j.input_key(j._table_inputs(j.colorimetry("sRGB"), "emission", 6))
    bad = table_cache / f"jakob2019_sRGB_emission6-{key}.npz"
    bad.write_bytes(b"not a zip")
    j._TABLES.pop(key, None)
    table = jakob2019_table("sRGB", "emission", 6)
    assert table.coefficients.shape == (3, 6, 6, 3)
    assert load_table(bad, key) is not None  # replaced by a good file


def test_coeff_round_trip(small_table, tmp_path):
    back = Jakob2019Table.read_coeff(small_table.write_coeff(tmp_path / "t.coeff"))
    assert back.size == small_table.size
    np.testing.assert_allclose(
        to_dimensional(back.coefficients[:, 1:]),
        to_dimensional(small_table.coefficients[:, 1:]),
        rtol=1e-6,
        atol=1e-6 * np.abs(to_dimensional(small_table.coefficients)).max(),
    )
    (tmp_path / "bad.coeff").write_bytes(b"XXXX1234")
    with pytest.raises(OptionError, match="SPEC"):
        Jakob2019Table.read_coeff(tmp_path / "bad.coeff")


def test_options_are_validated(small_table):
    rgb = np.array([[0.2, 0.3, 0.4]])
    with pytest.raises(OptionError, match="refine"):
        upsample_jakob2019(rgb, refine=-1)
    with pytest.raises(OptionError, match="refine_step_nm"):
        upsample_jakob2019(rgb, refine=1, refine_step_nm=8.0)
    with pytest.raises(OptionError, match="table_size"):
        upsample_jakob2019(rgb, mode="reflectance", table_size=2)
    with pytest.raises(OptionError, match="emission needs an emission table"):
        upsample_jakob2019(rgb, table=small_table)  # a reflectance table in emission mode
    with pytest.raises(OptionError, match="dark"):
        upsample_jakob2019(rgb, mode="reflectance", dark="clip")


def test_build_progress_and_residuals():
    seen: list[float] = []
    t = build_jakob2019_table("sRGB", "emission", 8, progress=seen.append)
    assert seen[-1] == 1.0
    assert seen == sorted(seen)
    assert t.worst_residual < 1e-4
    assert t.coefficients.shape == (3, 8, 8, 3)


def test_evaluate_chunks_and_rays_agree():
    rng = np.random.default_rng(12)
    rgb = rng.random((5, 7, 3)) * 10
    model = upsample_coefficients(rgb)
    wl = np.linspace(360, 830, 33)
    full = model.evaluate(wl)
    assert full.shape == (5, 7, 33)
    idx = np.array([3, 34, 0, 17])
    np.testing.assert_array_equal(model.evaluate(wl, index=idx), full.reshape(35, 33)[idx])
    lam = rng.uniform(360, 830, 200)
    pix = rng.integers(0, 35, 200)
    ref = np.array([model.evaluate([lv], index=[p])[0, 0] for lv, p in zip(lam, pix, strict=True)])
    np.testing.assert_allclose(model.evaluate_at(lam, pix), ref, rtol=1e-12)
    # coefficients and scale (float64), and the float32 copy of the RGB the integrals look up
    assert model.nbytes == 35 * 4 * 8 + 35 * 3 * 4
