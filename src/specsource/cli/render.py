"""``specsource render RAYFILE``: trace a ray file through a lens and write a true-colour PNG.

Also ``specsource study dispersion``: the dispersive-system studies (:mod:`specsource.preview.studies`).
Both are added to the application by :func:`register`.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = [
    "deviation_lines",
    "register",
    "render_command",
    "run_render",
    "sidecar_notes",
    "study_dispersion_command",
]

_LENS = "Lens"
_IMAGE = "Image"


@contextmanager
def sidecar_notes() -> Iterator[None]:
    """Print each ignored-sidecar warning as one ``note: ...`` line on standard error.

    Other warnings are passed on as they came.
    """
    from specsource.formats import SidecarWarning

    held: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SidecarWarning)
            try:
                yield
            finally:
                held = list(caught)
    finally:  # the notes come out before an error they explain
        for w in held:
            if issubclass(w.category, SidecarWarning):
                print(f"note: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def default_png_path(rayfile: Path, system: str) -> Path:
    """``<rayfile without suffix>-<system>.png`` beside the ray file."""
    tag = Path(system).stem if system.lower().endswith(".zmx") else system.lower()
    return rayfile.with_name(f"{rayfile.stem}-{tag}.png")


def deviation_lines(deviation: dict[str, float], most: int = 8) -> list[str]:
    """``deviation   WL nm: DEG deg`` per band; past ``most`` bands the first and last two.

    A continuous source has up to 80 bins: the lines in between say how many were left out
    (``--json`` has them all).
    """
    lines = [f"deviation   {wl} nm: {dev:.4f} deg" for wl, dev in deviation.items()]
    if len(lines) <= most:
        return lines
    devs = list(deviation.values())
    middle = (
        f"deviation   ... {len(lines) - 4} more bands, {min(devs):.4f} to {max(devs):.4f} deg "
        "in all (--json lists every band)"
    )
    return [*lines[:2], middle, *lines[-2:]]


def render_command(
    rayfile: Annotated[
        Path,
        typer.Argument(
            help="Ray file (TracePro .txt, Zemax .sdf/.dat, TM-25 .tm25ray, LightTools .ray, .npy); its JSON sidecar (<name>.json) gives the geometry."
        ),
    ],
    system: Annotated[
        str,
        typer.Option(
            "--system",
            help="ideal | singlet | prism | triplet | PATH.zmx (real systems need: pip install 'specsource[verify]').",
        ),
    ] = "ideal",
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="PNG to write (default: <rayfile>-<system>.png beside it)."
        ),
    ] = None,
    focal_length: Annotated[
        float | None,
        typer.Option(
            "--focal-length",
            help="Focal length, mm: ideal lens (50), singlet (100), prism camera lens (100).",
            rich_help_panel=_LENS,
        ),
    ] = None,
    object_distance: Annotated[
        float | None,
        typer.Option(
            "--object-distance",
            help="Scene-to-lens distance, mm (default: from the ray file's sidecar; else infinity).",
            rich_help_panel=_LENS,
        ),
    ] = None,
    glass: Annotated[
        str | None,
        typer.Option(
            "--glass",
            help="Ideal lens only: make it a chromatic thin lens of this glass (N-BK7, F2, N-SF11, NAME:catalogue).",
            rich_help_panel=_LENS,
        ),
    ] = None,
    focus_wavelength: Annotated[
        float | None,
        typer.Option(
            "--focus-wavelength",
            help="Wavelength the image plane is focused for, nm (default 587.56, the d line).",
            rich_help_panel=_LENS,
        ),
    ] = None,
    grid: Annotated[
        str,
        typer.Option(
            "--grid",
            help="source: the image of the source's pixel grid (needs the sidecar) | auto: where the rays land.",
            rich_help_panel=_IMAGE,
        ),
    ] = "auto",
    size: Annotated[
        int | None,
        typer.Option(
            "--size",
            help="Long side of an auto grid, pixels (default 512).",
            rich_help_panel=_IMAGE,
        ),
    ] = None,
    exposure: Annotated[
        float | None,
        typer.Option(
            "--exposure",
            help="EV: linear sRGB = M·XYZ·2^EV with XYZ in W/m² (default: auto, reported).",
            rich_help_panel=_IMAGE,
        ),
    ] = None,
    exr: Annotated[
        Path | None,
        typer.Option(
            "--exr",
            help="Also write the per-band irradiance as a spectral EXR (Fichet 2021 layout).",
            rich_help_panel=_IMAGE,
        ),
    ] = None,
    chunk_rays: Annotated[
        int, typer.Option("--chunk-rays", help="Rays traced at a time (memory bound).")
    ] = 1 << 20,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors.")] = False,
) -> None:
    """Render a ray file through an ideal lens or a real system; write an sRGB PNG."""
    run_render(
        rayfile,
        system=system,
        output=output,
        focal_length_mm=focal_length,
        object_distance_mm=object_distance,
        glass=glass,
        focus_wavelength_nm=focus_wavelength,
        grid=grid,
        size_px=size,
        exposure_ev=exposure,
        exr=exr,
        chunk_rays=chunk_rays,
        json_output=json_output,
        quiet=quiet,
    )


def run_render(
    rayfile: Path,
    *,
    system: str = "ideal",
    output: Path | None = None,
    focal_length_mm: float | None = None,
    object_distance_mm: float | None = None,
    glass: str | None = None,
    focus_wavelength_nm: float | None = None,
    grid: str = "auto",
    size_px: int | None = None,
    exposure_ev: float | None = None,
    exr: Path | None = None,
    chunk_rays: int = 1 << 20,
    json_output: bool = False,
    quiet: bool = False,
) -> dict[str, Any]:
    """Render, write the outputs and report (returns the JSON report)."""
    from specsource.cli._common import print_json, progress_bar
    from specsource.errors import OptionError
    from specsource.preview.output import write_render_outputs
    from specsource.preview.renderer import render

    if grid not in ("source", "auto"):
        raise OptionError("--grid", f"expected source or auto, got {grid!r}")
    png = output if output is not None else default_png_path(rayfile, system)
    for option, path in (("--output", png), ("--exr", exr)):
        if path is not None and not path.parent.is_dir():
            raise OptionError(option, f"{path}: directory {path.parent} does not exist")
    with (
        sidecar_notes(),
        progress_bar("tracing rays", enabled=not (quiet or json_output)) as progress,
    ):
        result = render(
            rayfile,
            system,
            object_distance_mm=object_distance_mm,
            grid=grid,  # type: ignore[arg-type]
            size_px=size_px,
            spectral=exr is not None,
            chunk_rays=chunk_rays,
            progress=progress,  # type: ignore[arg-type]
            focal_length_mm=focal_length_mm,
            glass=glass,
            focus_wavelength_nm=focus_wavelength_nm,
        )
    written = write_render_outputs(result, png, exr=exr, exposure_ev=exposure_ev)
    report = {
        "rayfile": str(rayfile),
        **result.to_dict(),
        "png": str(written.png),
        "exr": str(written.exr) if written.exr is not None else None,
        "exposure_ev": written.exposure_ev,
    }
    if json_output:
        print_json(report)
    elif not quiet:
        s = result.stats
        unit = result.flux_units
        g = result.grid
        w, h = g.size_mm
        print(
            f"traced {s.n_rays} rays through {result.system.get('name')}: {s.n_lost} lost "
            f"({s.n_missed} missed, {s.n_vignetted} vignetted); flux in {s.flux_in:.6g} {unit}, "
            f"out {s.flux_out:.6g} {unit}"
        )
        print(
            f"image plane {w:.4g} x {h:.4g} mm, {g.nx} x {g.ny} pixels ({g.kind} grid), exposure {written.exposure_ev:+.2f} EV"
        )
        for line in deviation_lines(result.deviation_by_band()):
            print(line)
        print(
            f"wrote {written.png}" + (f" and {written.exr}" if written.exr else ""), file=sys.stdout
        )
    return report


def study_dispersion_command(
    rayfiles: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Ray files of one scene (rgb3, 8 bands, 31 bands, continuous...); or use --slit or --spectral-slit."
        ),
    ] = None,
    slit: Annotated[
        bool,
        typer.Option(
            "--slit",
            help="Make the white-slit scene and its rgb3, 8-band, 31-band and continuous sources first.",
        ),
    ] = False,
    spectral_slit: Annotated[
        bool,
        typer.Option(
            "--spectral-slit",
            help="Make the spectral slit scenes (a 589 nm emission line; D65 with a 589 nm notch) "
            "as spectral OpenEXR and convert each with its measured spectra and with "
            "--ignore-spectra (its RGB preview upsampled); the measured source is the reference.",
        ),
    ] = False,
    method: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            help="--spectral-slit: upsampling method of the preview (repeat, or 'all'; "
            "default jakob2019).",
        ),
    ] = None,
    rays_per_pixel: Annotated[
        int,
        typer.Option(
            "--rays-per-pixel", help="Rays per pixel of the --slit / --spectral-slit sources."
        ),
    ] = 2000,
    output_dir: Annotated[
        Path, typer.Option("--output-dir", "-o", help="Where to write the sources and pictures.")
    ] = Path("specsource-study"),
    label: Annotated[
        list[str] | None,
        typer.Option(
            "--label", help="Name of each ray file in the report (repeat; default: file stem)."
        ),
    ] = None,
    systems: Annotated[
        str,
        typer.Option(
            "--systems",
            help="Comma-separated: prism, singlet, ideal-chromatic (default prism,singlet).",
        ),
    ] = "prism,singlet",
    focus_wavelength: Annotated[
        float,
        typer.Option("--focus-wavelength", help="Green focus / minimum-deviation wavelength, nm."),
    ] = 550.0,
    filter_spec: Annotated[
        str | None,
        typer.Option(
            "--filter",
            help="Also a filter study: bandpass:CENTER:FWHM, longpass:EDGE:WIDTH or shortpass:EDGE:WIDTH (nm).",
        ),
    ] = None,
    reference: Annotated[
        Path | None,
        typer.Option(
            "--reference",
            help="Ray file the filter study compares against (default: the last ray file).",
        ),
    ] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Dispersion study: each source through a prism and a singlet, quantified."""
    from specsource.cli._common import print_json
    from specsource.errors import OptionError
    from specsource.preview.studies import (
        check_study_systems,
        dispersion_study,
        format_study,
        parse_filter,
        slit_sources,
    )

    files = list(rayfiles or [])
    labels = list(label) if label else None
    system_names = tuple(s.strip() for s in systems.split(",") if s.strip())
    # Everything that can be refused is refused before --slit writes its sources.
    check_study_systems(system_names)
    spec = parse_filter(filter_spec) if filter_spec is not None else None
    if method and not spectral_slit:
        raise OptionError("--method", "chooses the upsampling of --spectral-slit's previews")
    if spectral_slit:
        _spectral_slit(
            files, slit, labels, reference, method, output_dir, rays_per_pixel,
            system_names, focus_wavelength, spec, json_output,
        )  # fmt: skip
        return
    if slit:
        if files:
            raise OptionError("--slit", "makes its own sources; give no ray files with it")
        made = slit_sources(output_dir, rays_per_pixel=rays_per_pixel)
        files, labels = list(made.values()), list(made)
    if not files:
        raise OptionError(
            "RAYFILES", "expected ray files of one scene, or --slit or --spectral-slit"
        )
    with sidecar_notes():
        report = dispersion_study(
            files,
            output_dir,
            labels=labels,
            systems=system_names,
            focus_wavelength_nm=focus_wavelength,
            filter_spec=spec,
            reference=reference,
        )
    if json_output:
        print_json(report)
    else:
        print(format_study(report))


def _spectral_slit(
    files: list[Path],
    slit: bool,
    labels: list[str] | None,
    reference: Path | None,
    method: list[str] | None,
    output_dir: Path,
    rays_per_pixel: int,
    system_names: tuple[str, ...],
    focus_wavelength: float,
    spec: Any,
    json_output: bool,
) -> None:
    """``study dispersion --spectral-slit``: measured spectra against the upsampled preview."""
    from specsource.cli._common import print_json
    from specsource.errors import OptionError
    from specsource.preview.spectral_study import (
        format_spectral_study,
        spectral_slit_study,
        upsampling_methods,
    )

    for given, why in (
        (files, "give no ray files with it"),
        (slit, "not with --slit"),
        (labels, "names its own sources; no --label"),
        (reference, "its reference is each scene's measured source; no --reference"),
    ):
        if given:
            raise OptionError("--spectral-slit", f"makes its own sources; {why}")
    methods = upsampling_methods(method or ["jakob2019"])
    with sidecar_notes():
        report = spectral_slit_study(
            output_dir,
            rays_per_pixel=rays_per_pixel,
            methods=methods,
            systems=system_names,
            focus_wavelength_nm=focus_wavelength,
            filter_spec=spec,
        )
    if json_output:
        print_json(report)
    else:
        print(format_spectral_study(report))


def register(app: typer.Typer) -> None:
    """Add ``render`` and ``study dispersion`` to the application."""
    app.command("render")(render_command)
    study = typer.Typer(
        name="study",
        help="Studies of what dispersive optics do with a source (prism, singlet, filters).",
        no_args_is_help=True,
        rich_markup_mode=None,
    )
    study.command("dispersion")(study_dispersion_command)
    app.add_typer(study, name="study")
