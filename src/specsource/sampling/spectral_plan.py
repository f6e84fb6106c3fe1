"""Fix a spectral job before any ray is drawn: pixel power, ray counts, bands.

See :mod:`specsource.sampling.spectral` for the sampler that consumes the plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.geometry import Scene, Target
from specsource.parallel.threads import map_ranges
from specsource.sampling.auto_bands import AutoBands, choose_bands
from specsource.sampling.bands import uniform_bands
from specsource.sampling.budget import allocate_rays
from specsource.sampling.geometric import pixel_power
from specsource.sampling.options import BudgetOptions, SamplingOptions, WavelengthOptions
from specsource.sampling.spectral import SpectralPlan
from specsource.spectra.image_model import ImageModel

__all__ = ["PlanInfo", "lit_pixels", "plan_spectral"]

_MM2_TO_M2 = 1e-6
#: Pixels per thread task of :func:`lit_pixels`.
_BLOCK = 1 << 18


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
        lit = lit_pixels(mask)
        wavelengths = _measured_range(wavelengths, model.range_nm, notes)
    else:
        lit = lit_pixels(mask, flat)
    area_m2 = scene.pixel_area_mm2(nx, ny) * _MM2_TO_M2
    power = np.zeros(ny * nx)  # P_p = (∫ L_p dλ · A_p) · F_p, one compiled pass
    radiance = _integrated_radiance(model, lit, wavelengths.range_nm)
    pixel_power(scene, target, nx, ny, lit, radiance, area_m2, power)
    del radiance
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


def lit_pixels(mask: np.ndarray, rgb: np.ndarray | None = None) -> np.ndarray:
    """Flat indices of the pixels that emit: in ``mask`` and, given ``rgb``, with a
    component above 0 (a pixel holding NaN does not emit).

    ``np.flatnonzero(mask.reshape(-1) & (rgb.max(axis=1) > 0))`` in two compiled passes
    (count, then fill) without the ``(N,)`` temporaries; int32 (half the memory of the
    index of a 4K frame) where the image has fewer than 2³¹ pixels.

    Parameters
    ----------
    mask : (H, W) or (N,) ndarray of bool
    rgb : (N, 3) ndarray of float, optional

    Returns
    -------
    (L,) ndarray of int32 or int64, ascending
    """
    m = np.ascontiguousarray(mask, np.bool_).reshape(-1)
    use_rgb = rgb is not None
    c = np.zeros((1, 3), np.float32) if rgb is None else np.asarray(rgb)
    if use_rgb and c.shape != (m.size, 3):
        raise ValueError(f"lit_pixels: rgb of shape {c.shape} for {m.size} pixels")
    counts = map_ranges(lambda a, b: _lit_count(m, c, use_rgb, a, b), m.size, _BLOCK)
    starts = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=starts[1:])
    out = np.empty(int(starts[-1]), np.int32 if m.size < 2**31 else np.int64)
    map_ranges(
        lambda a, b: _lit_fill(m, c, use_rgb, out, int(starts[a // _BLOCK]), a, b), m.size, _BLOCK
    )
    return out


@nb.njit(cache=True, nogil=True, inline="always")
def _emits(mask, rgb, use_rgb, i):  # pragma: no cover - compiled
    """``mask[i]`` and, with ``rgb``, ``max(rgb[i]) > 0`` (NaN propagating, as ``np.max``)."""
    if not mask[i]:
        return False
    if not use_rgb:
        return True
    r0 = rgb[i, 0]
    r1 = rgb[i, 1]
    r2 = rgb[i, 2]
    if r0 != r0 or r1 != r1 or r2 != r2:
        return False
    return r0 > 0 or r1 > 0 or r2 > 0


@nb.njit(cache=True, nogil=True)
def _lit_count(mask, rgb, use_rgb, start, stop):  # pragma: no cover - compiled
    """Pixels ``start:stop`` that emit."""
    c = 0
    for i in range(start, stop):
        c += _emits(mask, rgb, use_rgb, i)
    return c


@nb.njit(cache=True, nogil=True)
def _lit_fill(mask, rgb, use_rgb, out, k, start, stop):  # pragma: no cover - compiled
    """The pixels ``start:stop`` that emit, ascending, into ``out[k:]``."""
    for i in range(start, stop):
        if _emits(mask, rgb, use_rgb, i):
            out[k] = i
            k += 1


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
