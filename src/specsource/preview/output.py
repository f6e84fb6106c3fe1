"""Write a :class:`~specsource.preview.renderer.RenderResult` as a PNG and a spectral EXR."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from specsource.preview.colour import SRGB_FROM_XYZ, write_png
from specsource.preview.exr import write_spectral_exr
from specsource.preview.renderer import RenderResult

__all__ = ["RenderOutputs", "write_render_outputs"]


@dataclass(frozen=True)
class RenderOutputs:
    """What :func:`write_render_outputs` wrote.

    Attributes
    ----------
    png
        The sRGB picture, or None.
    exr
        The spectral EXR, or None.
    exposure_ev
        Exposure of the picture (auto or given).
    """

    png: Path | None
    exr: Path | None
    exposure_ev: float


def write_render_outputs(
    result: RenderResult,
    png: str | os.PathLike[str] | None = None,
    *,
    exr: str | os.PathLike[str] | None = None,
    exposure_ev: float | None = None,
) -> RenderOutputs:
    """Write the picture (8-bit sRGB PNG) and/or the per-band irradiance (EXR).

    Parameters
    ----------
    result
        A render; for ``exr`` it must have been made with ``spectral=True``.
    png
        PNG path, or None.
    exr
        EXR path, or None.  Channels ``S0.<λ>nm`` hold band irradiance (W·m⁻²), ``R, G, B``
        the exposed linear sRGB picture.
    exposure_ev
        ``EV`` (None: auto exposure, :func:`~specsource.preview.colour.auto_exposure_ev`).

    Returns
    -------
    RenderOutputs
    """
    image, ev = result.srgb8(exposure_ev)
    png_path = write_png(png, image) if png is not None else None
    exr_path = None
    if exr is not None:
        if result.band_irradiance is None:
            raise ValueError("exr: render with spectral=True to keep the per-band images")
        rgb = np.clip((result.xyz @ SRGB_FROM_XYZ.T) * 2.0**ev, 0.0, None)
        attributes: dict[str, object] = {
            "EV": float(ev),
            "specsourceSystem": str(result.system.get("name")),
            "specsourceQuantity": "band irradiance on the image plane, W.m^-2 per band",
            "specsourcePixelSizeMm": f"{result.grid.pixel_width_mm:.9g} {result.grid.pixel_height_mm:.9g}",
        }
        if result.band_edges_nm is not None:
            attributes["specsourceBandEdgesNm"] = " ".join(f"{v:g}" for v in result.band_edges_nm)
        exr_path = write_spectral_exr(
            exr, result.band_irradiance, result.band_wavelengths_nm, rgb=rgb, attributes=attributes
        )
    return RenderOutputs(png_path, exr_path, ev)
