"""``specsource inspect RAYFILE``: what a ray file holds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["inspect_command", "ray_file_info", "upsample_report_lines"]

_MAX_LISTED_WAVELENGTHS = 64


def ray_file_info(path: Path, *, format: str | None = None) -> dict[str, Any]:
    """Read a ray file in chunks and summarise it (JSON-friendly mapping).

    Keys: ``format``, ``n_rays``, ``total_flux`` (sum of ray fluxes),
    ``header`` (the file's own header fields), ``wavelengths_nm`` (ray count
    per distinct wavelength, or a 20-bin histogram when there are more than 64),
    ``bbox_mm`` (``min`` and ``max`` of x, y, z), ``direction_norm_max_error``
    and ``sidecar`` (the provenance record, if present).
    """
    import numpy as np

    from specsource.formats import iter_rays, probe_rays, read_sidecar

    probe = probe_rays(path, format=format)
    total = 0.0
    n = 0
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    norm_err = 0.0
    wl_counts: dict[float, int] = {}
    wl_min, wl_max = np.inf, -np.inf
    many = False
    for batch in iter_rays(path, format=probe.format):
        if len(batch) == 0:
            continue
        n += len(batch)
        total += batch.total_flux()
        pos = batch.positions_mm()
        lo = np.minimum(lo, pos.min(axis=0))
        hi = np.maximum(hi, pos.max(axis=0))
        norm = np.sqrt(np.sum(batch.directions().astype(np.float64) ** 2, axis=1))
        norm_err = max(norm_err, float(np.max(np.abs(norm - 1.0))))
        wl = batch.wavelength_nm
        wl_min, wl_max = min(wl_min, float(wl.min())), max(wl_max, float(wl.max()))
        if not many:
            values, counts = np.unique(wl, return_counts=True)
            for v, c in zip(values.tolist(), counts.tolist(), strict=True):
                wl_counts[v] = wl_counts.get(v, 0) + c
            many = len(wl_counts) > _MAX_LISTED_WAVELENGTHS
    if many:
        edges = np.linspace(wl_min, wl_max, 21)
        hist = np.zeros(20, np.int64)
        for batch in iter_rays(path, format=probe.format):
            hist += np.histogram(batch.wavelength_nm, bins=edges)[0]
        wavelengths: Any = {"histogram_edges_nm": edges.tolist(), "counts": hist.tolist()}
    else:
        wavelengths = {f"{k:g}": v for k, v in sorted(wl_counts.items())}
    return {
        "path": str(path),
        "format": probe.format,
        "n_rays": n,
        "total_flux": total,
        "units": probe.units,
        "header": probe.header,
        "wavelengths_nm": wavelengths,
        "bbox_mm": {"min": lo.tolist() if n else None, "max": hi.tolist() if n else None},
        "direction_norm_max_error": norm_err,
        "sidecar": read_sidecar(path),
    }


def inspect_command(
    rayfile: Annotated[Path, typer.Argument(help="Ray file (.txt, .sdf, .dat, .tm25ray, .ray, .npy).")],
    format: Annotated[
        str | None, typer.Option("--format", help="tracepro | zemax | tm25 | lighttools | npy (default: recognised from the content).")
    ] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Describe a ray file: format, ray count, total flux, wavelengths, bounding box."""
    from specsource.cli._common import print_json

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
    print(f"sidecar     {'yes' if info['sidecar'] else 'no'}")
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
