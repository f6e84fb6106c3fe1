"""``specsource bench``: measure what each setting costs and what it gets, on this machine.

A thin layer over :func:`specsource.bench.runner.run_bench` (see ``docs/settings.md``).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["bench_command", "register"]

_GRID = "Grid"
_OUT = "Output"


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` atomically (a temporary name, then a rename)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def bench_command(
    quick: Annotated[
        bool,
        typer.Option(
            "--quick",
            help="A small sub-grid on a 24 x 20 pixel scene (under two minutes on 2 cores).",
        ),
    ] = False,
    json_output: Annotated[
        bool,
        typer.Option(
            "--json",
            help="Print the report as one JSON object (rows, baselines, definitions).",
            rich_help_panel=_OUT,
        ),
    ] = False,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output",
            "-o",
            help="Write the markdown report here (default: print it).",
            rich_help_panel=_OUT,
        ),
    ] = None,
    png: Annotated[
        Path | None,
        typer.Option(
            "--png",
            help="Write the Pareto chart (time against error) as a PNG.",
            rich_help_panel=_OUT,
        ),
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(
            "--methods",
            help="Upsampling methods, comma-separated (default: all).",
            rich_help_panel=_GRID,
        ),
    ] = None,
    modes: Annotated[
        str | None,
        typer.Option(
            "--modes",
            help="rgb3, bandsN, continuous, comma-separated (default: rgb3,bands3,bands8,bands16,bands31,bands81,continuous).",
            rich_help_panel=_GRID,
        ),
    ] = None,
    samplers: Annotated[
        str | None,
        typer.Option(
            "--samplers", help="random, stratified (default: both).", rich_help_panel=_GRID
        ),
    ] = None,
    rays_per_pixel: Annotated[
        str | None,
        typer.Option(
            "--rays-per-pixel",
            help="Ray counts, comma-separated (default: 1,10,100).",
            rich_help_panel=_GRID,
        ),
    ] = None,
    patch_px: Annotated[
        int | None,
        typer.Option(
            "--patch-px",
            help="Side of a scene patch, pixels (default 25: a 150 x 125 scene; --quick 4).",
            rich_help_panel=_GRID,
        ),
    ] = None,
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            help="Ray file format of the conversions: sdf, npy, txt, ray.",
            rich_help_panel=_GRID,
        ),
    ] = "sdf",
    repeat: Annotated[
        int,
        typer.Option(
            "--repeat", help="Conversions per setting, fastest kept.", rich_help_panel=_GRID
        ),
    ] = 1,
    seed: Annotated[
        int, typer.Option("--seed", help="Seed of every conversion.", rich_help_panel=_GRID)
    ] = 1,
    dispersion: Annotated[
        bool,
        typer.Option(
            "--dispersion/--no-dispersion",
            help="Score every setting through the F2 prism (needs optiland).",
            rich_help_panel=_GRID,
        ),
    ] = True,
    baselines: Annotated[
        bool,
        typer.Option(
            "--baselines/--no-baselines",
            help="Measure colour-science's per-colour API and the manual's own job.",
            rich_help_panel=_GRID,
        ),
    ] = True,
    in_process: Annotated[
        bool,
        typer.Option(
            "--in-process",
            help="Run the settings in this process: faster for a few, but no per-setting peak memory.",
            rich_help_panel=_GRID,
        ),
    ] = False,
    work_dir: Annotated[
        Path | None,
        typer.Option(
            "--work-dir", help="Directory for the temporary ray files (default: the system's)."
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Measure the speed/accuracy trade of method, mode, sampler and rays per pixel."""
    from specsource.bench.chart import pareto_chart
    from specsource.bench.grid import QUICK, select_grid
    from specsource.bench.report import add_fronts, format_summary, markdown_report, to_json
    from specsource.bench.runner import run_bench
    from specsource.cli._common import progress_bar
    from specsource.errors import OptionError

    for option, path in (("--output", output), ("--png", png)):
        if path is not None and not path.parent.is_dir():
            raise OptionError(option, f"{path}: directory {path.parent} does not exist")
    settings = select_grid(
        quick=quick, methods=methods, modes=modes, samplers=samplers, rays_per_pixel=rays_per_pixel
    )
    with progress_bar("bench", enabled=not (quiet or json_output)) as bar:
        result = run_bench(
            settings,
            patch_px=patch_px if patch_px is not None else (QUICK["patch_px"] if quick else 25),
            suffix="." + fmt.lower().lstrip("."),
            seed=seed,
            repeat=repeat,
            dispersion=dispersion,
            baselines=baselines,
            quick=quick,
            isolate=not in_process,
            work_dir=work_dir,
            progress=None if bar is None else (lambda done, total, what: bar(done, total)),
        )
    add_fronts(result)
    chart = None
    if png is not None:
        pareto_chart(result["rows"], png, title=format_summary(result))
        chart = os.path.relpath(png, output.parent) if output is not None else str(png)
    report = markdown_report(result, chart=chart)
    if output is not None:
        _write_text(output, report)
    if json_output:
        sys.stdout.write(to_json(result) + "\n")
        return
    if output is None:
        sys.stdout.write(report)
        return
    print(format_summary(result))
    print(f"wrote {output}" + (f" and {png}" if png is not None else ""))


def register(app: typer.Typer) -> None:
    """Add ``bench`` to the application."""
    app.command("bench")(bench_command)
