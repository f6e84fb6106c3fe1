"""Fix a spectral job before any ray is drawn: pixel power, ray counts, bands.

See :mod:`specsource.sampling.spectral` for the sampler that consumes the plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from specsource.geometry import Scene, Target
from specsource.sampling.auto_bands import AutoBands, choose_bands
from specsource.sampling.bands import uniform_bands
from specsource.sampling.budget import allocate_rays
from specsource.sampling.geometric import projected_solid_angle
from specsource.sampling.options import BudgetOptions, SamplingOptions, WavelengthOptions
from specsource.sampling.spectral import SpectralPlan
from specsource.spectra.image_model import ImageModel

__all__ = ["PlanInfo", "plan_spectral"]

_MM2_TO_M2 = 1e-6
#: Pixels whose projected solid angle is computed at once (a few MB of temporaries).
_PSA_BLOCK = 1 << 18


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
        The upsampling report (gamut, unreachable colours); for measured spectra, the
        record of the file's spectra.
    notes
        What the planning decided (a wavelength range cut to the file's...).
    """

    power_W: float
    lit_pixels: int
    clipped_reflectance: int = 0
    auto: AutoBands | None = None
    upsample: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def _integrated_radiance(model: Any, lit: np.ndarray, range_nm: tuple[float, float]) -> np.ndarray:
    """``∫ L_p dλ`` over the range for the lit pixels (W·m⁻²·sr⁻¹).

    The model's own O(1)-per-pixel :meth:`integrated_radiance` where it has one
    (tables or closed forms, within 1e-4 of the reference; ``docs/spectral.md``),
    else :func:`_integrated_radiance_dense`.
    """
    if hasattr(model, "integrated_radiance"):
        return np.asarray(model.integrated_radiance(range_nm, index=lit), np.float64)
    return _integrated_radiance_dense(model, lit, range_nm)


def _integrated_radiance_dense(
    model: Any, lit: np.ndarray, range_nm: tuple[float, float]
) -> np.ndarray:
    """The reference: dense 1 nm spectra of every lit pixel, clipped at 0, trapezoid."""
    lo, hi = range_nm
    grid = np.linspace(lo, hi, round(hi - lo) + 1)
    out = np.empty(lit.size)
    step = 8192
    for a in range(0, lit.size, step):
        s = np.asarray(model.evaluate(grid, index=lit[a : a + step]), np.float64)
        out[a : a + step] = np.trapezoid(np.maximum(s, 0.0), grid, axis=1)
    return out


def plan_spectral(
    pixels: ImageModel,
    *,
    scene: Scene,
    target: Target,
    budget: BudgetOptions,
    wavelengths: WavelengthOptions,
    sampling: SamplingOptions,
    photometric: bool,
) -> tuple[SpectralPlan, PlanInfo]:
    """Measure pixel power, allocate rays and choose bands.

    Parameters
    ----------
    pixels
        The upsampled image (:func:`specsource.spectra.image_model.upsample_image`).
    scene, target
        Geometry (``scene`` sized for this image).
    budget, wavelengths, sampling
        The sampling stage's options.
    photometric
        Fluxes in lm.
    """
    from specsource.spectra._colorimetry import colorimetry

    ny, nx = pixels.shape
    model, flat, mask = pixels.model, pixels.rgb, pixels.mask
    measured = pixels.measured is not None
    notes: list[str] = []
    if measured:  # the file's spectra: lit where they carry power; the range within the file's
        lit = np.flatnonzero(mask.reshape(-1))
        wavelengths = _measured_range(wavelengths, model.range_nm, notes)
    else:
        lit = np.flatnonzero(mask.reshape(-1) & (flat.max(axis=1) > 0))
    if lit.size < 2**31:
        lit = lit.astype(np.int32)  # half the memory of the index of a 4K frame
    area_m2 = scene.pixel_area_mm2(nx, ny) * _MM2_TO_M2
    power = np.zeros(ny * nx)
    power[lit] = _integrated_radiance(model, lit, wavelengths.range_nm) * area_m2
    for a in range(0, lit.size, _PSA_BLOCK):  # pixel centres in blocks: bounded temporaries
        part = lit[a : a + _PSA_BLOCK]
        rows, cols = np.divmod(part, nx)
        half = np.full(part.size, 0.5)
        centres = scene.pixel_points_mm(nx, ny, rows, cols, half, half)
        power[part] *= projected_solid_angle(centres, scene, target)
    counts = allocate_rays(
        power.reshape(ny, nx),
        rays=budget.rays,
        rays_per_pixel=budget.mean_rays_per_pixel,
        min_rays_per_pixel=budget.min_rays_per_pixel,
    )
    auto = None
    if wavelengths.bands == "auto":
        auto = choose_bands(model, power, wavelengths.range_nm, wavelengths.tolerance)
        bands = auto.bands
    elif wavelengths.bands is None:
        bands = None
    else:
        bands = uniform_bands(int(wavelengths.bands), wavelengths.range_nm)
    target_xyz = None
    if bands is not None:
        cm = colorimetry(pixels.colourspace)
        if pixels.interpretation == "emission" and not measured:
            # The image's own colour: XYZ = M·rgb, scaled like the spectra (white: Y = Y_w / 683).
            target_xyz = (np.asarray(flat, np.float64) @ np.asarray(cm.rgb_to_xyz).T) * float(
                model.radiance_scale
            )
        else:
            target_xyz = np.zeros((nx * ny, 3))
            if hasattr(model, "xyz"):  # per-node tables or closed forms, O(1) a pixel
                target_xyz[lit] = model.xyz(index=lit)
            else:
                grid = np.asarray(cm.wavelengths_nm, np.float64)
                for a in range(0, lit.size, 8192):
                    sel = lit[a : a + 8192]
                    s = np.asarray(model.evaluate(grid, index=sel), np.float64)
                    target_xyz[sel] = s @ np.asarray(cm.cmfs, np.float64)  # 1 nm steps
    range_nm = (
        (float(bands.edges_nm[0]), float(bands.edges_nm[-1]))
        if bands is not None
        else wavelengths.range_nm
    )
    plan = SpectralPlan(
        counts=counts,
        model=model,
        target_xyz=target_xyz,
        range_nm=range_nm,
        bands=bands,
        sampler=sampling.sampler,
        photometric=photometric,
        pixel_area_m2=area_m2,
    )
    info = PlanInfo(
        power_W=float(power.sum()),
        lit_pixels=int(lit.size),
        clipped_reflectance=pixels.clipped_reflectance,
        auto=auto,
        upsample=pixels.report,
        notes=tuple(notes),
    )
    return plan, info


def _measured_range(
    wavelengths: WavelengthOptions, file_nm: tuple[float, float], notes: list[str]
) -> WavelengthOptions:
    """``--wavelength-range`` ∩ the file's range (a note when it is cut, an error when empty)."""
    from dataclasses import replace

    from specsource.errors import OptionError

    lo, hi = wavelengths.range_nm
    a, b = max(lo, file_nm[0]), min(hi, file_nm[1])
    if not b > a:
        raise OptionError(
            "--wavelength-range",
            f"{lo:g}-{hi:g} nm does not overlap the spectral image's {file_nm[0]:g}-{file_nm[1]:g} nm",
        )
    if (a, b) != (lo, hi):
        notes.append(
            f"--wavelength-range {lo:g}-{hi:g} nm cut to {a:g}-{b:g} nm, the spectral image's "
            "range (its spectra are not known outside it)"
        )
    return replace(wavelengths, range_nm=(a, b))
