"""Checks a job runs while planning: nothing lost, nothing misleading (docs/reliability.md).

* :func:`rgb3_code_values` — rgb3's code values of a float image under the ``--nan`` policy
  (the spectral mode applies it in :func:`specsource.colourspace.linearise`);
* :func:`geometry_warnings` — float32 positions that cannot resolve the target, and
  non-square pixels;
* :func:`check_spectral_plan`, :func:`check_rgb3_plan` — a plan of no ray (a black image,
  a budget too small, a target out of reach) is an :class:`~specsource.errors.EmptyOutputError`
  naming the cause, unless ``--allow-empty``;
* :func:`dropped_rays` — after writing: rays whose flux float32 cannot hold.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from specsource.errors import EmptyOutputError, ImageError, OptionError
from specsource.geometry import Scene, Target

__all__ = [
    "FLOAT32_TINY",
    "PIXEL_ASPECT_TOLERANCE",
    "POSITION_RESOLUTION",
    "check_rgb3_plan",
    "check_spectral_plan",
    "dropped_rays",
    "geometry_warnings",
    "rgb3_code_values",
]

#: The smallest normal float32 (1.18e-38): a ray flux below it loses its precision, and one
#: below about 1.4e-45 is written as 0 (and the writers drop zero-flux rays).
FLOAT32_TINY = float(np.finfo(np.float32).tiny)

#: Largest float32 spacing of the target's coordinates, as a fraction of its size.
POSITION_RESOLUTION = 1e-4

#: Largest relative difference between a pixel's width and height in the scene.
PIXEL_ASPECT_TOLERANCE = 1e-3

#: Most pixels :func:`check_rgb3_plan` evaluates the target's solid angle for.
_RGB3_SAMPLE = 1 << 16

_ALLOW = "pass --allow-empty to write it anyway"


def rgb3_code_values(image: Any, nan: str) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
    """The 8-bit code values and alpha rgb3 reads, NaN/Inf handled by the ``--nan`` policy.

    Parameters
    ----------
    image : specsource.imaging.image.Image
        The decoded image.
    nan
        ``"error"``: a float image holding NaN or Inf (colour or alpha) is refused, naming
        the file, the count and the first such pixel; ``"zero"``: those samples become 0.

    Returns
    -------
    code : (H, W, 3) ndarray of uint8
    alpha : (H, W) ndarray of float32, or None
    notes : list of str
        What the policy did (one line each).

    Raises
    ------
    OptionError
        (``--nan``) an unknown policy.
    ImageError
        NaN or Inf under ``nan="error"``.
    """
    if nan not in ("error", "zero"):
        raise OptionError("--nan", f"unknown policy {nan!r}; expected one of error, zero")
    notes: list[str] = []
    if image.is_float:
        bad = ~np.isfinite(image.colour_channels()).all(axis=2)
        a = image.alpha_index
        if a is not None:
            bad |= ~np.isfinite(image.pixels[..., a])
        n = int(np.count_nonzero(bad))
        if n and nan == "error":
            row, col = (int(v[0]) for v in np.nonzero(bad))
            raise ImageError(
                image.path,
                f"{n} {'pixels hold' if n != 1 else 'pixel holds'} NaN or Inf "
                f"(first at row {row}, column {col}); pass --nan zero to set them to 0",
            )
        if n:
            pixels = np.where(np.isfinite(image.pixels), image.pixels, 0).astype(image.pixels.dtype)
            image = dataclasses.replace(image, pixels=pixels)
            notes.append(f"{n} pixels held NaN or Inf; set to 0 (--nan zero)")
    return image.code_values_8bit(), image.alpha(), notes


def geometry_warnings(scene: Scene, target: Target, width_px: int, height_px: int) -> list[str]:
    """What the geometry will get wrong without saying so: one line each.

    * float32 positions cannot resolve the target: the float32 spacing of its largest
      coordinate exceeds :data:`POSITION_RESOLUTION` of its size (rays are recorded on the
      target, in float32);
    * non-square pixels: the scene's width-to-height ratio differs from the image's by more
      than :data:`PIXEL_ASPECT_TOLERANCE` (relative).

    Parameters
    ----------
    scene
        The scene of the whole image.
    target
        The target.
    width_px, height_px
        The image size in pixels.
    """
    out: list[str] = []
    centre = np.abs(np.asarray(target.center_mm, np.float64))
    reach = max(float(centre[k]) + target.extent_along(np.eye(3)[k]) for k in range(3))
    if target.shape == "circle":
        size = 2.0 * float(target.radius_mm)  # type: ignore[arg-type]
    else:
        size = min(float(target.width_mm), float(target.height_mm))  # type: ignore[arg-type]
    step = float(np.spacing(np.float32(reach)))
    if step > POSITION_RESOLUTION * size:
        if float(np.spacing(np.float32(size))) > POSITION_RESOLUTION * size:
            fix = "make the target larger"  # no recentring helps a target this small
        else:
            fix = (
                "recentre the coordinates: move --scene-origin and --target-center together so "
                "that the target is near 0"
            )
        out.append(
            f"float32 positions cannot resolve the target: its coordinates reach {reach:.6g} mm, "
            f"where float32 values are {step:.3g} mm apart ({step / size:.2g} of its {size:g} mm "
            f"size: at most {min(math.ceil(size / step), 1 << 24) + 1} distinct values across it); "
            f"{fix}"
        )
    pw, ph = scene.width_mm / width_px, scene.height_mm / height_px
    if abs(pw / ph - 1.0) > PIXEL_ASPECT_TOLERANCE:
        out.append(
            f"non-square pixels: the scene is {scene.width_mm:g} x {scene.height_mm:g} mm but the "
            f"image {width_px} x {height_px} pixels, so each pixel is {pw:.4g} x {ph:.4g} mm "
            f"(aspect {pw / ph:.4g}); give only --scene-width or --scene-height for square pixels"
        )
    return out


def _where(scene: Scene, target: Target) -> str:
    d = abs(target.check_one_side_of(scene))
    return f"scene {scene.width_mm:.5g} x {scene.height_mm:.5g} mm, {d:.5g} mm from the target"


def _out_of_reach(what: str, scene: Scene, target: Target) -> EmptyOutputError:
    return EmptyOutputError(
        "out-of-reach",
        f"no ray reaches the target: {what} ({_where(scene, target)}); make the scene smaller "
        "or nearer or the target larger (or pass --allow-empty)",
    )


def _no_lit_pixel(path: str, n_pixels: int, cropped: bool) -> EmptyOutputError:
    where = " of the crop" if cropped else ""
    return EmptyOutputError(
        "black",
        f"{path}: no lit pixel: all {n_pixels} pixels{where} are black or fully transparent, so "
        f"the ray file would hold no ray; {_ALLOW}",
    )


def check_spectral_plan(
    counts: np.ndarray,
    info: Any,
    *,
    budget: Any,
    scene: Scene,
    target: Target,
    path: str,
    cropped: bool,
    units: str,
) -> None:
    """Refuse a spectral plan whose file would hold no ray, naming the cause.

    Parameters
    ----------
    counts : (H, W) ndarray of int
        Rays per pixel.
    info : specsource.sampling.spectral_plan.PlanInfo
        The planned power and lit pixels.
    budget : specsource.sampling.options.BudgetOptions
        The budget asked for.
    scene, target
        The geometry (for the message).
    path
        The image file (for the message).
    cropped
        Whether ``--crop`` selected the pixels.
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm).

    Raises
    ------
    EmptyOutputError
        No lit pixel (``cause="black"``), a ``--rays-per-pixel`` that rounds to no ray
        (``"budget"``), or no power through the target or a flux per ray that float32
        cannot hold (``"out-of-reach"``).
    """
    n_rays = int(np.sum(counts))
    unit = "lm" if units == "photometric" else "W"
    lit = int(info.lit_pixels)
    if n_rays == 0:
        if lit == 0:
            raise _no_lit_pixel(path, int(np.size(counts)), cropped)
        if not info.power_W > 0:
            raise _out_of_reach(
                f"the {lit} lit pixels' power through it is 0 {unit}", scene, target
            )
        m = budget.mean_rays_per_pixel
        if m is not None:
            raise EmptyOutputError(
                "budget",
                f"--rays-per-pixel: {m:g} gives 0 rays for {lit} lit pixels; expected at least "
                f"{1.0 / lit:.3g} (1 ray), or {_ALLOW}",
            )
        raise EmptyOutputError(
            "budget", f"--rays: the budget gives 0 rays; {_ALLOW}"
        )  # pragma: no cover
    per_ray = float(info.power_W) / n_rays
    if per_ray < FLOAT32_TINY:
        raise _out_of_reach(
            f"a ray would carry {per_ray:.3g} {unit} on average, below float32's smallest normal "
            f"{FLOAT32_TINY:.3g}",
            scene,
            target,
        )


def check_rgb3_plan(
    plan: Any,
    code: np.ndarray,
    alpha: np.ndarray | None,
    *,
    scene: Scene,
    target: Target,
    path: str,
    cropped: bool,
) -> None:
    """Refuse an rgb3 plan whose file would hold no ray, naming the cause.

    The expected flux of a ray of pixel ``p`` and channel ``c`` is
    ``w_c·L(C) · F_p / (π N)`` (``F_p`` the target's projected solid angle from the pixel
    centre, evaluated on at most 65,536 pixels).

    Parameters
    ----------
    plan : specsource.sampling.rgb3.Rgb3Plan
        Counts and radiances.
    code : (H, W, 3) ndarray of uint8
        The code values planned.
    alpha : (H, W) ndarray, optional
        Their alpha.
    scene, target, path, cropped
        As :func:`check_spectral_plan`.

    Raises
    ------
    EmptyOutputError
        No lit pixel (``"black"``), no channel with a positive flux (``"budget"``: the
        ``--weights`` and ``--luminance-*`` options), or a flux per ray that float32 cannot
        hold (``"out-of-reach"``).
    """
    from specsource.sampling.geometric import pixel_projected_solid_angle
    from specsource.sampling.rgb3 import ray_coefficient_max

    counts = np.asarray(plan.counts)
    if int(counts.sum()) == 0:
        lit = np.asarray(code).max(axis=2) > 0
        if alpha is not None:
            lit &= np.asarray(alpha) > 0
        if not lit.any():
            raise _no_lit_pixel(path, int(lit.size), cropped)
        raise EmptyOutputError(
            "budget",
            f"no channel of the {int(lit.sum())} lit pixels has a positive flux w_c·L(C) (see "
            f"--weights, --luminance-scale and --luminance-offset), so the ray file would hold "
            f"no ray; {_ALLOW}",
        )
    ny, nx = counts.shape[:2]
    per_ray = ray_coefficient_max(plan)  # w_c·L(C)/(π N), the pixel's largest
    pixels = np.flatnonzero(per_ray.reshape(-1) > 0)
    if pixels.size > _RGB3_SAMPLE:
        pixels = pixels[:: -(-pixels.size // _RGB3_SAMPLE)]
    psa = pixel_projected_solid_angle(scene, target, nx, ny, pixels)
    largest = float(np.max(per_ray.reshape(-1)[pixels] * psa))
    if largest < FLOAT32_TINY:
        raise _out_of_reach(
            f"a ray would carry at most {largest:.3g} W, below float32's smallest normal "
            f"{FLOAT32_TINY:.3g}",
            scene,
            target,
        )


def dropped_rays(planned: int, written: int, output: object, *, allow_empty: bool) -> str | None:
    """After writing: the note for rays the writer dropped as zero-flux (float32 underflow).

    Parameters
    ----------
    planned
        Rays generated.
    written
        Rays the writer kept.
    output
        The ray file (for the message).
    allow_empty
        ``--allow-empty``.

    Returns
    -------
    str or None
        The note, or None when no ray was dropped.

    Raises
    ------
    EmptyOutputError
        (``"out-of-reach"``) every ray was dropped, without ``allow_empty``.
    """
    dropped = planned - written
    if dropped <= 0:
        return None
    what = f"{dropped} of {planned} rays carried a flux too small for float32 (0 once written) and were dropped"
    if written == 0 and not allow_empty:
        raise EmptyOutputError("out-of-reach", f"{output}: {what}, leaving no ray; {_ALLOW}")
    return f"{what}; {output} holds {written} rays"
