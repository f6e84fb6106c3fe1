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

__all__ = ["convert_command", "run_convert", "run_scaled"]


@add_job_options(after="config")
def convert_command(
    image: Annotated[
        Path,
        typer.Argument(
            help="Image (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR...) or video (MOV, MP4, MKV...) file, "
            "or an image sequence: a printf pattern (render.%04d.exr) or a quoted glob ('frames/*.exr')."
        ),
    ],
    *,
    output: Annotated[Path, typer_option("output")],
    config: Annotated[Path | None, typer_option("config")] = None,
    dry_run: Annotated[bool, typer_option("dry-run")] = False,
    frame: Annotated[int, typer_option("frame")] = 0,
    time_s: Annotated[float | None, typer_option("time")] = None,
    frames: Annotated[str | None, typer_option("frames")] = None,
    scheduler: Annotated[str | None, typer_option("scheduler")] = None,
    task_rays: Annotated[int | None, typer_option("task-rays")] = None,
    keep_going: Annotated[bool, typer_option("keep-going")] = False,
    json_output: Annotated[bool, typer_option("json")] = False,
    quiet: Annotated[bool, typer_option("quiet")] = False,
    **options: Any,
) -> None:
    """Convert an image into a ray source file aimed at the target aperture."""
    from specsource.imaging.frames import is_sequence

    given = job_options(options)
    if (
        is_sequence(image)
        or scheduler not in (None, "threads")
        or task_rays is not None
        or keep_going
    ):
        code = run_scaled(
            image, output, given, frames,
            config_path=config, scheduler=scheduler or "threads", task_rays=task_rays,
            keep_going=keep_going, json_output=json_output, quiet=quiet, dry_run=dry_run,
        )  # fmt: skip
        if code:
            raise typer.Exit(code)
        return
    if frames is not None:
        run_frames(
            image,
            output,
            given,
            frames,
            config_path=config,
            json_output=json_output,
            quiet=quiet,
            dry_run=dry_run,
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


def run_scaled(
    image: Path,
    output: Path,
    options: Mapping[str, object],
    frames: str | None,
    *,
    config_path: Path | None,
    scheduler: str,
    task_rays: int | None,
    keep_going: bool,
    json_output: bool,
    quiet: bool,
    dry_run: bool = False,
) -> int:
    """Frames of a video or an image sequence, or one frame, on ``--scheduler``: one
    progress line over all tasks, a line (or a JSON list) of results; the exit status."""
    from specsource.cli._common import print_json
    from specsource.config import build_config, load_toml
    from specsource.scale import DEFAULT_TASK_RAYS, convert_frames, frame_specs, parse_scheduler

    merged: dict[str, object] = {}
    if config_path is not None:
        merged.update(load_toml(config_path))
    merged.update({k: v for k, v in options.items() if v is not None})
    cfg = build_config(merged)
    if task_rays is not None and task_rays < 1:
        from specsource.errors import OptionError

        raise OptionError("--task-rays", f"expected at least 1 ray, got {task_rays}")
    parse_scheduler(scheduler)  # a bad value before any file is read
    specs = frame_specs(image, output, frames)
    if dry_run:
        return _dry_run_frames(specs, cfg, json_output=json_output, quiet=quiet)
    show = _ProgressLine(enabled=not (quiet or json_output))
    unit = "lm" if cfg.units == "photometric" else "W"

    def on_frame(outcome: Any) -> None:
        show.clear()
        if outcome.error is not None:
            if keep_going:
                error_line(outcome.error)
            return
        r = outcome.result
        if not (quiet or json_output):
            for note in r.notes:
                print(f"note: frame {r.frame}: {note}", file=sys.stderr)
            print(
                f"wrote {r.path} ({r.format}): {r.n_rays} rays, total flux {r.total_flux:.6g} {unit}, "
                f"seed {r.seed}, frame {r.frame}, {r.seconds:.2f} s"
            )

    try:
        outcomes = convert_frames(
            specs, cfg, scheduler=scheduler, task_rays=task_rays or DEFAULT_TASK_RAYS,
            keep_going=keep_going, progress=show, on_frame=on_frame, announce=not (quiet or json_output),
        )  # fmt: skip
    finally:
        show.clear()
    failed = [o for o in outcomes if o.error is not None]
    if json_output:
        rows = [
            {"frame": o.spec.number, "source": str(o.spec.source), "path": str(o.spec.output), "written": False,
             "error": o.error} if o.result is None else _report(o.result) | {"tasks": o.tasks}
            for o in outcomes
        ]  # fmt: skip
        print_json(rows if frames is not None or len(specs) > 1 else rows[0])
    elif failed and not quiet:
        error_line(f"{len(failed)} of {len(specs)} frames failed")
    return 1 if failed else 0


def error_line(message: str) -> None:
    """One ``specsource: error: ...`` line on standard error (as the command line's)."""
    print(f"specsource: error: {' '.join(message.split())}", file=sys.stderr)


def _dry_run_frames(specs: list[Any], cfg: Any, *, json_output: bool, quiet: bool) -> int:
    """``--dry-run`` over frames: each frame planned here, nothing written."""
    from specsource.cli._common import print_json
    from specsource.job import Job

    rows = []
    for spec in specs:
        job = Job(spec.source, cfg, frame=spec.frame, frame_key=spec.key)
        fmt = job.output_format(spec.output)
        plan = job.estimate(fmt, spec.output)
        result = job.dry_run(spec.output)
        rows.append(_report(result, plan))
        if not (quiet or json_output):
            print(f"frame {result.frame}: would write {spec.output}: {plan.n_rays} rays, "
                  f"about {plan.estimated_bytes / 1e6:.1f} MB")  # fmt: skip
    if json_output:
        print_json(rows if len(rows) > 1 else rows[0])
    return 0


class _ProgressLine:
    """One progress line on standard error over all frames and tasks (a terminal only)."""

    def __init__(self, enabled: bool) -> None:
        from specsource.cli._common import interactive

        self.enabled = enabled and interactive()
        self.shown = False
        self.last = 0.0

    def __call__(self, p: Any) -> None:
        import time

        now = time.monotonic()
        if not self.enabled or now - self.last < 0.2:
            return
        self.last = now
        failed = f", {p.frames_failed} failed" if p.frames_failed else ""
        line = (
            f"frames {p.frames_done}/{p.frames_total}{failed}, tasks {p.tasks_done}/{p.tasks_submitted}, "
            f"{p.rays_done / 1e6:.1f} M of {p.rays_planned / 1e6:.1f} M rays, {p.rate / 1e6:.2f} M rays/s"
        )
        sys.stderr.write("\r\x1b[2K" + line)
        sys.stderr.flush()
        self.shown = True

    def clear(self) -> None:
        if self.shown:
            sys.stderr.write("\r\x1b[2K")
            sys.stderr.flush()
            self.shown = False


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
    from specsource.cli._common import print_json, stage_progress
    from specsource.config import build_config, load_toml
    from specsource.job import format_bytes
    from specsource.source import convert

    merged: dict[str, object] = {}
    if config_path is not None:
        merged.update(load_toml(config_path))
    merged.update({k: v for k, v in options.items() if v is not None})
    cfg = build_config(merged)

    n_plan_notes = [0]
    plans: list[ConvertPlan] = []

    with stage_progress(enabled=not (quiet or json_output)) as stages:

        def on_plan(plan: ConvertPlan) -> None:
            plans.append(plan)
            n_plan_notes[0] = len(plan.notes)
            if quiet or json_output:
                return
            for note in plan.notes:
                print(f"note: {note}", file=sys.stderr)
            counts = ", ".join(f"{wl:g} nm: {n}" for wl, n in plan.rays_per_wavelength.items())
            free = ""
            if dry_run and plan.free_bytes is not None:
                free = f"; {plan.directory} has {format_bytes(plan.free_bytes)} free"
            print(
                f"{'would generate' if dry_run else 'generating'} {plan.n_rays} rays"
                f"{f' ({counts})' if counts else ''}; about {plan.estimated_bytes / 1e6:.1f} MB, "
                f"about {_seconds(plan.estimated_seconds())}{free}",
                file=sys.stderr,
            )
            if stages is not None and not dry_run:
                stages.start("write", 2 * plan.n_rays)

        result = convert(
            image,
            output,
            cfg,
            frame=frame,
            time_s=time_s,
            dry_run=dry_run,
            on_plan=on_plan,
            on_stage=stages,
        )
    if json_output:
        print_json(_report(result, plans[0] if plans else None))
    elif not quiet and result.written:
        for note in result.notes[n_plan_notes[0] :]:
            print(f"note: {note}", file=sys.stderr)
        unit = "lm" if cfg.units == "photometric" else "W"
        print(
            f"wrote {result.path} ({result.format}): {result.n_rays} rays, total flux {result.total_flux:.6g} {unit}, "
            f"seed {result.seed}, {result.seconds:.2f} s"
        )
    return result


def _seconds(s: float) -> str:
    """``0.4 s``, ``12 s``, ``3.5 min``."""
    if s < 10:
        return f"{s:.1f} s"
    if s < 600:
        return f"{s:.0f} s"
    return f"{s / 60:.0f} min"


def _report(r: ConvertResult, plan: ConvertPlan | None = None) -> dict[str, object]:
    estimate: dict[str, object] = {}
    if plan is not None:
        estimate = {
            "estimated_bytes": plan.estimated_bytes,
            "estimated_seconds": plan.estimated_seconds(),
            "free_bytes": plan.free_bytes,
        }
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
        **estimate,
    }
