"""What a round trip should give: the true colour, the manual's three-line colour, the
infinite-ray limit of a setting, and the render brought to the same units.

Units.  Every colour here is a CIE 1931 2° tristimulus value normalised so that the
reference white has ``Y = 1``:

* **true colour** of a pixel: ``XYZ = M·rgb`` with ``rgb`` the sRGB-decoded code values
  (IEC 61966-2-1) and ``M`` specsource's sRGB matrix (white: the integrated D65, ``Y = 1``);
* **rgb3 colour** ("what the manual's three lines make of it"): the rgb3 source gives
  channel ``c`` the flux ``w_c·L(C_c)·G/π`` at ``λ_c`` (DESIGN §4), so its pixel's colour is
  ``Σ_c w_c·L(C_c)·x̄ȳz̄(λ_c)``, divided by the same sum for code value 255 in every
  channel (its white, ``Y = 1``);
* **the render** (ideal lens, ``grid="source"``): the tristimulus irradiance ``E_p`` of the
  image of pixel ``p`` times the image pixel area ``a`` gives the flux ``Φ_p``; a spectral
  source sends ``Φ_p = XYZ_p·A_p·Ḡ_p`` (``XYZ_p`` of the pixel's radiance, ``A_p`` its area in
  m², ``Ḡ_p`` the mean geometric weight ``G = cos θ·cos θ_a·A_a/r²`` of its rays, whose
  expectation ``F_p`` is the target's projected solid angle averaged over the pixel), so
  ``Φ_p / (A_p·F_p·k)`` with ``k`` the model's radiance scale (``Y_w/683``) is the colour in
  white-``Y = 1`` units; an rgb3 source sends ``Σ_c w_c·L(C_c)·Ḡ_p/π·x̄ȳz̄(λ_c)``, divided by
  ``F_p/π`` and its white's ``Y``;
* **infinite-ray limit** of a setting: the expectation of the render — rgb3: its colour
  above; continuous: ``∫ L_p·x̄ȳz̄ dλ`` over the wavelength range (the estimator is
  unbiased); bands: ``Σ_b w_b·x̄ȳz̄(λ_b)`` with ``w`` the colour-matched band weights of the
  pixel's band powers (exactly the pixel's XYZ where the bands can reach it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from specsource.geometry import Scene, Target

__all__ = [
    "decode_srgb",
    "mean_projected_solid_angle",
    "render_colour",
    "rgb3_colour",
    "spectral_limit",
    "true_colour",
    "white_xyz",
]

_MM2_TO_M2 = 1e-6
_LIMIT_STEP_NM = 0.5
_CHUNK = 4096


def decode_srgb(code: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """8-bit sRGB code values → linear sRGB (IEC 61966-2-1)."""
    c = np.asarray(code, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def white_xyz() -> np.ndarray:
    """The reference white of the true colour (integrated D65, ``Y = 1``)."""
    from specsource.spectra._colorimetry import colorimetry

    return np.asarray(colorimetry("sRGB").white_XYZ, np.float64)


def true_colour(code: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The colour each pixel of an 8-bit sRGB image means, ``(..., 3)`` XYZ (white ``Y = 1``)."""
    from specsource.spectra._colorimetry import colorimetry

    m = np.asarray(colorimetry("sRGB").rgb_to_xyz, np.float64)
    return decode_srgb(code) @ m.T


def rgb3_colour(
    code: npt.ArrayLike, options: Any
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """The colour of the manual's three lines, and their white (``Y = 1``).

    Parameters
    ----------
    code : (H, W, 3) array_like
        8-bit code values.
    options : specsource.config.Rgb3Options
        Wavelengths, weights and luminance mapping.

    Returns
    -------
    colour : (H, W, 3) ndarray
        ``Σ_c w_c·L(C_c)·x̄ȳz̄(λ_c) / Y_white``.
    white : (3,) ndarray
        The same for code value 255 in every channel.
    white_y : float
        ``Σ_c w_c·L(255)·ȳ(λ_c)``, the white's ``Y`` before normalisation.
    """
    from specsource.preview.colour import cmfs_at
    from specsource.sampling.rgb3 import luminance

    cmf = cmfs_at(np.asarray(options.wavelengths_nm, np.float64))  # (3 channels, 3)
    w = np.asarray(options.weights, np.float64)
    c = np.asarray(code)
    radiance = np.where(c > 0, luminance(c, options), 0.0) * w  # no rays for C = 0
    white = (luminance(np.full(3, 255), options) * w) @ cmf
    return radiance @ cmf / white[1], white / white[1], float(white[1])


def mean_projected_solid_angle(
    scene: Scene, target: Target, nx: int, ny: int
) -> npt.NDArray[np.float64]:
    """``F_p``: the target's projected solid angle averaged over each pixel, ``(ny, nx)`` sr.

    Gauss–Legendre (2 × 2 points) in the pixel of
    :func:`specsource.sampling.geometric.projected_solid_angle` — the expectation of the
    geometric weight ``G`` of a ray with uniform points in the pixel and on the target.
    """
    from specsource.sampling.geometric import projected_solid_angle

    g, w = np.polynomial.legendre.leggauss(2)
    t, wt = 0.5 * (g + 1.0), 0.5 * w
    rows, cols = np.divmod(np.arange(nx * ny), nx)
    out = np.zeros(nx * ny)
    for a, wa in zip(t, wt, strict=True):
        for b, wb in zip(t, wt, strict=True):
            pts = scene.pixel_points_mm(
                nx, ny, rows, cols, np.full(rows.size, a), np.full(rows.size, b)
            )
            out += wa * wb * projected_solid_angle(pts, scene, target)
    return out.reshape(ny, nx)


def render_colour(
    render_xyz: npt.ArrayLike,
    image_pixel_area_m2: float,
    projected_solid_angle_sr: npt.ArrayLike,
    *,
    scene_pixel_area_m2: float | None = None,
    radiance_scale: float | None = None,
    rgb3_white_y: float | None = None,
) -> np.ndarray:
    """The render in the colour units of the references (white ``Y = 1``).

    Parameters
    ----------
    render_xyz : (H, W, 3) array_like
        Tristimulus irradiance of the ideal-lens render on the source grid (W·m⁻²).
    image_pixel_area_m2
        Area of an image pixel, m².
    projected_solid_angle_sr : (H, W) array_like
        ``F_p`` (:func:`mean_projected_solid_angle`).
    scene_pixel_area_m2, radiance_scale
        Spectral sources: ``A_p`` (m²) and the model's radiance scale.
    rgb3_white_y
        rgb3 sources instead: the ``Y`` of their white per unit ``G/π``
        (``Σ_c w_c·L(255)·ȳ(λ_c)``).
    """
    flux = np.asarray(render_xyz, np.float64) * image_pixel_area_m2
    f = np.asarray(projected_solid_angle_sr, np.float64)[..., None]
    if rgb3_white_y is not None:
        return flux * math.pi / (f * rgb3_white_y)
    if scene_pixel_area_m2 is None or radiance_scale is None:
        raise ValueError(
            "render_colour: give scene_pixel_area_m2 and radiance_scale, or rgb3_white_y"
        )
    return flux / (f * scene_pixel_area_m2 * radiance_scale)


def spectral_limit(plan: Any) -> np.ndarray:
    """The infinite-ray limit of a spectral plan's colours, ``(H, W, 3)`` (white ``Y = 1``).

    Parameters
    ----------
    plan : specsource.sampling.spectral.SpectralPlan
        From :func:`specsource.sampling.spectral_plan.plan_spectral`.
    """
    from specsource.preview.colour import cmfs_at
    from specsource.sampling.bands import xyz_matched_weights

    ny, nx = plan.counts.shape
    n = nx * ny
    model = plan.model
    out = np.zeros((n, 3))
    if plan.bands is None:
        lo, hi = plan.range_nm
        grid = np.linspace(lo, hi, round((hi - lo) / _LIMIT_STEP_NM) + 1)
        quad = np.full(grid.size, grid[1] - grid[0])
        quad[[0, -1]] *= 0.5
        weights = quad[:, None] * cmfs_at(grid)
        for a in range(0, n, _CHUNK):
            s = np.asarray(model.evaluate(grid, index=np.arange(a, min(n, a + _CHUNK))), np.float64)
            out[a : a + _CHUNK] = np.maximum(s, 0.0) @ weights
    else:
        grid = plan.grid_nm
        integrate = plan.bands.integration_matrix(grid)
        cmf_c = cmfs_at(plan.bands.centres_nm)
        for a in range(0, n, _CHUNK):
            idx = np.arange(a, min(n, a + _CHUNK))
            s = np.maximum(np.asarray(model.evaluate(grid, index=idx), np.float64), 0.0)
            w, _ = xyz_matched_weights(s @ integrate.T, plan.target_xyz[idx], cmf_c)
            out[idx] = w @ cmf_c
    return (out / float(model.radiance_scale)).reshape(ny, nx, 3)
