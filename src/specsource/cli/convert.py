"""``specsource convert IMAGE -o OUT``: image → ray source file."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from specsource.cli._options import add_job_options, job_options, typer_option

if TYPE_CHECKING:
    from specsource.job import ConvertPlan, ConvertResult

__all__ = ["convert_command", "run_convert"]


@add_job_options(after="config")
def convert_command(
    image: Annotated[
        Path,
        typer.Argument(
            help="Image (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR...) or video (MOV, MP4, MKV...) file."
        ),
    ],
    *,
    output: Annotated[Path, typer_option("output")],
    config: Annotated[Path | None, typer_option("config")] = None,
    dry_run: Annotated[bool, typer_option("dry-run")] = False,
    frame: Annotated[int, typer_option("frame")] = 0,
    time_s: Annotated[float | None, typer_option("time")] = None,
    frames: Annotated[str | None, typer_option("frames")] = None,
    json_output: Annotated[bool, typer_option("json")] = False,
    quiet: Annotated[bool, typer_option("quiet")] = False,
    **options: Any,
) -> None:
    """Convert an image into a ray source file aimed at the target aperture."""
    given = job_options(options)
    if frames is not None:
        run_frames(
            image, output, given, frames, config_path=config, json_output=json_output, quiet=quiet, dry_run=dry_run
        )
        return
    run_convert(
        image,
        output,
        given,
        config_path=config,
        frame=frame,
        time_s=time_s,
        json_output=json_output,
        quiet=quiet,
        dry_run=dry_run,
    )


def run_frames(
    image: Path,
    output: Path,
    options: Mapping[str, object],
    spec: str,
    *,
    config_path: Path | None,
    json_output: bool,
    quiet: bool,
    dry_run: bool = False,
) -> list[ConvertResult]:
    """Convert a range of frames of a video or animation, one ray file per frame."""
    from specsource.cli._common import print_json
    from specsource.imaging.frames import count_frames, frame_output_path, parse_frame_range

    total = count_frames(image)
    indices = parse_frame_range(spec, total)
    results = [
        run_convert(
            image,
            frame_output_path(output, f, total),
            options,
            config_path=config_path,
            frame=f,
            json_output=False,
            quiet=quiet or json_output,
            dry_run=dry_run,
        )
        for f in indices
    ]
    if json_output:
        print_json([_report(r) for r in results])
    return results


def run_convert(
    image: Path,
    output: Path,
    options: Mapping[str, object],
    *,
    config_path: Path | None = None,
    frame: int = 0,
    time_s: float | None = None,
    json_output: bool = False,
    quiet: bool = False,
    dry_run: bool = False,
) -> ConvertResult:
    """Merge TOML and command-line options, convert, and report (shared with ``demo``)."""
    from specsource.cli._common import print_json, progress_bar
    from specsource.config import build_config, load_toml
    from specsource.source import convert

    merged: dict[str, object] = {}
    if config_path is not None:
        merged.update(load_toml(config_path))
    merged.update({k: v for k, v in options.items() if v is not None})
    cfg = build_config(merged)

    n_plan_notes = [0]

    def on_plan(plan: ConvertPlan) -> None:
        n_plan_notes[0] = len(plan.notes)
        if quiet or json_output:
            return
        for note in plan.notes:
            print(f"note: {note}", file=sys.stderr)
        counts = ", ".join(f"{wl:g} nm: {n}" for wl, n in plan.rays_per_wavelength.items())
        print(
            f"{'would generate' if dry_run else 'generating'} {plan.n_rays} rays"
            f"{f' ({counts})' if counts else ''}; about {plan.estimated_bytes / 1e6:.1f} MB, "
            f"about {plan.estimated_seconds():.0f} s",
            file=sys.stderr,
        )

    with progress_bar("generating and writing rays", enabled=not quiet) as progress:
        result = convert(
            image, output, cfg, frame=frame, time_s=time_s, dry_run=dry_run, on_plan=on_plan, progress=progress
        )
    if json_output:
        print_json(_report(result))
    elif not quiet and result.written:
        for note in result.notes[n_plan_notes[0] :]:
            print(f"note: {note}", file=sys.stderr)
        unit = "lm" if cfg.units == "photometric" else "W"
        print(
            f"wrote {result.path} ({result.format}): {result.n_rays} rays, total flux {result.total_flux:.6g} {unit}, "
            f"seed {result.seed}, {result.seconds:.2f} s"
        )
    return result


def _report(r: ConvertResult) -> dict[str, object]:
    return {
        "path": str(r.path),
        "sidecar": None if r.sidecar is None else str(r.sidecar),
        "written": r.written,
        "notes": r.notes,
        "format": r.format,
        "frame": r.frame,
        "n_rays": r.n_rays,
        "total_flux": r.total_flux,
        "seed": r.seed,
        "rays_per_wavelength": {f"{k:g}": v for k, v in r.rays_per_wavelength.items()},
        "seconds": r.seconds,
    }
