"""``specsource info IMAGE``: what an image holds, and the linear RGB it becomes.

Prints the file's size, depth, channels and frames, the detected colour space with the rule
that fired, and the range of the linearised working-space RGB with the policy counts;
``--json`` prints one object whose first keys are
:data:`specsource.report.image.INFO_KEYS`.  The facts are
:func:`specsource.report.image.image_info` (``--nan`` defaults to ``zero`` here: NaN/Inf are
counted, not refused); ``--upsampling`` adds the key ``upsampling``
(:func:`~specsource.report.image.upsampling_report`, seconds per megapixel).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["info_command"]


def info_command(
    image: Annotated[Path, typer.Argument(help="Image or video file.")],
    frame: Annotated[
        int, typer.Option(help="Frame of a video or multi-frame image (0-based).")
    ] = 0,
    time: Annotated[
        float | None,
        typer.Option("--time", help="Instead of --frame: the frame at this time, seconds."),
    ] = None,
    layer: Annotated[
        str | None,
        typer.Option(help="OpenEXR layer or part (e.g. diffuse), or spectral layer S0 or T."),
    ] = None,
    spectral_units: Annotated[
        str | None,
        typer.Option(
            help="Units of a spectral image's values, e.g. 'W/(m2 sr nm)', 'uW/(cm2 sr nm)', "
            "'reflectance' (default: the file's)."
        ),
    ] = None,
    ignore_spectra: Annotated[
        bool,
        typer.Option("--ignore-spectra", help="Read a spectral OpenEXR as its RGB channels."),
    ] = False,
    colourspace: Annotated[
        str | None,
        typer.Option(help="Input colour space (overrides detection), e.g. 'Adobe RGB (1998)'."),
    ] = None,
    working_space: Annotated[
        str, typer.Option(help="sRGB | Rec.2020 | ACEScg | Display P3 | ACES2065-1.")
    ] = "sRGB",
    nan: Annotated[
        str, typer.Option(help="NaN/Inf samples: zero (count them; default here) | error.")
    ] = "zero",
    gamut: Annotated[
        str, typer.Option(help="Negative components after conversion: clip | error | keep.")
    ] = "clip",
    white_luminance: Annotated[
        float | None,
        typer.Option(help="Luminance of RGB 1.0, cd/m² (default: file's, 203 for PQ/HLG, 100)."),
    ] = None,
    exposure: Annotated[float, typer.Option(help="Exposure adjustment, EV.")] = 0.0,
    upsampling: Annotated[
        bool,
        typer.Option(
            "--upsampling",
            help="Also count the pixels the default spectral model (jakob2019 emission) "
            "cannot reach, and the worst ΔE00 (seconds per megapixel).",
        ),
    ] = False,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Describe an image: format, size, depth, frames, colour space and linear RGB range.

    For a spectral image (spectral OpenEXR, ENVI cube), also its spectra: layer,
    wavelengths, units and value range.
    """
    from specsource.cli._common import print_json
    from specsource.report.image import image_info

    info = image_info(
        image,
        frame=frame,
        time_s=time,
        upsampling=upsampling,
        layer=layer,
        spectral_units=spectral_units,
        ignore_spectra=ignore_spectra or None,
        colourspace=colourspace,
        working_space=working_space,
        nan=nan,
        gamut=gamut,
        white_luminance=white_luminance,
        exposure=exposure,
    )
    if json_output:
        print_json(info)
        return
    width = max(len(k) for k in info)
    for key, value in info.items():
        if value is None or value == []:
            continue
        if key == "spectral":
            for label, line in _spectral_lines(value):
                print(f"{label:<{width}}  {line}")
            continue
        if key == "upsampling":
            value = _upsampling_line(value)
        if isinstance(value, list) and value and isinstance(value[0], float):
            value = ", ".join(f"{v:.6g}" for v in value)
        elif isinstance(value, list) and key == "warnings":
            for line in value:
                print(f"{'warning':<{width}}  {line}")
            continue
        print(f"{key:<{width}}  {value}")


def _spectral_lines(s: dict[str, Any]) -> list[tuple[str, str]]:
    """``info``'s lines for a spectral image: its layer, the others, its values."""
    source = {"option": " (--spectral-units)", "assumed": " (assumed)"}.get(s["units_source"], "")
    lines = [("spectral", s["summary"] + source)]
    others = [c for c in s["components"] if c != s["component"]]
    if others:
        lines.append(("spectral_layers", ", ".join(s["components"])))
    if s["value_min"] is None:
        values = "no finite value"
    else:
        values = f"{s['value_min']:.6g} to {s['value_max']:.6g}"
        if s["quantity"] == "radiance":
            values += " W/(m2 sr nm)"
    values += f"; NaN/Inf in {s['nan_pixels']} pixels, negative in {s['negative_pixels']} pixels"
    lines.append(("spectral_values", values))
    return lines


def _upsampling_line(u: dict[str, Any]) -> str:
    head = f"{u['method']} {u['mode']} in {u['colourspace']}: "
    if u["unreachable_pixels"] is None:
        return head + "not checked"
    return head + (
        f"{u['unreachable_pixels']} of {u['pixels']} pixels unreachable "
        f"(ΔE00 > {u['delta_E_threshold']:g}), worst ΔE00 {u['worst_delta_E']:.3g}"
    )
