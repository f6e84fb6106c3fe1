"""``specsource render`` and ``specsource study``: exit codes, JSON report, files written."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from specsource import convert
from specsource.formats import read_sidecar, sidecar_path

HAS_OPTILAND = importlib.util.find_spec("optiland") is not None


def _png(path: Path, pixels: np.ndarray) -> Path:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


def _read(path: Path) -> np.ndarray:
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    try:
        return np.asarray(inp.read_image(0, 0, 0, inp.spec().nchannels, "uint8"))
    finally:
        inp.close()


@pytest.fixture(scope="module")
def rayfile(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("render-cli")
    rng = np.random.default_rng(0)
    pixels = rng.integers(40, 256, (10, 15, 3)).astype(np.uint8)
    out = tmp / "rays.npy"
    convert(_png(tmp / "small.png", pixels), out, rays_per_pixel=8, seed=2, mode="rgb3")
    return out


def test_render_json_report(cli, rayfile, tmp_path):
    png = tmp_path / "out.png"
    r = cli("render", rayfile, "-o", png, "--json")
    assert r.code == 0, r.err
    report = json.loads(r.out)
    side = read_sidecar(rayfile)
    for key in (
        "rays_traced",
        "rays_lost",
        "rays_missed",
        "rays_vignetted",
        "flux_in",
        "flux_out",
        "flux_lost",
        "image_plane",
        "bands",
        "system",
        "png",
        "exposure_ev",
    ):
        assert key in report, key
    assert report["rays_traced"] == side["n_rays"] and report["rays_lost"] == 0
    assert report["flux_in"] == pytest.approx(side["total_flux"], rel=1e-6)
    assert report["flux_out"] == pytest.approx(report["flux_in"], rel=1e-12)
    assert report["system"]["name"] == "ideal" and report["system"]["focal_length_mm"] == 50.0
    plane = report["image_plane"]
    # the manual's geometry: 3000 mm at 10 008 mm through f = 50 mm → about 15 mm, + 2 × 2 %
    assert plane["grid"] == "auto" and plane["pixels"][0] == 512
    assert plane["size_mm"][0] == pytest.approx(1.04 * 3000 * 50 / (10008 - 50), rel=0.01)
    assert plane["z_mm"] == pytest.approx(50 * 10008 / (10008 - 50))
    assert [b["wavelength_nm"] for b in report["bands"]] == [464.0, 549.0, 611.0]
    assert sum(b["rays"] for b in report["bands"]) == side["n_rays"]
    assert "deviation_deg" not in report
    assert _read(png).shape == (plane["pixels"][1], plane["pixels"][0], 3)


def test_render_source_grid_png_and_spectral_exr(cli, rayfile, tmp_path):
    import OpenEXR

    png, exr = tmp_path / "a.png", tmp_path / "a.exr"
    r = cli(
        "render", rayfile, "--grid", "source", "-o", png, "--exr", exr, "--exposure", "3", "--json"
    )
    assert r.code == 0, r.err
    report = json.loads(r.out)
    assert report["exposure_ev"] == 3.0 and report["exr"] == str(exr)
    assert report["image_plane"]["pixels"] == [15, 10]
    assert _read(png).shape == (10, 15, 3)
    channels = OpenEXR.File(str(exr), separate_channels=True).channels()
    assert {"S0.464,000000nm", "S0.549,000000nm", "S0.611,000000nm", "R", "G", "B"} <= set(channels)
    band = channels["S0.549,000000nm"].pixels
    assert band.shape == (10, 15) and np.all(band > 0)


def test_render_text_output_and_default_png(cli, rayfile):
    r = cli("render", rayfile, "--focal-length", "80", "--glass", "N-BK7")
    assert r.code == 0, r.err
    assert "traced" in r.out and "wrote" in r.out
    default = rayfile.with_name("rays-ideal.png")
    assert default.is_file()
    default.unlink()
    r = cli("render", rayfile, "-q", "-o", rayfile.with_name("q.png"))
    assert r.code == 0 and r.out == ""


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--grid", "fine"], 2, "--grid: expected source or auto, got 'fine'"),
        (["--system", "mirror"], 2, "--system: expected one of ideal, singlet, prism, triplet"),
        (["--system", "singlet", "--glass", "F2"], 2, "--glass: applies to --system ideal only"),
        (["--focal-length", "-3"], 2, "--focal-length: expected a positive number"),
        (["--glass", "unobtainium"], 2, "--glass"),
        (
            ["--object-distance", "20"],
            2,
            "--object-distance: the object (20 mm away) is inside the focal length",
        ),
        (["--size", "0"], 2, "--size"),
        (
            ["-o", "/nonexistent-dir/x.png"],
            2,
            "--output: /nonexistent-dir/x.png: directory /nonexistent-dir does not exist",
        ),
    ],
)
def test_render_bad_options(cli, rayfile, args, code, message):
    r = cli("render", rayfile, *args)
    assert r.code == code, (r.out, r.err)
    assert r.err.startswith("specsource: error: ") and message in r.err, r.err
    assert len(r.err.strip().splitlines()) == 1


def test_render_bad_files(cli, rayfile, tmp_path):
    r = cli("render", tmp_path / "missing.npy")
    assert r.code == 1 and "missing.npy: no such file" in r.err
    bare = tmp_path / "bare.npy"
    bare.write_bytes(rayfile.read_bytes())  # no sidecar
    assert not sidecar_path(bare).exists()
    r = cli("render", bare, "--grid", "source")
    assert r.code == 2 and "--grid: source needs the ray file's JSON sidecar" in r.err
    r = cli(
        "render", bare, "-o", tmp_path / "bare.png", "--json"
    )  # auto grid, lens at the first ray
    assert r.code == 0, r.err
    assert json.loads(r.out)["geometry"]["object_distance_mm"] is None


def test_render_without_optiland_names_the_extra(cli, rayfile, monkeypatch):
    monkeypatch.setitem(sys.modules, "optiland", None)
    r = cli("render", rayfile, "--system", "singlet")
    assert r.code == 1
    assert "pip install 'specsource[verify]'" in r.err


@pytest.mark.skipif(not HAS_OPTILAND, reason="optiland (the verify extra) is not installed")
def test_render_prism_reports_deviation_per_band(cli, rayfile, tmp_path):
    r = cli("render", rayfile, "--system", "prism", "-o", tmp_path / "p.png", "--json")
    assert r.code == 0, r.err
    report = json.loads(r.out)
    dev = report["deviation_deg"]
    assert list(dev) == ["464", "549", "611"]
    assert dev["464"] > dev["549"] > dev["611"] > 45
    assert all("deviation_deg" in b for b in report["bands"])
    assert report["flux_out"] < report["flux_in"]  # bulk absorption in the F2 glass
    assert report["flux_lost"]["absorbed"] > 0
    r = cli("render", rayfile, "--system", "triplet", "--focal-length", "20")
    assert r.code == 2 and "--focal-length: applies to --system ideal, singlet or prism" in r.err


def test_study_dispersion_command(cli, rayfile, tmp_path):
    r = cli(
        "study",
        "dispersion",
        rayfile,
        "--systems",
        "ideal-chromatic",
        "-o",
        tmp_path / "study",
        "--label",
        "rgb3",
        "--json",
    )
    assert r.code == 0, r.err
    report = json.loads(r.out)
    assert report["sources"]["rgb3"]["ideal-chromatic"]["focal_shift_range_mm"] > 0
    assert (tmp_path / "study" / "rgb3-ideal-chromatic.png").is_file()
    r = cli("study", "dispersion", rayfile, "--systems", "mirror")
    assert r.code == 2 and "--systems" in r.err
    r = cli("render", "--help")
    assert r.code == 0 and "--system" in r.out and "--exr" in r.out


@pytest.mark.slow  # several seconds: a full study
def test_study_spectral_slit_command(cli, rayfile, tmp_path):
    out = tmp_path / "study"
    r = cli(
        "study", "dispersion", "--spectral-slit", "-o", out, "--systems", "ideal-chromatic",
        "--filter", "bandpass:589:5", "--rays-per-pixel", "40", "--json",
    )  # fmt: skip
    assert r.code == 0, r.err
    report = json.loads(r.out)
    assert report["methods"] == ["jakob2019"] and set(report["scenes"]) == {"line", "notch"}
    for scene in ("line", "notch"):
        summary = report["scenes"][scene]["summary"]
        assert list(summary) == [
            f"{scene}-jakob2019",
            f"{scene}-measured-seed2",
            f"{scene}-measured",
        ]
        assert summary[f"{scene}-measured"]["delta_E2000_mean"] == 0.0
        assert summary[f"{scene}-measured"]["misplaced_flux"] == {"ideal-chromatic": 0.0}
        assert (out / f"{scene}.exr").is_file() and (out / f"{scene}-measured.npy").is_file()
        assert (out / f"{scene}-jakob2019-ideal-chromatic.png").is_file()
    # refused before anything is written
    for args, what in (
        (["--spectral-slit", "--slit"], "--spectral-slit"),
        (["--spectral-slit", rayfile], "--spectral-slit"),
        (["--spectral-slit", "--label", "a"], "--spectral-slit"),
        (["--spectral-slit", "--method", "otsu2018"], "--method"),
        (["--method", "jakob2019", "--slit"], "--method"),
    ):
        fresh = tmp_path / "refused"
        r = cli("study", "dispersion", *args, "-o", fresh, "--systems", "ideal-chromatic")
        assert r.code == 2 and what in r.err, (args, r.err)
        assert not fresh.exists()
