"""Colour of rendered irradiance: CIE 1931 2° tristimulus per ray, sRGB display, PNG output.

Each ray adds ``Φ · (x̄, ȳ, z̄)(λ)`` to its image bin, with the CIE 1931 2° colour-matching
functions (colour-science's 1 nm table, 360–830 nm, linearly interpolated; zero outside).
Divided by the bin area this is the *tristimulus irradiance* ``(X, Y, Z)`` in W·m⁻²
(CMF-weighted; ``683 · Y`` is the illuminance in lux when ray fluxes are in W).

Display: ``RGB_lin = M · XYZ · 2^EV`` with the sRGB (IEC 61966-2-1, D65) matrix ``M``, each
component clipped to [0, 1] (monochromatic light, such as three-colour sources, lies outside
the sRGB gamut: negative components are clipped, not desaturated), then the sRGB transfer
function and 8-bit quantisation.  Auto exposure picks ``EV`` so that the 99th percentile of
``Y`` over the lit pixels maps to 1.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from specsource.errors import SpecsourceError

__all__ = [
    "CMF_DOMAIN_NM",
    "SRGB_FROM_XYZ",
    "auto_exposure_ev",
    "cmfs_at",
    "srgb_encode",
    "write_png",
    "xyz_to_srgb8",
]

#: Wavelength domain of the colour-matching functions, nm.
CMF_DOMAIN_NM = (360.0, 830.0)

#: XYZ → linear sRGB (IEC 61966-2-1).
SRGB_FROM_XYZ = np.array(
    [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ]
)

_AUTO_PERCENTILE = 99.0


def cmfs_at(wavelength_nm: np.ndarray) -> np.ndarray:
    """CIE 1931 2° colour-matching functions at each wavelength.

    Parameters
    ----------
    wavelength_nm : (N,) array_like
        Vacuum wavelengths, nm.

    Returns
    -------
    (N, 3) ndarray of float64
        ``x̄, ȳ, z̄`` (linear interpolation of the 1 nm table; 0 outside 360–830 nm), as
        :func:`specsource.spectra._colorimetry.cmfs_at`.
    """
    from specsource.spectra._colorimetry import cmfs_at as shared

    return shared(np.asarray(wavelength_nm, np.float64).reshape(-1))


def auto_exposure_ev(xyz: np.ndarray) -> float:
    """Exposure that maps the 99th percentile of ``Y`` over lit pixels to 1.

    Parameters
    ----------
    xyz : (H, W, 3) array_like
        Tristimulus irradiance.

    Returns
    -------
    float
        ``EV`` such that ``Y · 2^EV`` is 1 at the percentile (0 for a black image).
    """
    y = np.asarray(xyz)[..., 1]
    lit = y[y > 0]
    if lit.size == 0:
        return 0.0
    ref = float(np.percentile(lit, _AUTO_PERCENTILE))
    return -math.log2(ref) if ref > 0 else 0.0


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) for values in [0, 1]."""
    x = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def xyz_to_srgb8(xyz: np.ndarray, exposure_ev: float | None = None) -> tuple[np.ndarray, float]:
    """Tristimulus irradiance to an 8-bit sRGB picture.

    Parameters
    ----------
    xyz : (H, W, 3) array_like
        Tristimulus irradiance (any consistent unit).
    exposure_ev
        ``EV`` of ``RGB_lin = M · XYZ · 2^EV``; None for auto exposure.

    Returns
    -------
    image : (H, W, 3) ndarray of uint8
        Encoded sRGB.
    exposure_ev : float
        The exposure used.
    """
    xyz = np.asarray(xyz, np.float64)
    ev = auto_exposure_ev(xyz) if exposure_ev is None else float(exposure_ev)
    if not math.isfinite(ev):
        from specsource.errors import OptionError

        raise OptionError("--exposure", f"expected a finite number of EV, got {exposure_ev!r}")
    linear = (xyz @ SRGB_FROM_XYZ.T) * (2.0**ev)
    encoded = srgb_encode(linear)
    return np.round(encoded * 255.0).astype(np.uint8), ev


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    """Write an 8-bit picture as PNG with OpenImageIO (atomically).

    Parameters
    ----------
    path
        Output file (``.png``).
    image : (H, W, 3) or (H, W) ndarray of uint8
        The picture; a 2-D array is written as one grey channel.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    SpecsourceError
        If the directory does not exist or OpenImageIO fails; no file is left behind.
    """
    import OpenImageIO as oiio

    path = Path(path)
    if not path.parent.is_dir():
        raise SpecsourceError(f"{path}: directory {path.parent} does not exist")
    pixels = np.asarray(image, np.uint8)
    if pixels.ndim == 2:  # OIIO writes garbage from a 2-D (H, W) array: always (H, W, C)
        pixels = pixels[..., None]
    if pixels.ndim != 3:
        raise ValueError(f"image: expected (H, W, C), got shape {pixels.shape}")
    pixels = np.ascontiguousarray(pixels)
    h, w, c = pixels.shape
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix or '.png'}")
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise SpecsourceError(f"{path}: cannot create an image writer ({oiio.geterror()})")
    try:
        ok = out.open(str(tmp), oiio.ImageSpec(w, h, c, "uint8")) and out.write_image(pixels)
        message = "" if ok else out.geterror()
        closed = out.close()
        if not (ok and closed):
            raise SpecsourceError(f"{path}: cannot write the picture ({message or out.geterror()})")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
