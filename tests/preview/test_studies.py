"""Dispersion studies: three colours through a prism are three spots; filters; the report."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.preview.studies import (
    FilterSpec,
    dispersion_study,
    filtered,
    format_study,
    parse_filter,
    slit_sources,
)
from specsource.rays import RayBatch

HAS_OPTILAND = importlib.util.find_spec("optiland") is not None


@pytest.fixture(scope="module")
def slit(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    made = slit_sources(out, rays_per_pixel=400)
    return out, made


def test_slit_sources_make_what_this_specsource_can(slit):
    _, made = slit
    assert set(made) == {"rgb3", "bands8", "bands31", "continuous"}
    assert all(path.is_file() for path in made.values())


def test_chromatic_ideal_lens_study_runs_without_optiland(slit, tmp_path):
    _, made = slit
    report = dispersion_study(
        [made["rgb3"]], tmp_path, labels=["rgb3"], systems=("ideal-chromatic",)
    )
    entry = report["sources"]["rgb3"]["ideal-chromatic"]
    shifts = {b["wavelength_nm"]: b["focal_shift_mm"] for b in entry["bands"]}
    assert shifts[464.0] < 0 < shifts[611.0] and abs(shifts[549.0]) < 0.02
    widths = {b["wavelength_nm"]: b["slit_rms_width_mm"] for b in entry["bands"]}
    assert widths[549.0] < widths[611.0] < widths[464.0]  # the green is in focus: colour fringes
    assert (tmp_path / "rgb3-ideal-chromatic.png").is_file()
    assert "focal shift range" in format_study(report)


@pytest.mark.skipif(not HAS_OPTILAND, reason="optiland (the verify extra) is not installed")
def test_prism_turns_a_white_slit_into_three_spots(slit, tmp_path):
    _, made = slit
    report = dispersion_study(
        [made["rgb3"]],
        tmp_path,
        labels=["rgb3"],
        systems=("prism", "singlet"),
        filter_spec="bandpass:580:10",
    )
    prism = report["sources"]["rgb3"]["prism"]
    assert prism["spots"] == 3
    assert prism["band_covered_fraction"] < 0.3  # three narrow lines, not a band
    deviations = [b["deviation_deg"] for b in prism["bands"]]
    assert deviations == sorted(deviations, reverse=True)  # blue is deviated most
    singlet = report["sources"]["rgb3"]["singlet"]
    assert singlet["focal_shift_range_mm"] > 1.0
    assert report["filter"]["sources"]["rgb3"]["delta_E2000_mean"] == 0.0  # its own reference
    assert "3 spot(s)" in format_study(report)


def _spectral(made):
    from specsource.formats import read_rays

    needed = ("rgb3", "bands8", "bands31", "continuous")
    assert all(k in made for k in needed)
    assert len(np.unique(read_rays(made["continuous"]).wavelength_nm)) >= 100  # a spectrum
    return [made[k] for k in needed], list(needed)


@pytest.mark.skipif(not HAS_OPTILAND, reason="optiland (the verify extra) is not installed")
def test_prism_spots_of_spectral_sources(slit, tmp_path):
    files, labels = _spectral(slit[1])
    report = dispersion_study(files, tmp_path, labels=labels, systems=("prism",))
    prism = {k: v["prism"] for k, v in report["sources"].items()}
    assert [prism[k]["spots"] for k in ("rgb3", "bands8")] == [3, 8]
    assert 12 <= prism["bands31"]["spots"] <= 31  # the red bands merge: F2 disperses less there
    assert prism["continuous"]["spots"] == 1
    covered = [prism[k]["band_covered_fraction"] for k in labels]
    assert covered == sorted(covered) and covered[-1] > 0.95 and covered[0] < 0.2


def test_filter_study_shows_the_three_colour_error(slit, tmp_path):
    files, labels = _spectral(slit[1])
    report = dispersion_study(
        files, tmp_path, labels=labels, systems=("ideal-chromatic",), filter_spec="bandpass:580:10"
    )
    de = {k: v["delta_E2000_mean"] for k, v in report["filter"]["sources"].items()}
    assert report["filter"]["reference"] == "continuous" and de["continuous"] == 0.0
    assert de["rgb3"] > 20 and de["bands31"] < 0.25 * de["rgb3"]
    # the chromatic lens blurs each wavelength its own way: the three lines' light lands
    # elsewhere than the spectrum's, thirty-one bands' nearly where it does
    assert report["misplaced_flux_reference"] == "continuous"
    moved = {k: v["ideal-chromatic"]["misplaced_flux"] for k, v in report["sources"].items()}
    assert moved["continuous"] == 0.0 and moved["bands31"] < moved["rgb3"]
    assert "misplaced (against continuous)" in format_study(report)


def test_filters():
    bp = parse_filter("bandpass:580:10")
    assert bp == FilterSpec("bandpass", 580.0, 10.0)
    t = bp.transmission(np.array([575.0, 580.0, 585.0]))
    np.testing.assert_allclose(t, [0.5, 1.0, 0.5])
    lp = parse_filter("longpass:560:20")
    np.testing.assert_allclose(lp.transmission(np.array([550.0, 560.0, 570.0])), [0.1, 0.5, 0.9])
    sp = parse_filter("SHORTPASS:500:20")
    assert sp.transmission(np.array([400.0]))[0] > 0.99 and math.isclose(
        sp.transmission(np.array([500.0]))[0], 0.5
    )
    for bad in ("bandpass:580", "notch:580:10", "bandpass:-1:10", "bandpass:a:b"):
        with pytest.raises(OptionError, match="--filter"):
            parse_filter(bad)
    batch = RayBatch(
        *(np.zeros(3),) * 5,
        n=np.ones(3),
        flux=np.ones(3),
        wavelength_nm=np.array([575.0, 580.0, 700.0]),
    )
    (out,) = filtered([batch], bp.transmission)
    np.testing.assert_allclose(
        out.flux, bp.transmission(batch.wavelength_nm), rtol=1e-6, atol=1e-30
    )


def test_study_options_are_checked(slit, tmp_path):
    _, made = slit
    with pytest.raises(OptionError, match="--systems"):
        dispersion_study([made["rgb3"]], tmp_path, systems=("mirror",))
    with pytest.raises(OptionError, match="--label"):
        dispersion_study([made["rgb3"]], tmp_path, labels=["a", "b"], systems=("ideal-chromatic",))
    with pytest.raises(OptionError, match="RAYFILES"):
        dispersion_study([], tmp_path)
