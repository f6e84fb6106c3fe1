"""What a ray file holds (``specsource inspect``): :func:`ray_file_info`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAX_LISTED_WAVELENGTHS", "ray_file_info"]

#: More distinct wavelengths than this are summarised as a histogram.
MAX_LISTED_WAVELENGTHS = 64


def ray_file_info(path: str | Path, *, format: str | None = None) -> dict[str, Any]:
    """Read a ray file in chunks and summarise it, as a JSON-friendly mapping.

    Parameters
    ----------
    path
        Ray file (TracePro ``.txt``, Zemax ``.sdf``/``.dat``, ``.tm25ray``, LightTools
        ``.ray``, native ``.npy``).
    format
        ``"tracepro"``, ``"zemax"``, ``"tm25"``, ``"lighttools"`` or ``"npy"``: read the
        file as this format, and fail (:class:`~specsource.errors.RayFileError`) when
        its content is another format's; default: recognised from the content.

    Returns
    -------
    dict
        ``path``; ``format``; ``n_rays``; ``total_flux`` (sum of the ray fluxes);
        ``units`` (``"radiometric"`` or ``"photometric"``); ``header`` (the file's own
        header fields); ``wavelengths_nm`` (ray count per distinct wavelength, keyed
        ``"550"``, or ``histogram_edges_nm`` and ``counts`` of a 20-bin histogram when there
        are more than :data:`MAX_LISTED_WAVELENGTHS`); ``bbox_mm`` (``min`` and ``max`` of
        x, y, z, None for an empty file); ``direction_norm_max_error``; ``sidecar`` (the
        JSON provenance record beside the file, or None when there is none or it does
        not match the file's name, size and SHA-256); ``sidecar_path`` (the sidecar
        file found, used or not, or None); ``sidecar_note`` (one line: why it was
        ignored, or that it is used unverified; None otherwise).

    Raises
    ------
    SpecsourceError
        For a missing, unrecognised or corrupt file, or (with ``format``) a file that
        is not in that format.

    Examples
    --------
    >>> info = ray_file_info("scene.sdf")  # doctest: +SKIP
    >>> info["n_rays"], info["total_flux"], info["wavelengths_nm"]  # doctest: +SKIP
    """
    from specsource.formats import iter_rays, probe_rays

    probe = probe_rays(path, format=format, strict=format is not None)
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
            many = len(wl_counts) > MAX_LISTED_WAVELENGTHS
    wavelengths: dict[str, Any]
    if many:
        edges = np.linspace(wl_min, wl_max, 21)
        hist = np.zeros(20, np.int64)
        for batch in iter_rays(path, format=probe.format):
            hist += np.histogram(batch.wavelength_nm, bins=edges)[0]
        wavelengths = {"histogram_edges_nm": edges.tolist(), "counts": hist.tolist()}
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
        "sidecar": probe.metadata,
        "sidecar_path": None if probe.sidecar is None else str(probe.sidecar),
        "sidecar_note": probe.sidecar_note,
    }
