"""Configuration: option names, TOML files, precedence and error messages."""

from __future__ import annotations

import pytest

from specsource.config import OPTION_NAMES, build_config, load_toml
from specsource.errors import OptionError


def test_defaults_are_the_manuals_wizard():
    cfg = build_config({"mode": "rgb3"})
    scene = cfg.scene.resolve(150, 100)
    assert (scene.width_mm, scene.height_mm) == (3000, 2000)
    assert scene.origin_mm == (0, 0, -10000)
    assert (cfg.target.shape, cfg.target.radius_mm, cfg.target.center_mm) == (
        "circle",
        50,
        (0, 0, 8),
    )
    assert cfg.rgb3.wavelengths_nm == (611, 549, 464)
    assert cfg.rgb3.weights == (1, 1, 1)
    assert (cfg.rgb3.luminance_scale, cfg.rgb3.luminance_gamma, cfg.rgb3.luminance_offset) == (
        1,
        1,
        0,
    )


def test_one_scene_side_gives_square_pixels():
    assert build_config({"scene-height": 500}).scene.resolve(300, 100).width_mm == 1500
    assert build_config({"scene-width": 600}).scene.resolve(300, 100).height_mm == 200
    both = build_config({"scene-width": 600, "scene-height": 600}).scene.resolve(300, 100)
    assert (both.width_mm, both.height_mm) == (600, 600)


def test_triples_from_text_or_lists():
    a = build_config({"mode": "rgb3", "scene-origin": "1,2,3", "wavelengths-nm": "650, 550, 450"})
    b = build_config({"mode": "rgb3", "scene-origin": [1, 2, 3], "wavelengths-nm": [650, 550, 450]})
    assert a.scene.origin_mm == b.scene.origin_mm == (1, 2, 3)
    assert a.rgb3.wavelengths_nm == (650, 550, 450)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rays-per-pixel": 0}, "--rays-per-pixel: expected a positive number, got 0"),
        ({"rays-per-pixel": 2.5}, "--rays-per-pixel: expected a whole number, got 2.5"),
        (
            {"wavelengths-nm": "611,549"},
            "--wavelengths-nm: expected three comma-separated numbers, got '611,549'",
        ),
        (
            {"wavelengths-nm": "0.611,0.549,0.464"},
            "--wavelengths-nm: expected wavelengths in nm between 100 and 20000",
        ),
        ({"weights": "1,-1,1"}, "--weights: expected non-negative weights, got (1.0, -1.0, 1.0)"),
        ({"mode": "cmyk"}, "--mode: expected one of spectral, rgb3, got 'cmyk'"),
        ({"seed": -1}, "--seed: expected a non-negative whole number, got -1"),
        ({"scene-width": "wide"}, "--scene-width: expected a positive number, got 'wide'"),
        ({"luminance-gamma": 0}, "--luminance-gamma: expected a positive number, got 0"),
        ({"colour": "red"}, "--colour: unknown option; expected one of: "),
        (
            {"target": "rectangle", "target-radius": 5},
            "--target-radius: applies to --target circle only",
        ),
    ],
)
def test_bad_options_name_the_option(options, message):
    with pytest.raises(OptionError) as err:
        build_config({"mode": "rgb3", **options})
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_toml_keys_mirror_option_names(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text(
        'mode = "rgb3"\nscene-width = 1200.0\nscene-origin = [0, 0, -5000]\nrays-per-pixel = 7\ntarget = "rectangle"\n'
        "target-width = 30\ntarget-height = 20\n"
    )
    cfg = build_config(load_toml(p))
    assert cfg.scene.width_mm == 1200 and cfg.scene.origin_mm == (0, 0, -5000)
    assert cfg.rgb3.rays_per_pixel == 7
    assert (cfg.target.shape, cfg.target.width_mm, cfg.target.height_mm) == ("rectangle", 30, 20)
    assert set(load_toml(p)) <= set(OPTION_NAMES)


def test_bad_toml_files(tmp_path):
    with pytest.raises(OptionError, match=r"^--config: .*missing\.toml: cannot read"):
        load_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("scene-width = = 3\n")
    with pytest.raises(OptionError, match=r"^--config: .*bad\.toml: not valid TOML"):
        load_toml(bad)


def test_to_dict_round_trips_through_build_config():
    for options in (
        {"mode": "rgb3", "scene-width": 100, "target-radius": 4, "seed": 9, "rays-per-pixel": 3},
        {
            "scene-width": 100,
            "seed": 9,
            "rays": 500,
            "bands": "auto",
            "tolerance": 0.02,
            "units": "photometric",
        },
        {"bands": 31, "method": "mallett2019", "crop": "1,2,3,4", "sampler": "random"},
    ):
        cfg = build_config(options)
        again = build_config({k: v for k, v in cfg.to_dict().items() if v is not None})
        assert again == cfg


def test_spectral_defaults():
    cfg = build_config({})
    assert cfg.mode == "spectral"
    assert cfg.wavelengths.bands is None and cfg.budget.mean_rays_per_pixel == 10
    assert (cfg.upsampling.method, cfg.upsampling.interpretation, cfg.sampling.sampler) == (
        "jakob2019",
        "emission",
        "stratified",
    )
    assert cfg.wavelengths.range_nm == (380, 780)
    assert (cfg.colour.working_space, cfg.colour.nan, cfg.colour.gamut) == ("sRGB", "error", "clip")
    assert (cfg.image.layer, cfg.image.crop, cfg.image.downsample) == (None, None, 1)


def test_each_stage_gets_only_its_own_options():
    """The config is one group per stage; each group holds exactly the options of that stage."""
    import dataclasses

    from specsource.config import OPTIONS

    cfg = build_config({})
    for opt in OPTIONS:
        if opt.group in ("top", "scene", "target") or opt.name == "continuous":
            continue
        group = getattr(cfg, opt.group)
        assert opt.attr in {f.name for f in dataclasses.fields(group)}, opt
    fields = {
        g: {f.name for f in dataclasses.fields(getattr(cfg, g))}
        for g in ("image", "colour", "upsampling", "budget", "wavelengths", "sampling")
    }
    assert fields["colour"] == {
        "colourspace",
        "working_space",
        "nan",
        "gamut",
        "white_luminance",
        "exposure",
    }
    assert fields["upsampling"] == {"method", "refine", "interpretation", "illuminant"}
    assert fields["budget"] == {"rays_per_pixel", "rays", "min_rays_per_pixel"}
    assert fields["wavelengths"] == {"bands", "tolerance", "range_nm"}
    assert fields["sampling"] == {"sampler"}
    assert fields["image"] == {"layer", "crop", "downsample", "spectral_units", "ignore_spectra"}
    assert build_config({"rays": 1000}).budget.mean_rays_per_pixel is None


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"weights": "1,1,1"},
            "--weights: applies to --mode rgb3 only (this job is --mode spectral)",
        ),
        (
            {"mode": "rgb3", "bands": 8},
            "--bands: applies to --mode spectral only (this job is --mode rgb3)",
        ),
        (
            {"bands": 8, "continuous": True},
            "--continuous: give --bands N, --bands auto or --continuous, not two",
        ),
        ({"bands": 8, "tolerance": 0.1}, "--tolerance: applies to --bands auto only"),
        ({"bands": 0}, "--bands: expected a positive number, got 0"),
        ({"rays": 10, "rays-per-pixel": 3}, "--rays: give --rays or --rays-per-pixel, not both"),
        (
            {"wavelength-range": "300,900"},
            "--wavelength-range: expected MIN < MAX within 360-830 nm, got 300,900",
        ),
        (
            {"wavelength-range": "500"},
            "--wavelength-range: expected two comma-separated numbers MIN,MAX",
        ),
        ({"sampler": "sobol"}, "--sampler: expected one of stratified, random, got 'sobol'"),
        ({"illuminant": "A"}, "--illuminant: applies to --interpretation reflectance only"),
        ({"units": "lux"}, "--units: expected one of radiometric, photometric, got 'lux'"),
        (
            {"mode": "rgb3", "units": "photometric"},
            "--units: rgb3 mode writes radiometric units only",
        ),
        ({"crop": "0,0,10"}, "--crop: expected X,Y,W,H in pixels"),
        ({"crop": "0,0,10,0"}, "--crop: expected X,Y >= 0 and W,H > 0"),
    ],
)
def test_bad_spectral_options(options, message):
    with pytest.raises(OptionError) as err:
        build_config(options)
    assert str(err.value).startswith(message)
