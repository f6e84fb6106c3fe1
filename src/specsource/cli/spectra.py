"""``specsource spectra IMAGE``: the spectra that chosen pixels become, or the whole image.

- ``specsource spectra IMAGE --pixel X,Y [--pixel ...] -o plot.png`` plots the
  recovered spectra, one curve per pixel and method (``--method`` repeatable);
- ``specsource spectra IMAGE --exr OUT.exr`` writes the whole image as a
  spectral OpenEXR in the Fichet et al. 2021 layout.

The work is :func:`specsource.report.spectra.write_spectra` (the image as ``convert``'s
spectral mode sees it, the checks, the files, the JSON report); this module parses the
arguments and prints.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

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

__all__ = ["spectra_command"]

_SPECTRUM = SPECTRUM_PANEL


def spectra_command(
    image: Annotated[Path, typer.Argument(help="Image file (PNG, JPEG, TIFF, HDR, EXR...).")],
    pixel: Annotated[
        list[str] | None,
        typer.Option(
            "--pixel",
            "-p",
            metavar="X,Y",
            help="A pixel to plot: column,row from the top left, 0-based (repeatable).",
        ),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="PNG plot of the pixels' spectra to write."),
    ] = None,
    exr: Annotated[
        Path | None,
        typer.Option("--exr", help="Instead of -o: the whole image as a spectral OpenEXR."),
    ] = None,
    method: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            "-m",
            metavar="NAME",
            help="Upsampling: jakob2019 (default), mallett2019, otsu2018, smits1999; "
            "repeat to compare (the plot only).",
            rich_help_panel=_SPECTRUM,
        ),
    ] = None,
    refine: RefineOption = None,
    interpretation: InterpretationOption = None,
    illuminant: IlluminantOption = None,
    wavelength_range: WavelengthRangeOption = None,
    step: Annotated[
        float | None,
        typer.Option(
            metavar="NM", help="Wavelength spacing, nm (default 5).", rich_help_panel=_SPECTRUM
        ),
    ] = None,
    colourspace: ColourspaceOption = None,
    working_space: WorkingSpaceOption = None,
    nan: NanOption = None,
    gamut: GamutOption = None,
    white_luminance: WhiteLuminanceOption = None,
    exposure: ExposureOption = None,
    layer: LayerOption = None,
    frame: Annotated[int, typer.Option(help="Frame of a video or animation (0-based).")] = 0,
    time_s: TimeOption = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object: the pixels' spectra, the files.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors.")] = False,
) -> None:
    """Plot the spectra chosen pixels become, or write the image as a spectral EXR."""
    from specsource.cli._common import print_json
    from specsource.report.spectra import write_spectra

    report = write_spectra(
        image,
        pixel or [],
        plot=output,
        exr=exr,
        methods=method or None,
        step_nm=step,
        frame=frame,
        time_s=time_s,
        refine=refine,
        interpretation=interpretation,
        illuminant=illuminant,
        wavelength_range=wavelength_range,
        colourspace=colourspace,
        working_space=working_space,
        nan=nan,
        gamut=gamut,
        white_luminance=white_luminance,
        exposure=exposure,
        layer=layer,
    )
    if json_output:
        print_json(report)
    elif not quiet:
        _print_summary(report)


def _print_summary(report: dict[str, Any]) -> None:
    """The notes on standard error, then one line: what was written."""
    for note in report["warnings"]:
        print(f"note: {note}", file=sys.stderr)
    wl = report["wavelengths_nm"]
    grid = f"{wl[0]:g}-{wl[-1]:g} nm every {wl[1] - wl[0]:g} nm" if len(wl) > 1 else f"{wl[0]:g} nm"
    what = f"{', '.join(report['methods'])} ({report['interpretation']}, {report['working_space']})"
    if report["plot"] is not None:
        print(f"wrote {report['plot']}: {len(report['pixels'])} pixel(s), {what}, {grid}")
    else:
        exr = report["exr"]
        print(
            f"wrote {exr['path']}: {exr['width']}×{exr['height']} pixels, "
            f"{exr['spectral_channels']} spectral channels ({grid}) + RGB, {what}"
        )
