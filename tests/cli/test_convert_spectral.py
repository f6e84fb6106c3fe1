"""``convert`` in spectral mode, end to end: files, units, plans, crops, HDR scale."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from specsource.formats import read_rays, read_sidecar


def write_image(path: Path, pixels: np.ndarray, dtype: str = "uint8") -> Path:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, dtype))
    out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


@pytest.fixture
def png(tmp_path) -> Path:
    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, (12, 16, 3)).astype(np.uint8)
    pixels[:3] = 0  # a black band: no rays
    return write_image(tmp_path / "scene.png", pixels)


def test_default_is_spectral_continuous_with_provenance(cli, png, tmp_path):
    out = tmp_path / "rays.npy"
    r = cli("convert", png, "-o", out, "--rays-per-pixel", "10", "--seed", "2", "--json")
    assert r.code == 0, r.err
    report = json.loads(r.out)
    lit = 9 * 16
    assert report["n_rays"] == 10 * lit
    rays = read_rays(out)
    assert len(rays) == report["n_rays"] and np.all(rays.row >= 3)
    assert len(np.unique(rays.wavelength_nm)) > 100
    assert rays.wavelength_nm.min() >= 380 and rays.wavelength_nm.max() <= 780
    side = read_sidecar(out)
    assert side["mode"] == "spectral" and side["spectral"]["continuous"] is True
    # OpenImageIO's PNG writer adds an sRGB chunk: the detection says which rule fired.
    assert side["colour"]["detection"]["rule"] == "srgb"
    assert side["colour"]["white_luminance_cd_m2"] == 100
    # The expected power through the target (planned) and the rays' total agree (Monte Carlo).
    assert side["total_flux"] == pytest.approx(side["spectral"]["expected_power_W"], rel=0.02)


def test_dry_run_reports_the_plan_and_writes_nothing(cli, png, tmp_path):
    out = tmp_path / "rays.sdf"
    r = cli("convert", png, "-o", out, "--rays", "5000", "--dry-run")
    assert r.code == 0, r.err
    assert "would generate 5000 rays; about 0.2 MB" in r.err
    assert list(tmp_path.iterdir()) == [png]


def test_bands_auto_says_what_it_chose(cli, png, tmp_path):
    out = tmp_path / "rays.tm25ray"
    r = cli("convert", png, "-o", out, "--bands", "auto", "--rays-per-pixel", "5", "--seed", "1")
    assert r.code == 0, r.err
    assert "note: --bands auto chose" in r.err
    side = read_sidecar(out)
    n = side["spectral"]["bands"]
    assert side["spectral"]["auto"]["bands"] == n
    rays = read_rays(out)
    assert len(np.unique(rays.wavelength_nm)) <= n
    # TM-25 with a wavelength per ray: spectral data identifier 2, nm.
    raw = out.read_bytes()
    assert int.from_bytes(raw[60:64], "little") == 2
    edges = np.asarray(side["spectral"]["band_edges_nm"])
    centres = np.float32(0.5 * (edges[1:] + edges[:-1]))
    assert set(np.unique(rays.wavelength_nm).tolist()) <= set(centres.tolist())


def test_photometric_output(cli, png, tmp_path):
    lm = tmp_path / "lm.npy"
    w = tmp_path / "w.npy"
    assert cli("convert", png, "-o", w, "--seed", "4", "-q").code == 0
    assert cli("convert", png, "-o", lm, "--seed", "4", "-q", "--units", "photometric").code == 0
    a, b = read_rays(w), read_rays(lm)
    np.testing.assert_array_equal(a.wavelength_nm, b.wavelength_nm)
    ratio = b.flux / a.flux  # 683 ȳ(λ) lm/W, at most 683 (at 555 nm)
    assert ratio.max() <= 683.0 and ratio.max() > 680
    assert read_sidecar(lm)["units"] == "photometric"
    # Zemax's spectral format is watts only: a clear refusal, nothing written.
    r = cli("convert", png, "-o", tmp_path / "lm.sdf", "--units", "photometric")
    assert r.code in (1, 2) and "photometric" in r.err and not (tmp_path / "lm.sdf").exists()


def test_crop_keeps_each_pixel_in_its_place(cli, png, tmp_path):
    full, part = tmp_path / "full.npy", tmp_path / "part.npy"
    assert cli("convert", png, "-o", full, "--seed", "1", "-q", "--rays-per-pixel", "50").code == 0
    assert (
        cli(
            "convert",
            png,
            "-o",
            part,
            "--seed",
            "1",
            "-q",
            "--rays-per-pixel",
            "50",
            "--crop",
            "4,5,6,3",
        ).code
        == 0
    )
    side = read_sidecar(part)
    assert side["options"]["scene-width"] == pytest.approx(3000 * 6 / 16)

    def origin(path):
        rays = read_rays(path)
        pos, d = rays.positions_mm().astype(float), rays.directions().astype(float)
        t = (pos[:, 2] + 10000) / d[:, 2]
        return pos - t[:, None] * d

    hits = origin(part)
    # Scene 3000 mm wide over 16 columns, h = (-1, 0, 0): columns 4..9 cover x in (1500-187.5*10, 1500-187.5*4].
    px = 3000 / 16
    assert hits[:, 0].max() <= 1500 - 4 * px + 1e-3 and hits[:, 0].min() >= 1500 - 10 * px - 1e-3
    assert hits[:, 1].max() <= 1125 - 5 * px + 1e-3 and hits[:, 1].min() >= 1125 - 8 * px - 1e-3
    r = cli("convert", png, "-o", tmp_path / "x.npy", "--crop", "10,10,10,10")
    assert r.code == 2 and "--crop: 10,10,10,10 reaches outside the 16 x 12 image" in r.err


def test_white_luminance_scales_the_flux(cli, png, tmp_path):
    a, b = tmp_path / "a.npy", tmp_path / "b.npy"
    assert cli("convert", png, "-o", a, "--seed", "9", "-q").code == 0
    assert cli("convert", png, "-o", b, "--seed", "9", "-q", "--white-luminance", "250").code == 0
    np.testing.assert_allclose(read_rays(b).flux, 2.5 * read_rays(a).flux, rtol=1e-5)


def test_hdr_exr_values_above_one_are_light_not_clipping(cli, tmp_path):
    pixels = np.zeros((4, 4, 3), np.float32)
    pixels[:2] = 1.0
    pixels[2:] = 8.0  # three stops brighter than white
    exr = write_image(tmp_path / "hdr.exr", pixels, "float")
    out = tmp_path / "hdr.npy"
    assert cli("convert", exr, "-o", out, "--seed", "1", "-q", "--rays-per-pixel", "200").code == 0
    rays = read_rays(out)
    top = rays.flux[rays.row < 2].sum()
    bottom = rays.flux[rays.row >= 2].sum()
    assert bottom / top == pytest.approx(8.0, rel=0.03)
    # Rays follow power: the bright half gets about eight times the rays.
    assert np.sum(rays.row >= 2) / np.sum(rays.row < 2) == pytest.approx(8.0, rel=0.03)


def test_band_mode_reports_pixels_with_too_few_rays_for_exact_colour(cli, png, tmp_path):
    few, many = tmp_path / "few.npy", tmp_path / "many.npy"
    r = cli("convert", png, "-o", few, "--bands", "31", "--rays-per-pixel", "4", "--seed", "1")
    assert r.code == 0, r.err
    assert "pixels had too few rays for the 31 bands" in r.err
    side = read_sidecar(few)["spectral"]
    inexact_few = side["inexact_pixels"]
    assert 0 < inexact_few <= 9 * 16
    assert (
        cli(
            "convert",
            png,
            "-o",
            many,
            "--bands",
            "8",
            "--rays-per-pixel",
            "200",
            "--seed",
            "1",
            "-q",
        ).code
        == 0
    )
    side = read_sidecar(many)["spectral"]
    # The random test image has colours so saturated that 8 bands cannot reach a few of them.
    assert side["inexact_pixels"] < inexact_few / 5
    assert side["max_relative_xyz_error"] < 1e-6  # every other pixel is exact


def test_downsample_averages_in_linear_light_and_keeps_the_scene(cli, tmp_path):
    # Columns alternate black and white: the 2 x 2 average is half the white's linear value,
    # which encodes to sRGB code 188, not 128.
    pixels = np.zeros((8, 8, 3), np.uint8)
    pixels[:, ::2] = 255
    png = write_image(tmp_path / "stripes.png", pixels)
    half = np.full((4, 4, 3), 188, np.uint8)
    ref = write_image(tmp_path / "grey.png", half)
    a, b = tmp_path / "a.npy", tmp_path / "b.npy"
    assert (
        cli(
            "convert", png, "-o", a, "--downsample", "2", "--rays", "20000", "--seed", "1", "-q"
        ).code
        == 0
    )
    assert cli("convert", ref, "-o", b, "--rays", "20000", "--seed", "1", "-q").code == 0
    sa, sb = read_sidecar(a), read_sidecar(b)
    assert sa["options"]["scene-width"] == sb["options"]["scene-width"] == 3000
    assert sa["spectral"]["lit_pixels"] == 16
    # Same scene, same linear light (188 is 0.5 in linear sRGB to 0.3 %): the same power.
    assert sa["spectral"]["expected_power_W"] == pytest.approx(
        sb["spectral"]["expected_power_W"], rel=0.01
    )
    assert np.unique(read_rays(a).col).tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("mode", [{"mode": "rgb3"}, {}])
def test_progress_covers_generation_and_writing(png, tmp_path, mode):
    from specsource import convert

    seen: list[tuple[int, int]] = []
    result = convert(png, tmp_path / "p.npy", rays_per_pixel=7, seed=1, chunk_rays=100,
                     progress=lambda done, total: seen.append((done, total)), **mode)  # fmt: skip
    done = [d for d, _ in seen]
    assert done == sorted(done) and len(seen) > 4
    assert {t for _, t in seen} == {2 * result.n_rays}
    assert seen[-1][0] == 2 * result.n_rays
    # The first half is reported while rays are still being generated.
    assert any(d < result.n_rays for d in done)
