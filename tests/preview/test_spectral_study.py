"""The spectral slit scene: its measured spectra against its RGB preview upsampled (issue 12).

The scenes are written by the package and read back through its own spectral decode; the
physics point is that the measured source puts the line's flux at the line (and none in the
notch), which no source made from the same colour can do.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.preview.spectral_study import (
    LINE_FRACTION,
    LINE_FWHM_NM,
    LINE_NM,
    NOTCH_FLOOR,
    NOTCH_FWHM_NM,
    NOTCH_NM,
    SLIT_LUMINANCE_CD_M2,
    feature_band_nm,
    format_spectral_study,
    preview_rgb,
    spectral_slit_sources,
    spectral_slit_study,
    upsampling_methods,
    write_spectral_slit,
)
from specsource.preview.studies import SLIT_IMAGE_PX, misplaced_flux

HAS_OPTILAND = importlib.util.find_spec("optiland") is not None
SLIT_ROW = SLIT_IMAGE_PX[1] // 2


def _decoded(path):
    """The slit row's spectrum (every column) and the preview, through ``read_image``."""
    from specsource.imaging import read_image

    image = read_image(path)
    cube = image.spectral
    assert cube is not None and cube.quantity == "radiance" and cube.units_source == "file"
    rows = cube.read_rows(0, cube.height).astype(np.float64)  # (H, W, K)
    assert rows.shape == (SLIT_IMAGE_PX[1], SLIT_IMAGE_PX[0], cube.n_wavelengths)
    dark = np.delete(rows, SLIT_ROW, axis=0)
    assert not dark.any()  # black outside the slit
    slit = rows[SLIT_ROW]
    np.testing.assert_array_equal(slit, np.broadcast_to(slit[0], slit.shape))  # one spectrum
    return np.asarray(cube.wavelengths_nm, np.float64), slit[0], np.asarray(image.pixels)


def _half_level_crossings(wl, values, level):
    """Wavelengths where the piecewise-linear spectrum crosses ``level`` (linear in each step)."""
    s = np.sign(values - level)
    i = np.flatnonzero(s[:-1] != s[1:])
    return wl[i] + (level - values[i]) * (wl[i + 1] - wl[i]) / (values[i + 1] - values[i])


def _luminance(wl, radiance):
    """683 ∫ L ȳ dλ, with colour-science's ȳ on a fine grid (independent of the writer)."""
    from specsource.colourspace._colour import import_colour

    colour = import_colour()
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    fine = np.arange(380.0, 780.0 + 1e-9, 0.05)
    ybar = np.interp(fine, np.asarray(cmfs.wavelengths), np.asarray(cmfs.values)[:, 1])
    return 683.0 * np.trapezoid(np.interp(fine, wl, radiance) * ybar, fine)


def test_line_scene_reads_back_as_a_narrow_line_on_a_dim_continuum(tmp_path):
    wl, radiance, pixels = _decoded(write_spectral_slit(tmp_path / "line.exr", "line"))
    peak = int(np.argmax(radiance))
    assert wl[peak] == LINE_NM
    edges = _half_level_crossings(wl, radiance, radiance[peak] / 2)
    assert len(edges) == 2 and edges[1] - edges[0] == pytest.approx(LINE_FWHM_NM, abs=0.05)
    # the line holds LINE_FRACTION of the radiance: what lies above the continuum near it
    near = np.abs(wl - LINE_NM) <= 10.0
    floor = np.interp(wl, wl[~near], radiance[~near])
    line = np.trapezoid(radiance - floor, wl) / np.trapezoid(radiance, wl)
    assert line == pytest.approx(LINE_FRACTION, abs=0.01)
    assert radiance[peak] > 100 * floor[peak]  # a dim continuum
    assert _luminance(wl, radiance) == pytest.approx(SLIT_LUMINANCE_CD_M2, rel=1e-3)
    # the preview is that spectrum's colour, and inside sRGB (so it is exact)
    rgb = pixels[SLIT_ROW, 0]
    np.testing.assert_allclose(rgb, preview_rgb(wl, radiance), rtol=1e-6)
    assert (rgb > 0).all() and rgb[0] > rgb[1] > rgb[2]  # sodium yellow-orange
    assert not np.delete(pixels, SLIT_ROW, axis=0).any()


def test_notch_scene_reads_back_as_a_deep_notch_in_daylight(tmp_path):
    wl, radiance, pixels = _decoded(write_spectral_slit(tmp_path / "notch.exr", "notch"))
    from specsource.spectra._colorimetry import illuminant_spd

    d65 = illuminant_spd("D65", wl)
    ratio = radiance / d65  # the notch's transmission: 1 outside it
    outside = np.abs(wl - NOTCH_NM) > NOTCH_FWHM_NM / 2 + 1.0
    np.testing.assert_allclose(ratio[outside], ratio[outside][0], rtol=1e-6)  # float32
    depth = 1.0 - ratio.min() / ratio[outside][0]
    assert depth == pytest.approx(1.0 - NOTCH_FLOOR, abs=1e-6)
    assert wl[np.argmin(ratio)] == pytest.approx(NOTCH_NM, abs=NOTCH_FWHM_NM / 2)
    edges = _half_level_crossings(wl, ratio / ratio[outside][0], (1.0 + NOTCH_FLOOR) / 2)
    assert len(edges) == 2 and edges[1] - edges[0] == pytest.approx(NOTCH_FWHM_NM, abs=1e-4)
    assert _luminance(wl, radiance) == pytest.approx(SLIT_LUMINANCE_CD_M2, rel=1e-3)
    np.testing.assert_allclose(pixels[SLIT_ROW, 0], preview_rgb(wl, radiance), rtol=1e-6)


def _wavelength_flux(path):
    from specsource.formats import read_rays

    rays = read_rays(path)
    return rays.wavelength_nm.astype(np.float64), rays.flux.astype(np.float64)


def _fraction(path, band):
    lam, flux = _wavelength_flux(path)
    return float(flux[(lam >= band[0]) & (lam <= band[1])].sum() / flux.sum())


def _xyz(path):
    from specsource.spectra._colorimetry import cmfs_at

    lam, flux = _wavelength_flux(path)
    return flux @ cmfs_at(lam)


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    out = tmp_path_factory.mktemp("spectral-slit")
    return spectral_slit_sources(out, rays_per_pixel=300, methods=["all"], control=False)


def test_measured_source_puts_the_line_flux_at_the_line_and_upsampling_cannot(sources):
    band = feature_band_nm("line")
    assert band == (LINE_NM - LINE_FWHM_NM, LINE_NM + LINE_FWHM_NM)
    line = sources["line"]
    assert list(line) == [
        "line-jakob2019",
        "line-mallett2019",
        "line-smits1999",
        "line-measured",
    ]
    # ±FWHM holds erf(2√(ln 2)) = 98.1 % of a Gaussian line: most of the flux is there
    expected = LINE_FRACTION * math.erf(2.0 * math.sqrt(math.log(2.0)))
    measured = _fraction(line["line-measured"], band)
    assert measured > 0.5 and measured == pytest.approx(expected, abs=0.03)
    for label in ("line-jakob2019", "line-mallett2019", "line-smits1999"):
        # the same colour (the preview is exact; smits1999 is no exact round trip) ...
        rtol = 0.2 if label == "line-smits1999" else 0.02
        np.testing.assert_allclose(_xyz(line[label]), _xyz(line["line-measured"]), rtol=rtol)
        # ... but a smooth spectrum: a 6 nm band holds a few per cent of its flux
        assert _fraction(line[label], band) < 0.1 * measured


def test_measured_source_leaves_the_notch_dark_and_upsampling_fills_it(sources):
    band = feature_band_nm("notch")
    notch = sources["notch"]
    measured = _fraction(notch["notch-measured"], band)
    assert measured < 0.005  # 1 % of the continuum left in a 10 nm band of 400
    for label in ("notch-jakob2019", "notch-mallett2019", "notch-smits1999"):
        np.testing.assert_allclose(_xyz(notch[label]), _xyz(notch["notch-measured"]), rtol=0.02)
        assert _fraction(notch[label], band) > 0.015 > 3 * measured


def test_misplaced_flux_closed_forms():
    p = np.array([0.0, 1.0, 3.0, 0.5])
    assert misplaced_flux(p, p) == 0.0
    assert misplaced_flux(p, 7.5 * p) == pytest.approx(0.0, abs=1e-15)  # normalised
    assert misplaced_flux([1.0, 2.0, 0.0, 0.0], [0.0, 0.0, 4.0, 1.0]) == 1.0  # disjoint
    # a box of n bins moved by k bins: k/n of it lands elsewhere
    n, k = 10, 3
    a, b = np.zeros(40), np.zeros(40)
    a[5 : 5 + n], b[5 + k : 5 + k + n] = 1.0, 1.0
    assert misplaced_flux(a, b) == pytest.approx(k / n)
    # a fraction f of the flux moved to empty bins: exactly f is misplaced
    f = 0.3
    assert misplaced_flux([1.0, 0.0], [1.0 - f, f]) == pytest.approx(f)
    assert misplaced_flux(a, b) == misplaced_flux(b, a)  # symmetric
    for bad in (([1.0, 2.0], [1.0]), ([0.0, 0.0], [1.0, 0.0]), ([1.0, -1.0], [1.0, 1.0])):
        with pytest.raises(ValueError):
            misplaced_flux(*bad)


def test_methods_are_checked():
    assert upsampling_methods(["all"]) == ("jakob2019", "mallett2019", "smits1999")
    assert upsampling_methods(["Smits1999", "jakob2019", "smits1999"]) == (
        "smits1999",
        "jakob2019",
    )
    for bad in (["otsu2018"], ["nope"], []):  # otsu2018 upsamples reflectance only
        with pytest.raises(OptionError, match="--method"):
            upsampling_methods(bad)


def _check_reference(report, scene):
    summary = report["scenes"][scene]["summary"]
    ref = summary[f"{scene}-measured"]
    # the reference against itself
    assert ref["delta_E2000_mean"] == 0.0 and ref["delta_E2000_p95"] == 0.0
    assert all(v == 0.0 for v in ref["misplaced_flux"].values())
    study = report["scenes"][scene]["study"]
    assert study["filter"]["reference"] == study["misplaced_flux_reference"] == f"{scene}-measured"
    # another seed of the measured spectra: sampling noise only, far below the spectra's error
    control, upsampled = summary[f"{scene}-measured-seed2"], summary[f"{scene}-jakob2019"]
    assert control["delta_E2000_mean"] < 0.2 * upsampled["delta_E2000_mean"]
    # without the filter the upsampled source has the measured colour (up to sampling noise)
    assert upsampled["unfiltered_delta_E2000_mean"] < 2.0
    return summary


def test_line_through_a_sodium_filter(tmp_path):
    report = spectral_slit_study(
        tmp_path,
        rays_per_pixel=150,
        methods=["jakob2019"],
        systems=(),
        filter_spec="bandpass:589:5",
        scenes=("line",),
    )
    assert "half the L1 distance" in report["misplaced_flux_definition"]
    line = _check_reference(report, "line")
    # the sodium filter passes the line: the upsampled hump renders it far darker
    assert line["line-jakob2019"]["delta_E2000_mean"] > 20
    assert (tmp_path / "line-jakob2019-filter.png").is_file()
    text = format_spectral_study(report)
    assert "line-jakob2019" in text and "filter ΔE2000" in text


def test_notch_through_a_sodium_filter(tmp_path):
    report = spectral_slit_study(
        tmp_path,
        rays_per_pixel=150,
        methods=["jakob2019"],
        systems=(),
        filter_spec="bandpass:589:5",
        scenes=("notch",),
    )
    notch = _check_reference(report, "notch")
    # the filter blocks the notched daylight; the upsampled spectrum has no notch and passes
    assert notch["notch-jakob2019"]["delta_E2000_mean"] > 10


@pytest.mark.slow  # several seconds: a full study
@pytest.mark.skipif(not HAS_OPTILAND, reason="optiland (the verify extra) is not installed")
def test_prism_puts_the_upsampled_line_in_the_wrong_rows(tmp_path):
    report = spectral_slit_study(
        tmp_path, rays_per_pixel=400, methods=["jakob2019"], systems=("prism",), scenes=("line",)
    )
    line = report["scenes"]["line"]["summary"]
    assert line["line-measured"]["misplaced_flux"]["prism"] == 0.0
    # the line's image carries ~60 % of the flux; the hump spreads it over the whole band
    assert line["line-jakob2019"]["misplaced_flux"]["prism"] > 0.45
    assert line["line-measured-seed2"]["misplaced_flux"]["prism"] < 0.15  # sampling noise
    prism = report["scenes"]["line"]["study"]["sources"]
    assert (tmp_path / "line-measured-prism.png").is_file()
    assert prism["line-measured"]["prism"]["dispersion_mm"] > 5  # the continuum spans 380-780


def test_prism_without_optiland_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    from specsource.preview import systems

    monkeypatch.setattr(systems, "optiland_available", lambda: False)
    out = tmp_path / "study"
    with pytest.raises(systems.MissingDependencyError, match="optiland"):
        spectral_slit_study(out, systems=("prism",))
    with pytest.raises(OptionError, match="--method"):
        spectral_slit_study(out, methods=["otsu2018"], systems=("ideal-chromatic",))
    assert not out.exists()
