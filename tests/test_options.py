"""The option table: the CLI, the shared typer aliases and docs/options.md are made from it."""

from __future__ import annotations

import inspect
import re
import typing
from pathlib import Path

import pytest

from specsource.options import (
    COMMAND_OPTIONS,
    MODES,
    OPTION_NAMES,
    OPTIONS,
    PANELS,
    cli_help,
    entries,
    options_markdown,
    update_options_doc,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "options.md"


def test_docs_options_md_is_up_to_date_with_the_table():
    text = DOC.read_text(encoding="utf-8")
    assert update_options_doc(text) == text, (
        "docs/options.md is out of date with specsource.options.OPTIONS: "
        "run `python -m specsource.options docs/options.md`"
    )


def test_every_option_has_one_row_in_the_docs():
    text = DOC.read_text(encoding="utf-8")
    for opt in (*OPTIONS, *COMMAND_OPTIONS):
        assert opt.panel in PANELS, opt
        rows = [
            r
            for r in options_markdown(opt.panel).splitlines()
            if re.search(rf"`--{opt.name}[` ]", r.split(" | ")[0])
        ]
        assert len(rows) == 1 and rows[0] in text, opt.name


def test_doc_update_keeps_prose_and_needs_every_table():
    text = DOC.read_text(encoding="utf-8")
    stale = text.replace("| `--nan` |", "| `--old-nan` |")
    assert update_options_doc(stale) == text  # the generated part is rewritten...
    outside = re.sub(r"<!-- options: .*? -->.*?<!-- /options -->", "", text, flags=re.S)
    assert "## Exit codes" in outside and "Next to every ray file" in outside  # ...prose is not
    one_less = text.replace("<!-- options: Target -->", "<!-- table: Target -->")
    with pytest.raises(ValueError, match="Target"):
        update_options_doc(one_less)
    with pytest.raises(ValueError, match="unknown panel"):
        options_markdown("Nowhere")


def test_table_entries_are_complete():
    for opt in (*OPTIONS, *COMMAND_OPTIONS):
        assert opt.help and not re.search(r"[^.]\.$", opt.help), opt.name  # no full stop
        assert opt.pytype in (str, int, float, bool, Path), opt.name
        assert set(opt.modes) <= set(MODES), opt.name
    names = [opt.name for opt in OPTIONS]
    assert [n for n in set(names) if names.count(n) > 1] == ["rays-per-pixel"]
    assert set(OPTION_NAMES).isdisjoint(opt.name for opt in COMMAND_OPTIONS)
    assert [opt.modes for opt in entries("rays-per-pixel")] == [("spectral",), ("rgb3",)]


def _shown(value: object) -> str:
    if isinstance(value, tuple):
        return ",".join(_shown(v) for v in value)
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def test_shown_defaults_are_the_library_defaults():
    """A default written as a value (not as prose) is what an empty config holds."""
    from specsource.config import build_config

    configs = {mode: build_config({"mode": mode}) for mode in MODES}
    checked, none = 0, set()
    for opt in OPTIONS:
        if not re.fullmatch(r"[\w.,-]+", opt.default):
            continue
        cfg = configs[opt.modes[0]]
        value = getattr(cfg if opt.group == "top" else getattr(cfg, opt.group), opt.attr)
        if value is None:  # filled in later by the stage
            none.add(opt.name)
            continue
        assert _shown(value) == opt.default, opt.name
        checked += 1
    assert checked >= 25
    assert none == {"rays-per-pixel", "illuminant", "colourspace"}  # 10, D65, detected
    assert configs["spectral"].budget.mean_rays_per_pixel == 10


def _convert_parameters() -> dict[str, inspect.Parameter]:
    from specsource.cli.convert import convert_command

    return dict(inspect.signature(convert_command).parameters)


def test_convert_has_one_parameter_per_option_from_the_table():
    params = _convert_parameters()
    job = {name.replace("-", "_") for name in OPTION_NAMES}
    command = {opt.attr for opt in COMMAND_OPTIONS}
    assert set(params) == {"image"} | job | command
    for name in OPTION_NAMES:
        p = params[name.replace("-", "_")]
        assert p.default is None
        base, info = typing.get_args(p.annotation)
        assert base == entries(name)[0].pytype | None
        assert info.default == f"--{name}" and info.help == cli_help(name)  # Annotated: decls


def test_convert_help_lists_every_option_with_its_help(cli):
    r = cli("convert", "--help")
    assert r.code == 0
    flat = "".join(r.out.split())
    for opt in (*OPTIONS, *COMMAND_OPTIONS):
        assert f"--{opt.name}" in r.out, opt.name
        assert "".join(cli_help(opt.name).split()) in flat, opt.name
    assert "tm25|lighttools" in flat and "video" in r.out


def test_convert_passes_given_options_by_table_name(cli, monkeypatch, tmp_path):
    import specsource.cli.convert as convert

    seen = {}

    def fake_run_convert(image, output, options, **kwargs):
        seen.update(options=dict(options), **kwargs)

    monkeypatch.setattr(convert, "run_convert", fake_run_convert)
    r = cli(
        "convert", tmp_path / "a.png", "-o", tmp_path / "a.sdf", "--scene-width", "2",
        "--continuous", "--wavelength-range", "400,700", "--seed", "3", "--frame", "2", "-q",
    )  # fmt: skip
    assert r.code == 0, r.err
    assert seen["options"] == {
        "scene-width": 2.0, "continuous": True, "wavelength-range": "400,700", "seed": 3,
    }  # fmt: skip
    flags = (seen["frame"], seen["quiet"], seen["dry_run"], seen["config_path"])
    assert flags == (2, True, False, None)


@pytest.mark.parametrize(
    ("alias", "name", "pytype"),
    [
        ("ColourspaceOption", "colourspace", str),
        ("WorkingSpaceOption", "working-space", str),
        ("NanOption", "nan", str),
        ("GamutOption", "gamut", str),
        ("WhiteLuminanceOption", "white-luminance", float),
        ("ExposureOption", "exposure", float),
        ("LayerOption", "layer", str),
        ("RefineOption", "refine", int),
        ("InterpretationOption", "interpretation", str),
        ("IlluminantOption", "illuminant", str),
        ("WavelengthRangeOption", "wavelength-range", str),
        ("TimeOption", "time", float),
    ],
)
def test_shared_aliases_come_from_the_table(alias, name, pytype):
    import specsource.cli._options as shared

    base, info = typing.get_args(getattr(shared, alias))
    (opt,) = entries(name)
    assert base == pytype | None and opt.pytype is pytype
    assert (info.default, *info.param_decls) == (f"--{name}",) and info.help == cli_help(name)
    assert info.metavar == opt.metavar and info.rich_help_panel == opt.panel
    assert shared.SPECTRUM_PANEL == entries("refine")[0].panel
    assert shared.COLOUR_PANEL == entries("nan")[0].panel
