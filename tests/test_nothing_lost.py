"""Nothing lost, nothing misleading (issue 13, item 5; docs/reliability.md).

No silently empty file (a black image, a budget too small, a target out of reach), the
``--nan`` policy in rgb3 mode, and the warnings for float32 positions that cannot resolve
the target and for non-square pixels.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import specsource
from specsource.errors import EmptyOutputError, ImageError, OptionError, SpecsourceWarning

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "colorchecker.png"
WIZARD = EXAMPLE.parent / "manual_example.toml"


def _png(path: Path, pixels: np.ndarray) -> Path:
    from PIL import Image as PILImage

    PILImage.fromarray(pixels).save(path)
    return path


def _exr(path: Path, pixels: np.ndarray) -> Path:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, "float"))
    out.write_image(np.ascontiguousarray(pixels, np.float32))
    out.close()
    return path


def _error(r) -> str:
    assert "Traceback" not in r.err
    [line] = [x for x in r.err.splitlines() if x.startswith("specsource: error: ")]
    assert len(line) <= 300, line
    return line


def _only_input(folder: Path, *keep: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


@pytest.mark.parametrize("mode", ["spectral", "rgb3"])
def test_black_image_is_an_error_naming_it(cli, tmp_path, mode):
    black = _png(tmp_path / "black.png", np.zeros((8, 12, 3), np.uint8))
    r = cli("convert", black, "-o", tmp_path / "o.sdf", "--mode", mode, "--seed", "1")
    assert r.code == 1
    line = _error(r)
    assert f"{black}: no lit pixel: all 96 pixels are black or fully transparent" in line
    assert "--allow-empty" in line
    assert _only_input(tmp_path, "black.png") == []  # no file, no sidecar, no .tmp


def test_transparent_crop_says_crop(tmp_path):
    px = np.zeros((8, 12, 3), np.uint8)
    px[:, 6:] = 200
    with pytest.raises(EmptyOutputError, match=r"all 24 pixels of the crop are black") as info:
        specsource.plan(_png(tmp_path / "half.png", px), crop=(0, 0, 6, 4), seed=1)
    assert info.value.cause == "black"


def test_allow_empty_writes_the_empty_file(cli, tmp_path):
    black = _png(tmp_path / "black.png", np.zeros((8, 12, 3), np.uint8))
    out = tmp_path / "o.tm25ray"
    r = cli("convert", black, "-o", out, "--allow-empty", "--seed", "1")
    assert r.code == 0, r.err
    assert len(specsource.read_rays(out)) == 0
    assert json.loads(out.with_name("o.tm25ray.json").read_text())["n_rays"] == 0
    job = specsource.plan(black, mode="rgb3", allow_empty=True, seed=1)
    assert job.n_rays == 0


def test_budget_too_small_names_the_option_and_the_least_value(cli, tmp_path):
    r = cli(
        "convert", EXAMPLE, "-o", tmp_path / "o.sdf", "--rays-per-pixel", "0.00001", "--seed", "1"
    )
    assert r.code == 1
    assert _error(r) == (
        "specsource: error: --rays-per-pixel: 1e-05 gives 0 rays for 15000 lit pixels; "
        "expected at least 6.67e-05 (1 ray), or pass --allow-empty to write it anyway"
    )
    assert _only_input(tmp_path) == []
    # the least value suggested does give a ray
    assert specsource.plan(EXAMPLE, rays_per_pixel=6.67e-05, seed=1).n_rays == 1


def test_rgb3_flux_options_giving_no_ray(tmp_path):
    with pytest.raises(
        EmptyOutputError, match=r"no channel of the 15000 lit pixels has a positive flux"
    ):
        specsource.plan(EXAMPLE, mode="rgb3", luminance_offset=-2.0, seed=1)


@pytest.mark.parametrize("mode", ["spectral", "rgb3"])
def test_target_out_of_reach_is_an_error(cli, tmp_path, mode):
    # a 1e15 mm scene: rgb3's flux per ray underflows float32 (the scene 1e30 mm of the issue
    # is refused as an option now: magnitudes above 1e15); a 1e-14 mm target: the spectral
    # flux per ray does; a 1e-200 mm one: the power through it is 0 W
    cases = {"rgb3": ["--scene-width", "1e15"], "spectral": ["--target-radius", "1e-14"]}
    r = cli(
        "convert", EXAMPLE, "-o", tmp_path / "o.txt", "--mode", mode, "--seed", "1", *cases[mode]
    )
    assert r.code == 1, r.err
    line = _error(r)
    assert line.startswith("specsource: error: no ray reaches the target: a ray would carry "), line
    assert ", below float32's smallest normal 1.18e-38 (scene " in line
    assert "make the scene smaller or nearer or the target larger (or pass --allow-empty)" in line
    assert _only_input(tmp_path) == []
    if mode == "spectral":
        tiny = "the 15000 lit pixels' power through it is 0 W (scene 3000 x 2000 mm, 10008 mm from"
        with (
            pytest.raises(EmptyOutputError, match=re.escape(tiny)),
            pytest.warns(SpecsourceWarning, match="make the target larger"),
        ):
            specsource.plan(EXAMPLE, target_radius=1e-200, seed=1)


def test_rays_dropped_by_float32_underflow_are_a_note(tmp_path):
    # a 1.5e14 mm scene: rgb3's rays from the edge carry less than float32's smallest
    # subnormal (the spectral generator keeps fluxes in float64 until the end, so only a
    # flux truly below 1.4e-45 W becomes 0)
    job = specsource.plan(EXAMPLE, mode="rgb3", scene_width=1.5e14, seed=1)
    result = job.write(tmp_path / "o.npy")
    dropped = job.n_rays - result.n_rays
    assert dropped > 0
    note = f"{dropped} of {job.n_rays} rays carried a flux too small for float32 (0 once written) and were dropped"
    assert f"{note}; {tmp_path / 'o.npy'} holds {result.n_rays} rays" in result.notes


def test_every_ray_dropped_is_an_error_and_leaves_nothing(tmp_path, monkeypatch):
    from specsource.formats import writer

    job = specsource.plan(EXAMPLE, rays=500, seed=1)
    real = writer.RayWriter._prepare

    def underflow(self, batch):
        return real(self, batch.take(np.zeros(len(batch), bool)))

    monkeypatch.setattr(writer.RayWriter, "_prepare", underflow)
    with pytest.raises(EmptyOutputError, match=r"o\.sdf: 500 of 500 rays .* leaving no ray"):
        job.write(tmp_path / "o.sdf")
    assert _only_input(tmp_path) == []


def test_rgb3_nan_policy(cli, tmp_path):
    px = np.full((4, 6, 3), 0.5, np.float32)
    px[1, 2, 0] = np.inf
    px[3, 0, 1] = np.nan
    image = _exr(tmp_path / "f.exr", px)
    r = cli("convert", image, "-o", tmp_path / "o.txt", "--mode", "rgb3", "--seed", "1")
    assert r.code == 1
    assert _error(r) == (
        f"specsource: error: {image}: 2 pixels hold NaN or Inf (first at row 1, column 2); "
        "pass --nan zero to set them to 0"
    )
    assert _only_input(tmp_path, "f.exr") == []
    r = cli(
        "convert", image, "-o", tmp_path / "o.txt", "--mode", "rgb3", "--seed", "1", "--nan", "zero"
    )
    assert r.code == 0, r.err
    assert "note: 2 pixels held NaN or Inf; set to 0 (--nan zero)" in r.err
    with pytest.warns(SpecsourceWarning, match="clipped to"):
        job = specsource.plan(image, mode="rgb3", nan="zero", seed=1)
    assert job.region.pixels[1, 2].tolist() == [0, 128, 128]  # +Inf became 0, not 255
    assert job.region.pixels[3, 0].tolist() == [128, 0, 128]
    with pytest.raises(OptionError, match="--nan: unknown policy 'skip'"):
        specsource.plan(image, mode="rgb3", nan="skip", seed=1)


def test_rgb3_float_warning_says_clipped_not_rescaled(tmp_path):
    px = np.full((2, 2, 3), 0.5, np.float32)
    px[0, 0] = (2.0, -1.0, 0.5)
    image = _exr(tmp_path / "f.exr", px)
    with pytest.warns(SpecsourceWarning) as record:
        specsource.plan(image, mode="rgb3", seed=1)
    [message] = [str(w.message) for w in record]
    assert message == (
        f"{image}: 32-bit float samples clipped to [0, 1] (2 of 12 outside it) and scaled to "
        "8-bit code values 0-255 for rgb3 mode"
    )


def test_float32_positions_that_cannot_resolve_the_target_warn(tmp_path):
    far = {"scene_origin": (1e9, 1e9, -10000), "target_center": (1e9, 1e9, 8), "rays": 2000}
    with pytest.warns(
        SpecsourceWarning, match=r"float32 positions cannot resolve the target"
    ) as rec:
        job = specsource.plan(EXAMPLE, seed=1, **far)
    assert "where float32 values are 64 mm apart" in str(rec[0].message)
    assert "at most 3 distinct values across it" in str(rec[0].message)
    assert "--scene-origin and --target-center together" in str(rec[0].message)
    x = np.concatenate([b.x_mm for b in job.rays()])
    assert np.unique(x).size <= 3  # what the warning is about
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        specsource.plan(EXAMPLE, seed=1, rays=100)  # the default geometry: no warning
        specsource.plan(
            EXAMPLE, seed=1, rays=100, scene_origin=(1e5, 0, -1e4), target_center=(1e5, 0, 8)
        )


def test_non_square_pixels_warn(cli, tmp_path):
    image = _png(tmp_path / "sq.png", np.full((64, 64, 3), 128, np.uint8))
    r = cli("convert", image, "-o", tmp_path / "o.txt", "--config", WIZARD, "--rays-per-pixel", "1")
    assert r.code == 0, r.err
    assert (
        "warning: non-square pixels: the scene is 3000 x 2000 mm but the image 64 x 64 pixels, "
        "so each pixel is 46.88 x 31.25 mm (aspect 1.5); give only --scene-width or "
        "--scene-height for square pixels"
    ) in r.err.splitlines()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        specsource.plan(
            EXAMPLE, mode="rgb3", scene_width=3000, scene_height=2000, seed=1
        )  # 150 x 100


def test_nan_applies_to_both_modes_in_the_option_table():
    from specsource.options import entries

    [nan] = entries("nan")
    assert nan.modes == ("spectral", "rgb3")
    [allow] = entries("allow-empty")
    assert (allow.group, allow.attr, allow.pytype) == ("top", "allow_empty", bool)


def test_image_errors_stay_image_errors(tmp_path):
    px = np.full((2, 2, 3), np.nan, np.float32)
    with pytest.raises(ImageError):
        specsource.plan(_exr(tmp_path / "n.exr", px), mode="rgb3", seed=1)
