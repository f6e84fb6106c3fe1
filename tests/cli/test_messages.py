"""Messages that must not mislead: the band-mode note, render's deviation lines, progress counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from specsource.examples import examples_dir


def _png(path: Path) -> Path:
    import OpenImageIO as oiio

    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, (12, 16, 3)).astype(np.uint8)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(16, 12, 3, "uint8"))
    out.write_image(pixels)
    out.close()
    return path


def _note(err: str) -> str:
    return next((line for line in err.splitlines() if "not colour-exact" in line), "")


def test_band_note_names_min_rays_per_pixel_and_fewer_bands_only_with_many(cli, tmp_path):
    png = _png(tmp_path / "scene.png")
    r = cli(
        "convert",
        png,
        "-o",
        tmp_path / "a.npy",
        "--bands",
        "31",
        "--rays-per-pixel",
        "4",
        "--seed",
        "1",
    )
    assert r.code == 0, r.err
    note = _note(r.err)
    assert "too few rays for the 31 bands" in note
    assert "--min-rays-per-pixel" in note and "fewer --bands" in note

    r = cli(
        "convert",
        png,
        "-o",
        tmp_path / "b.npy",
        "--bands",
        "1",
        "--rays-per-pixel",
        "4",
        "--seed",
        "1",
    )
    assert r.code == 0, r.err
    note = _note(r.err)
    assert "one band cannot carry a colour" in note
    assert "fewer --bands" not in note and "too few rays" not in note

    r = cli(
        "convert",
        png,
        "-o",
        tmp_path / "c.npy",
        "--bands",
        "3",
        "--rays-per-pixel",
        "4",
        "--seed",
        "1",
    )
    note = _note(r.err)
    assert "more --bands" in note and "fewer --bands" not in note


def test_min_rays_per_pixel_makes_the_colorchecker_colour_exact_in_31_bands(cli, tmp_path):
    """What the demo's step 3 and the README's 31-band command rely on."""
    image = examples_dir() / "colorchecker.png"
    # The bottom row (the greys down to black), allocated by power alone at 150 rays per pixel:
    common = ("--bands", "31", "--rays-per-pixel", "150", "--seed", "2026", "--crop", "0,75,150,25")
    r = cli("convert", image, "-o", tmp_path / "a.npy", *common)
    assert "not colour-exact" in r.err  # the darkest patches get too few rays by power alone
    r = cli("convert", image, "-o", tmp_path / "b.npy", *common, "--min-rays-per-pixel", "31")
    assert r.code == 0, r.err
    assert "not colour-exact" not in r.err


@pytest.mark.parametrize("n_rays", [7_025_250])
def test_write_progress_counts_rays_not_work_units(n_rays):
    from specsource.cli._common import StageProgress

    updates: list[dict[str, object]] = []

    class Bar:
        def add_task(self, description, total, count):
            return 0

        def update(self, task, **fields):
            updates.append(fields)

        def stop_task(self, task):
            pass

    progress = StageProgress(Bar())
    progress.start("write", 2 * n_rays)
    progress("write", n_rays, 2 * n_rays)
    progress("write", 2 * n_rays, 2 * n_rays)
    assert updates[0]["count"] == "3,512,625/7,025,250 rays"
    assert updates[-1]["count"] == "7,025,250/7,025,250 rays"


def test_render_summarises_many_deviation_lines():
    from specsource.cli.render import deviation_lines

    three = {"464": 49.78, "549": 48.56, "611": 48.02}
    assert deviation_lines(three) == [f"deviation   {k} nm: {v:.4f} deg" for k, v in three.items()]
    eighty = {f"{380 + 5 * k + 2.5:g}": 51.0 - 0.04 * k for k in range(80)}
    lines = deviation_lines(eighty)
    assert len(lines) == 5
    assert lines[0] == "deviation   382.5 nm: 51.0000 deg"
    assert lines[-1] == "deviation   777.5 nm: 47.8400 deg"
    assert "76 more bands, 47.8400 to 51.0000 deg" in lines[2]


def test_render_help_lists_every_readable_format(cli):
    r = cli("render", "--help")
    assert r.code == 0
    for suffix in (".txt", ".sdf", ".dat", ".tm25ray", ".ray", ".npy"):
        assert suffix in r.out


def test_study_without_optiland_refuses_before_writing(cli, tmp_path, monkeypatch):
    import specsource.preview.systems as systems

    monkeypatch.setattr(systems, "optiland_available", lambda: False)
    out = tmp_path / "study"
    r = cli("study", "dispersion", "--slit", "-o", out)
    assert r.code == 1
    lines = [line for line in r.err.splitlines() if line.strip()]
    assert len(lines) == 1 and "pip install 'specsource[verify]'" in lines[0]
    assert not out.exists()
    r = cli(
        "study",
        "dispersion",
        "--slit",
        "-o",
        out,
        "--systems",
        "ideal-chromatic",
        "--filter",
        "bogus",
    )
    assert r.code == 2 and "--filter" in r.err
    assert not out.exists()


@pytest.mark.slow  # several seconds: a full study
def test_study_pictures_of_one_system_share_one_scale(tmp_path):
    from specsource.preview.studies import dispersion_study, slit_sources

    made = slit_sources(tmp_path, rays_per_pixel=20, variants=("rgb3", "continuous"))
    report = dispersion_study(
        list(made.values()), tmp_path, labels=list(made), systems=("ideal-chromatic",)
    )
    grid = report["grids"]["ideal-chromatic"]
    assert grid["grid"] == "shared"
    import OpenImageIO as oiio

    shapes = set()
    for name in made:
        png = report["sources"][name]["ideal-chromatic"]["png"]
        spec = oiio.ImageInput.open(png).spec()
        shapes.add((spec.width, spec.height))
    assert shapes == {tuple(grid["pixels"])}
