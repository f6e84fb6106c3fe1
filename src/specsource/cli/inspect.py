"""``specsource inspect RAYFILE``: what a ray file holds.

The facts are :func:`specsource.report.rays.ray_file_info`; this module prints them.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["inspect_command", "upsample_report_lines"]


def inspect_command(
    rayfile: Annotated[
        Path, typer.Argument(help="Ray file (.txt, .sdf, .dat, .tm25ray, .ray, .npy).")
    ],
    format: Annotated[
        str | None,
        typer.Option(
            "--format",
            help="tracepro | zemax | tm25 | lighttools | npy: read it as this format, and refuse a file of another (default: recognised from the content).",
        ),
    ] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Describe a ray file: format, ray count, total flux, wavelengths, bounding box."""
    from specsource.cli._common import print_json
    from specsource.report.rays import ray_file_info

    info = ray_file_info(rayfile, format=format)
    if json_output:
        print_json(info)
        return
    print(f"file        {info['path']}")
    print(f"format      {info['format']}")
    print(f"rays        {info['n_rays']}")
    print(f"total flux  {info['total_flux']:.6g} {'lm' if info['units'] == 'photometric' else 'W'}")
    wl = info["wavelengths_nm"]
    if "counts" in wl:
        print(
            f"wavelengths {wl['histogram_edges_nm'][0]:g}–{wl['histogram_edges_nm'][-1]:g} nm (histogram)"
        )
    else:
        print("wavelengths " + ", ".join(f"{k} nm: {v}" for k, v in wl.items()))
    box = info["bbox_mm"]
    if box["min"] is not None:
        print(
            "bbox (mm)   "
            + " .. ".join(
                "(" + ", ".join(f"{v:.4g}" for v in c) + ")" for c in (box["min"], box["max"])
            )
        )
    if info["sidecar"] is None:
        print(f"sidecar     {'ignored' if info['sidecar_path'] else 'no'}")
    else:
        print(f"sidecar     {'yes (unverified)' if info['sidecar_note'] else 'yes'}")
    if info["sidecar_note"]:
        print(f"note: {info['sidecar_note']}", file=sys.stderr)
    sidecar = info["sidecar"] if isinstance(info["sidecar"], dict) else {}
    spectral = sidecar.get("spectral")
    report = spectral.get("upsample") if isinstance(spectral, dict) else None
    if isinstance(report, dict) and report:
        for i, line in enumerate(upsample_report_lines(report)):
            print(f"{'upsampling' if i == 0 else '':<12}{line}")


def upsample_report_lines(report: dict[str, Any]) -> list[str]:
    """Text lines of a sidecar's ``spectral.upsample`` record (an ``UpsampleReport``).

    Parameters
    ----------
    report
        :meth:`specsource.spectra.UpsampleReport.as_dict` as stored in the sidecar.

    Returns
    -------
    list of str
        What was run, the unreachable pixels and worst ΔE00 (or that the gamut was
        not checked), out-of-range and near-black counts, then the notes.
    """
    head = (
        f"{report.get('method', '?')} {report.get('mode', '?')} in "
        f"{report.get('colourspace', '?')}, {report.get('n_pixels', '?')} pixels"
    )
    if report.get("n_unreachable") is None:
        if not any("not checked" in str(n) for n in report.get("notes") or ()):
            head += ": gamut not checked"
    else:
        worst = report.get("worst_delta_E")
        head += (
            f": {report['n_unreachable']} unreachable "
            f"(ΔE00 > {report.get('delta_E_threshold', 1.0):g}), worst ΔE00 "
            + ("?" if worst is None else f"{worst:.3g}")
        )
    lines = [head]
    if report.get("n_out_of_range"):
        lo, hi = report.get("min_value"), report.get("max_value")
        extremes = "" if lo is None or hi is None else f" ({lo:.3g} to {hi:.3g})"
        lines.append(f"{report['n_out_of_range']} spectra outside [0, 1]{extremes}")
    if report.get("n_near_black"):
        lines.append(f"{report['n_near_black']} pixels too dark for the method")
    lines.extend(str(note) for note in report.get("notes") or ())
    return lines
