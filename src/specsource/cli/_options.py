"""Typer options shared by several commands (one declaration, one help text each).

Each alias is an ``Annotated`` type: ``def cmd(nan: NanOption = None)``.  All default to None
("not given"), so that TOML files and the library defaults fill them.
"""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = [
    "COLOUR_PANEL",
    "SPECTRUM_PANEL",
    "ColourspaceOption",
    "ExposureOption",
    "GamutOption",
    "IlluminantOption",
    "InterpretationOption",
    "LayerOption",
    "NanOption",
    "RefineOption",
    "TimeOption",
    "WavelengthRangeOption",
    "WhiteLuminanceOption",
    "WorkingSpaceOption",
]

SPECTRUM_PANEL = "Spectral mode"
COLOUR_PANEL = "Colour management (spectral mode)"

ColourspaceOption = Annotated[
    str | None,
    typer.Option(
        "--colourspace",
        help="Input colour space, overriding detection (sRGB, Adobe RGB (1998), Display P3, an OCIO name...).",
        rich_help_panel=COLOUR_PANEL,
    ),
]
WorkingSpaceOption = Annotated[
    str | None,
    typer.Option(
        "--working-space",
        help="Linear working space: sRGB (default), Rec.2020, ACEScg, Display P3.",
        rich_help_panel=COLOUR_PANEL,
    ),
]
NanOption = Annotated[
    str | None,
    typer.Option("--nan", help="NaN/Inf pixels: error (default) or zero.", rich_help_panel=COLOUR_PANEL),
]
GamutOption = Annotated[
    str | None,
    typer.Option(
        "--gamut",
        help="Negative components after conversion: clip (default), error, keep.",
        rich_help_panel=COLOUR_PANEL,
    ),
]
WhiteLuminanceOption = Annotated[
    float | None,
    typer.Option(
        "--white-luminance",
        metavar="CD_M2",
        help="What RGB 1.0 means, cd/m² (default: the file's, else 100).",
        rich_help_panel=COLOUR_PANEL,
    ),
]
ExposureOption = Annotated[
    float | None,
    typer.Option("--exposure", metavar="EV", help="Exposure adjustment, EV (default 0).", rich_help_panel=COLOUR_PANEL),
]
LayerOption = Annotated[
    str | None, typer.Option("--layer", help="EXR layer to read.", rich_help_panel=COLOUR_PANEL)
]
RefineOption = Annotated[
    int | None,
    typer.Option(
        "--refine", help="jakob2019: Gauss-Newton refinement steps (default 0).", rich_help_panel=SPECTRUM_PANEL
    ),
]
InterpretationOption = Annotated[
    str | None,
    typer.Option(
        "--interpretation",
        help="emission (default: RGB is emitted light) or reflectance (lit by --illuminant).",
        rich_help_panel=SPECTRUM_PANEL,
    ),
]
IlluminantOption = Annotated[
    str | None,
    typer.Option(
        "--illuminant",
        help="Reflectance: the scene illuminant (D65, A, FL2, LED-B1...; default D65).",
        rich_help_panel=SPECTRUM_PANEL,
    ),
]
WavelengthRangeOption = Annotated[
    str | None,
    typer.Option(
        "--wavelength-range",
        metavar="MIN,MAX",
        help="Wavelengths, nm, within 360-830 (default 380,780).",
        rich_help_panel=SPECTRUM_PANEL,
    ),
]
TimeOption = Annotated[
    float | None,
    typer.Option("--time", metavar="SECONDS", help="Or the video frame shown at this time."),
]
