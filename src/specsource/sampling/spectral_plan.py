"""Fix a spectral job before any ray is drawn: spectra, power, ray counts, bands.

See :mod:`specsource.sampling.spectral` for the sampler that consumes the plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from specsource.config import SpectralOptions
from specsource.errors import OptionError
from specsource.geometry import Scene, Target
from specsource.sampling.auto_bands import AutoBands, choose_bands
from specsource.sampling.bands import uniform_bands
from specsource.sampling.budget import allocate_rays
from specsource.sampling.geometric import projected_solid_angle
from specsource.sampling.spectral import SpectralPlan

__all__ = ["PlanInfo", "plan_spectral"]

_MM2_TO_M2 = 1e-6


@dataclass(frozen=True)
class PlanInfo:
    """What the planning found, for the user and the sidecar.

    Attributes
    ----------
    power_W
        Expected total power through the target (``Σ_p P_p``), W.
    lit_pixels
        Pixels that emit.
    clipped_reflectance
        Reflectance interpretation: pixels with a component above 1 (clipped).
    auto
        What ``--bands auto`` chose, if asked.
    upsample
        The upsampling report (gamut, unreachable colours).
    """

    power_W: float
    lit_pixels: int
    clipped_reflectance: int = 0
    auto: AutoBands | None = None
    upsample: dict[str, Any] = field(default_factory=dict)


def _integrated_radiance(model: Any, lit: np.ndarray, range_nm: tuple[float, float]) -> np.ndarray:
    """``∫ L_p dλ`` over the range for the lit pixels (W·m⁻²·sr⁻¹), 1 nm trapezoid."""
    lo, hi = range_nm
    grid = np.linspace(lo, hi, round(hi - lo) + 1)
    out = np.empty(lit.size)
    step = 8192
    for a in range(0, lit.size, step):
        s = np.asarray(model.evaluate(grid, index=lit[a : a + step]), np.float64)
        out[a : a + step] = np.trapezoid(np.maximum(s, 0.0), grid, axis=1)
    return out


def plan_spectral(
    rgb: np.ndarray,
    mask: np.ndarray,
    *,
    working_space: str,
    white_luminance_cd_m2: float,
    scene: Scene,
    target: Target,
    options: SpectralOptions,
    photometric: bool,
) -> tuple[SpectralPlan, PlanInfo]:
    """Upsample, measure pixel power, allocate rays and choose bands.

    Parameters
    ----------
    rgb : (H, W, 3) ndarray
        Linear working-space RGB (alpha applied), RGB 1.0 = ``white_luminance_cd_m2``.
    mask : (H, W) ndarray of bool
        Pixels that emit.
    working_space
        The colour space of ``rgb``.
    white_luminance_cd_m2
        Luminance of RGB (1, 1, 1), cd/m².
    scene, target
        Geometry (``scene`` sized for this image).
    options
        The spectral options.
    photometric
        Fluxes in lm.
    """
    from specsource.spectra import upsample_coefficients
    from specsource.spectra._colorimetry import colorimetry, resolve_colourspace

    ny, nx = mask.shape
    flat = np.asarray(rgb, np.float64).reshape(-1, 3).copy()
    flat[~mask.reshape(-1)] = 0.0
    clipped = 0
    kwargs: dict[str, Any] = {}
    if options.refine:
        kwargs["refine"] = options.refine
    if options.interpretation == "reflectance":
        over = flat > 1.0
        clipped = int(np.count_nonzero(over.any(axis=1)))
        flat = np.minimum(flat, 1.0)
        kwargs["illuminant"] = options.illuminant or "D65"
    try:
        space = resolve_colourspace(working_space)
    except (ValueError, KeyError, OptionError):
        raise OptionError(
            "--working-space", f"{working_space!r} has no spectral model; use sRGB, Rec.2020, ACEScg or Display P3"
        ) from None
    model = upsample_coefficients(
        flat,
        options.method,
        colourspace=space,
        mode=options.interpretation,
        white_luminance_cd_m2=white_luminance_cd_m2,
        **kwargs,
    )
    lit = np.flatnonzero(mask.reshape(-1) & (flat.max(axis=1) > 0))
    area_m2 = scene.pixel_area_mm2(nx, ny) * _MM2_TO_M2
    radiance = _integrated_radiance(model, lit, options.wavelength_range_nm)
    rows, cols = np.divmod(lit, nx)
    half = np.full(lit.size, 0.5)
    centres = scene.pixel_points_mm(nx, ny, rows, cols, half, half)
    psa = projected_solid_angle(centres, scene, target)
    power = np.zeros(ny * nx)
    power[lit] = radiance * area_m2 * psa
    counts = allocate_rays(
        power.reshape(ny, nx),
        rays=options.rays,
        rays_per_pixel=options.mean_rays_per_pixel,
        min_rays_per_pixel=options.min_rays_per_pixel,
    )
    auto = None
    if options.bands == "auto":
        auto = choose_bands(model, power, options.wavelength_range_nm, options.tolerance)
        bands = auto.bands
    elif options.bands is None:
        bands = None
    else:
        bands = uniform_bands(int(options.bands), options.wavelength_range_nm)
    target_xyz = None
    if bands is not None:
        cm = colorimetry(space)
        if options.interpretation == "emission":
            # The image's own colour: XYZ = M·rgb, scaled like the spectra (white: Y = Y_w / 683).
            target_xyz = flat @ np.asarray(cm.rgb_to_xyz).T * float(model.radiance_scale)
        else:
            target_xyz = np.zeros((flat.shape[0], 3))
            grid = np.asarray(cm.wavelengths_nm, np.float64)
            for a in range(0, lit.size, 8192):
                sel = lit[a : a + 8192]
                s = np.asarray(model.evaluate(grid, index=sel), np.float64)
                target_xyz[sel] = s @ np.asarray(cm.cmfs, np.float64)  # 1 nm steps
    plan = SpectralPlan(
        counts=counts,
        model=model,
        target_xyz=target_xyz,
        range_nm=(float(bands.edges_nm[0]), float(bands.edges_nm[-1])) if bands is not None else options.wavelength_range_nm,
        bands=bands,
        sampler=options.sampler,
        photometric=photometric,
        pixel_area_m2=area_m2,
    )
    report = getattr(model, "report", None)
    info = PlanInfo(
        power_W=float(power.sum()),
        lit_pixels=int(lit.size),
        clipped_reflectance=clipped,
        auto=auto,
        upsample=report.as_dict() if report is not None and hasattr(report, "as_dict") else {},
    )
    return plan, info
