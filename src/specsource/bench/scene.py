"""The bench's scene, made in code (nothing downloaded): natural and saturated colours.

A 6 × 5 grid of uniform square patches, written as an 8-bit sRGB PNG:

* rows 1–4: the 24 patches of the X-Rite ColorChecker, each the colour of colour-science's
  measured reflectance ("ColorChecker N Ohta") under CIE D65 (CIE 1931 2°, 5 nm,
  380–780 nm), as linear sRGB clipped to [0, 1] — the natural colours;
* row 5: the sRGB primaries and secondaries at full code value (red, green, blue, cyan,
  magenta, yellow) — the most saturated colours an 8-bit sRGB image holds.

The geometry is the manual's example (a scene 3000 mm wide at 10 m, a target of radius
50 mm at z = 8 mm), with the scene's up vector (0, −1, 0) so that an imaging lens shows
the picture upright and a round trip compares pixel by pixel.  For the prism, a white
horizontal slit (:func:`specsource.preview.studies.slit_image`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "COLORCHECKER",
    "GEOMETRY_OPTIONS",
    "SATURATED",
    "SLIT_GEOMETRY_OPTIONS",
    "SLIT_SIZE_PX",
    "colorchecker_linear_srgb",
    "colorchecker_reflectances",
    "patch_names",
    "scene_code_values",
    "write_scene",
    "write_slit",
]

#: colour-science's measured ColorChecker reflectances used as the natural colours.
COLORCHECKER = "ColorChecker N Ohta"

#: Saturated patches (linear sRGB): primaries and secondaries.
SATURATED: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.0, 0.0),
    "green": (0.0, 1.0, 0.0),
    "blue": (0.0, 0.0, 1.0),
    "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0),
    "yellow": (1.0, 1.0, 0.0),
}

#: convert() options of the bench geometry (the manual's example, picture upright).
GEOMETRY_OPTIONS: dict[str, Any] = {
    "scene_width": 3000.0,
    "scene_origin": "0,0,-10000",
    "scene_normal": "0,0,1",
    "scene_up": "0,-1,0",
    "target_center": "0,0,8",
    "target_radius": 50.0,
}

#: The slit for the prism: width × height pixels, one white row across the middle.
SLIT_SIZE_PX = (256, 16)
#: convert() options of the slit (300 mm wide at 10 m, as in ``specsource study``).
SLIT_GEOMETRY_OPTIONS: dict[str, Any] = {**GEOMETRY_OPTIONS, "scene_width": 300.0}

_GRID = (6, 5)  # patches across, down


def colorchecker_reflectances(wavelengths_nm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The measured reflectances of the 24 patches (card order), ``(24, n)``.

    Parameters
    ----------
    wavelengths_nm : (n,) array_like
        Within 380–780 nm (the measured range); values between the 5 nm samples are
        interpolated linearly.
    """
    from specsource.colourspace._colour import import_colour

    colour = import_colour()
    wl = np.asarray(wavelengths_nm, np.float64)
    out = []
    for sd in colour.SDS_COLOURCHECKERS[COLORCHECKER].values():
        out.append(np.interp(wl, np.asarray(sd.wavelengths, float), np.asarray(sd.values, float)))
    return np.array(out)


def colorchecker_linear_srgb() -> np.ndarray:
    """The 24 patches as linear sRGB (D65), clipped to [0, 1], ``(24, 3)``.

    ``XYZ = Σ R·E·x̄ / Σ E·ȳ`` on the 5 nm grid 380–780 nm (CIE 1931 2°, CIE D65), then
    specsource's sRGB matrix (white = the integrated illuminant).
    """
    from specsource.colourspace._colour import import_colour
    from specsource.spectra._colorimetry import colorimetry

    colour = import_colour()
    wl = np.arange(380.0, 781.0, 5.0)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"][wl]
    d65 = colour.SDS_ILLUMINANTS["D65"][wl]
    xyz = (colorchecker_reflectances(wl) * d65) @ cmfs / (d65 @ cmfs[:, 1])
    return np.clip(xyz @ np.asarray(colorimetry("sRGB").xyz_to_rgb).T, 0.0, 1.0)


def patch_names() -> list[str]:
    """The 30 patch names, row-major."""
    from specsource.colourspace._colour import import_colour

    colour = import_colour()
    return [*colour.SDS_COLOURCHECKERS[COLORCHECKER].keys(), *SATURATED]


def _encode_srgb(linear: np.ndarray) -> np.ndarray:
    x = np.clip(linear, 0.0, 1.0)
    enc = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.rint(enc * 255.0).astype(np.uint8)


def scene_code_values(patch_px: int = 25) -> np.ndarray:
    """The scene as 8-bit sRGB code values, ``(5·patch_px, 6·patch_px, 3)`` uint8.

    Parameters
    ----------
    patch_px
        Side of a patch, pixels (25: a 150 × 125 picture, 18,750 pixels).
    """
    if patch_px < 1:
        raise ValueError(f"patch_px: expected a positive number of pixels, got {patch_px}")
    colours = np.vstack([colorchecker_linear_srgb(), np.array(list(SATURATED.values()))])
    code = _encode_srgb(colours)
    nx, ny = _GRID
    img = np.zeros((ny * patch_px, nx * patch_px, 3), np.uint8)
    for k, c in enumerate(code):
        r, q = divmod(k, nx)
        img[r * patch_px : (r + 1) * patch_px, q * patch_px : (q + 1) * patch_px] = c
    return img


def write_scene(directory: str | os.PathLike[str], patch_px: int = 25) -> Path:
    """Write the scene as ``bench-scene-<patch_px>.png`` in ``directory``."""
    from specsource.preview.colour import write_png

    return write_png(Path(directory) / f"bench-scene-{patch_px}.png", scene_code_values(patch_px))


def write_slit(directory: str | os.PathLike[str]) -> Path:
    """Write the white slit as ``bench-slit.png`` in ``directory``."""
    from specsource.preview.colour import write_png
    from specsource.preview.studies import slit_image

    return write_png(Path(directory) / "bench-slit.png", slit_image(*SLIT_SIZE_PX))
