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
    r = cli("convert", png, "-o", tmp_path / "a.npy", "--bands", "31", "--rays-per-pixel", "4", "--seed", "1")
    assert r.code == 0, r.err
    note = _note(r.err)
    assert "too few rays for the 31 bands" in note
    assert "--min-rays-per-pixel" in note and "fewer --bands" in note

    r = cli("convert", png, "-o", tmp_path / "b.npy", "--bands", "1", "--rays-per-pixel", "4", "--seed", "1")
    assert r.code == 0, r.err
    note = _note(r.err)
    assert "one band cannot carry a colour" in note
    assert "fewer --bands" not in note and "too few rays" not in note

    r = cli("convert", png, "-o", tmp_path / "c.npy", "--bands", "3", "--rays-per-pixel", "4", "--seed", "1")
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
