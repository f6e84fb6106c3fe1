"""``specsource convert IMAGE -o OUT``: image → ray source file."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from specsource.cli._options import (
    SPECTRUM_PANEL,
    ColourspaceOption,
    ExposureOption,
    GamutOption,
    IlluminantOption,
    InterpretationOption,
    LayerOption,
    NanOption,
    RefineOption,
    TimeOption,
    WavelengthRangeOption,
    WhiteLuminanceOption,
    WorkingSpaceOption,
)

__all__ = ["convert_command", "run_convert"]

Triple = Annotated[str | None, typer.Option(metavar="X,Y,Z")]

_GEOMETRY = "Geometry (mm)"
_RAYS = "Rays"
_SPECTRUM = SPECTRUM_PANEL


def convert_command(
    image: Annotated[
        Path, typer.Argument(help="Image file (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR).")
    ],
    output: Annotated[
        Path,
        typer.Option(
            "--output",
            "-o",
            help="Ray file to write (.txt TracePro, .sdf/.dat Zemax, .npy native).",
        ),
    ],
    config: Annotated[
        Path | None,
        typer.Option("--config", help="TOML file of options (keys = option names without --)."),
    ] = None,
    mode: Annotated[
        str | None, typer.Option(help="Conversion mode: rgb3 (the manual's three colours).")
    ] = None,
    format: Annotated[
        str | None,
        typer.Option("--format", help="tracepro | zemax | npy (default: from the suffix)."),
    ] = None,
    scene_width: Annotated[
        float | None,
        typer.Option(help="Scene width W, mm (default 3000).", rich_help_panel=_GEOMETRY),
    ] = None,
    scene_height: Annotated[
        float | None,
        typer.Option(
            help="Scene height H, mm (default: W × image aspect, square pixels).",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    scene_origin: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z",
            help="Scene centre, mm (default 0,0,-10000).",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    scene_normal: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z", help="Scene normal (default 0,0,1).", rich_help_panel=_GEOMETRY
        ),
    ] = None,
    scene_up: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z",
            help="Up direction in the scene (default 0,1,0).",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    target: Annotated[
        str | None,
        typer.Option(
            help="Target shape: circle | rectangle (default circle).", rich_help_panel=_GEOMETRY
        ),
    ] = None,
    target_center: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z", help="Target centre, mm (default 0,0,8).", rich_help_panel=_GEOMETRY
        ),
    ] = None,
    target_normal: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z", help="Target normal (default 0,0,1).", rich_help_panel=_GEOMETRY
        ),
    ] = None,
    target_up: Annotated[
        str | None,
        typer.Option(
            metavar="X,Y,Z",
            help="Target up, rectangle only (default 0,1,0).",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    target_radius: Annotated[
        float | None,
        typer.Option(help="Circle radius, mm (default 50).", rich_help_panel=_GEOMETRY),
    ] = None,
    target_width: Annotated[
        float | None, typer.Option(help="Rectangle width, mm.", rich_help_panel=_GEOMETRY)
    ] = None,
    target_height: Annotated[
        float | None, typer.Option(help="Rectangle height, mm.", rich_help_panel=_GEOMETRY)
    ] = None,
    rays_per_pixel: Annotated[
        float | None,
        typer.Option(
            help="Spectral: mean rays per lit pixel (default 10). rgb3: M, rays per pixel and channel at code 255.",
            rich_help_panel=_RAYS,
        ),
    ] = None,
    rays: Annotated[
        int | None, typer.Option(help="Spectral: total rays instead of --rays-per-pixel.", rich_help_panel=_RAYS)
    ] = None,
    min_rays_per_pixel: Annotated[
        int | None, typer.Option(help="Spectral: at least this many rays for every lit pixel.", rich_help_panel=_RAYS)
    ] = None,
    bands: Annotated[
        str | None,
        typer.Option(
            metavar="N|auto",
            help="Spectral: N uniform bands, or auto (default: --continuous).",
            rich_help_panel=_SPECTRUM,
        ),
    ] = None,
    continuous: Annotated[
        bool | None,
        typer.Option(
            "--continuous",
            help="Spectral: each ray draws its wavelength from its pixel's spectrum (the default).",
            rich_help_panel=_SPECTRUM,
        ),
    ] = None,
    tolerance: Annotated[
        float | None,
        typer.Option(help="--bands auto: largest relative spectral error (default 0.05).", rich_help_panel=_SPECTRUM),
    ] = None,
    wavelength_range: WavelengthRangeOption = None,
    method: Annotated[
        str | None,
        typer.Option(
            help="Upsampling: jakob2019 (default), mallett2019, otsu2018, smits1999.", rich_help_panel=_SPECTRUM
        ),
    ] = None,
    refine: RefineOption = None,
    interpretation: InterpretationOption = None,
    illuminant: IlluminantOption = None,
    sampler: Annotated[
        str | None, typer.Option(help="stratified (default) or random.", rich_help_panel=_SPECTRUM)
    ] = None,
    units: Annotated[
        str | None,
        typer.Option(help="radiometric (W, default) or photometric (lm; spectral mode).", rich_help_panel=_SPECTRUM),
    ] = None,
    colourspace: ColourspaceOption = None,
    working_space: WorkingSpaceOption = None,
    nan: NanOption = None,
    gamut: GamutOption = None,
    white_luminance: WhiteLuminanceOption = None,
    exposure: ExposureOption = None,
    layer: LayerOption = None,
    crop: Annotated[
        str | None,
        typer.Option(metavar="X,Y,W,H", help="Convert only these pixels (they keep their place in the scene)."),
    ] = None,
    downsample: Annotated[
        int | None, typer.Option(metavar="F", help="Spectral: average F x F pixel blocks first.")
    ] = None,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Print the plan (rays, size, time) and write nothing.")
    ] = False,
    wavelengths_nm: Annotated[
        str | None,
        typer.Option(
            metavar="R,G,B",
            help="Wavelengths of the three colours, nm (default 611,549,464).",
            rich_help_panel=_RAYS,
        ),
    ] = None,
    weights: Annotated[
        str | None,
        typer.Option(
            metavar="R,G,B",
            help="Flux weights of the colours (default 1,1,1).",
            rich_help_panel=_RAYS,
        ),
    ] = None,
    luminance_scale: Annotated[
        float | None,
        typer.Option(help="k in L(C) = k·(C/255)^γ + L0 (default 1).", rich_help_panel=_RAYS),
    ] = None,
    luminance_gamma: Annotated[
        float | None, typer.Option(help="γ (default 1).", rich_help_panel=_RAYS)
    ] = None,
    luminance_offset: Annotated[
        float | None, typer.Option(help="L0 (default 0).", rich_help_panel=_RAYS)
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option(
            help="Seed (default: drawn and recorded in the sidecar).", rich_help_panel=_RAYS
        ),
    ] = None,
    frame: Annotated[int, typer.Option(help="Frame of a video or animated GIF (0-based).")] = 0,
    time_s: TimeOption = None,
    frames: Annotated[
        str | None,
        typer.Option(
            metavar="A:B",
            help="Convert frames A..B-1 (Python slice syntax), one file each: OUT.sdf -> OUT_0007.sdf "
            "(or put %04d or {frame:04d} in OUT).",
        ),
    ] = None,
    chunk_rays: Annotated[
        int | None,
        typer.Option(help="Rays per chunk (memory bound; output does not depend on it)."),
    ] = None,
    description: Annotated[str | None, typer.Option(help="Text for the file header.")] = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object describing what was written.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors.")] = False,
) -> None:
    """Convert an image into a ray source file aimed at the target aperture."""
    options = {
        "mode": mode,
        "format": format,
        "scene-width": scene_width,
        "scene-height": scene_height,
        "scene-origin": scene_origin,
        "scene-normal": scene_normal,
        "scene-up": scene_up,
        "target": target,
        "target-center": target_center,
        "target-normal": target_normal,
        "target-up": target_up,
        "target-radius": target_radius,
        "target-width": target_width,
        "target-height": target_height,
        "rays-per-pixel": rays_per_pixel,
        "rays": rays,
        "min-rays-per-pixel": min_rays_per_pixel,
        "bands": bands,
        "continuous": continuous,
        "tolerance": tolerance,
        "wavelength-range": wavelength_range,
        "method": method,
        "refine": refine,
        "interpretation": interpretation,
        "illuminant": illuminant,
        "sampler": sampler,
        "units": units,
        "colourspace": colourspace,
        "working-space": working_space,
        "nan": nan,
        "gamut": gamut,
        "white-luminance": white_luminance,
        "exposure": exposure,
        "layer": layer,
        "crop": crop,
        "downsample": downsample,
        "wavelengths-nm": wavelengths_nm,
        "weights": weights,
        "luminance-scale": luminance_scale,
        "luminance-gamma": luminance_gamma,
        "luminance-offset": luminance_offset,
        "seed": seed,
        "chunk-rays": chunk_rays,
        "description": description,
    }
    if frames is not None:
        run_frames(
            image, output, options, frames, config_path=config, json_output=json_output, quiet=quiet, dry_run=dry_run
        )
        return
    run_convert(
        image,
        output,
        options,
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
    options: dict[str, object],
    spec: str,
    *,
    config_path: Path | None,
    json_output: bool,
    quiet: bool,
    dry_run: bool = False,
) -> list[object]:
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
    options: dict[str, object],
    *,
    config_path: Path | None = None,
    frame: int = 0,
    time_s: float | None = None,
    json_output: bool = False,
    quiet: bool = False,
    dry_run: bool = False,
) -> object:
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

    def on_plan(plan: object) -> None:
        n_plan_notes[0] = len(plan.notes)  # type: ignore[attr-defined]
        if quiet or json_output:
            return
        for note in plan.notes:  # type: ignore[attr-defined]
            print(f"note: {note}", file=sys.stderr)
        counts = ", ".join(f"{wl:g} nm: {n}" for wl, n in plan.rays_per_wavelength.items())  # type: ignore[attr-defined]
        print(
            f"{'would generate' if dry_run else 'generating'} {plan.n_rays} rays"  # type: ignore[attr-defined]
            f"{f' ({counts})' if counts else ''}; about {plan.estimated_bytes / 1e6:.1f} MB, "  # type: ignore[attr-defined]
            f"about {plan.estimated_seconds():.0f} s",  # type: ignore[attr-defined]
            file=sys.stderr,
        )

    with progress_bar("generating and writing rays", enabled=not quiet) as progress:
        result = convert(
            image, output, cfg, frame=frame, time_s=time_s, dry_run=dry_run, on_plan=on_plan, progress=progress
        )
    if json_output:
        print_json(_report(result))
    elif not quiet and result.written:
        for note in result.notes[n_plan_notes[0] :]:  # type: ignore[attr-defined]
            print(f"note: {note}", file=sys.stderr)
        unit = "lm" if cfg.units == "photometric" else "W"
        print(
            f"wrote {result.path} ({result.format}): {result.n_rays} rays, total flux {result.total_flux:.6g} {unit}, "
            f"seed {result.seed}, {result.seconds:.2f} s"
        )
    return result


def _report(result: object) -> dict[str, object]:
    r = result  # a specsource.source.ConvertResult
    return {
        "path": str(r.path),  # type: ignore[attr-defined]
        "sidecar": None if r.sidecar is None else str(r.sidecar),  # type: ignore[attr-defined]
        "written": r.written,  # type: ignore[attr-defined]
        "notes": r.notes,  # type: ignore[attr-defined]
        "format": r.format,  # type: ignore[attr-defined]
        "frame": r.frame,  # type: ignore[attr-defined]
        "n_rays": r.n_rays,  # type: ignore[attr-defined]
        "total_flux": r.total_flux,  # type: ignore[attr-defined]
        "seed": r.seed,  # type: ignore[attr-defined]
        "rays_per_wavelength": {f"{k:g}": v for k, v in r.rays_per_wavelength.items()},  # type: ignore[attr-defined]
        "seconds": r.seconds,  # type: ignore[attr-defined]
    }
