"""Write an image's upsampled spectra as a spectral OpenEXR (Fichet et al. 2021).

Layout (A. Fichet, R. Pacanowski, A. Wilkie, "An OpenEXR Layout for Spectral
Images", JCGT 10(3), 2021): one channel per wavelength named
``<layer>.<value>nm`` with a comma as decimal separator (``S0.550,000000nm``,
the reference writer's six decimals); layer ``S0`` for emissive images
(unpolarised radiance) and ``T`` for reflectance; the header attributes
``spectralLayoutVersion = "1.0"`` and, for emissive images,
``emissiveUnits = "W.m^-2.sr^-1"``; R, G, B preview channels so that ordinary
viewers show the picture (the input's linear RGB; the ``chromaticities``
attribute names its primaries and white).

Written with the OpenEXR package, whose gotchas are handled here: every
channel array is C-contiguous (strided arrays are written wrong without an
error), ``OpenEXR.File`` receives a copy of the channel dict (it replaces the
values), and the attributes are set by us (colour-science's writer omits
``spectralLayoutVersion``).  The file appears atomically (written to a
temporary name, then renamed).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError, SpecsourceError
from specsource.spectra._cache import atomic_file

__all__ = ["channel_name", "write_spectral_exr"]

_COMPRESSIONS = ("none", "zip", "zips", "piz", "pxr24", "zstd", "rle")


def channel_name(wavelength_nm: float, layer: str = "S0") -> str:
    """Fichet 2021 channel name, e.g. ``channel_name(550) == "S0.550,000000nm"``.

    Parameters
    ----------
    wavelength_nm
        Wavelength (nm).
    layer
        ``"S0"`` (emissive) or ``"T"`` (reflective).

    Returns
    -------
    str
    """
    value = f"{float(wavelength_nm):.6f}".replace(".", ",")
    return f"{layer}.{value}nm"


def write_spectral_exr(
    rgb: npt.ArrayLike,
    path: str | os.PathLike[str],
    *,
    method: str = "jakob2019",
    colourspace: str = "sRGB",
    mode: str = "emission",
    wavelengths_nm: npt.ArrayLike | None = None,
    white_luminance_cd_m2: float | None = 100.0,
    illuminant: str | None = None,
    half: bool = False,
    compression: str = "zip",
    chunk_pixels: int = 1 << 18,
    **options: Any,
) -> Path:
    """Upsample an image and write its spectra as a spectral OpenEXR.

    Parameters
    ----------
    rgb : (H, W, 3) array_like
        Linear RGB of ``colourspace`` (what :func:`specsource.spectra.upsample`
        takes).
    path
        Output file (``.exr``); its directory must exist.
    method, colourspace, mode, illuminant, **options
        As :func:`specsource.spectra.upsample_coefficients`.
    wavelengths_nm : (m,) array_like, optional
        Channel wavelengths (nm); default 380–780 nm every 5 nm (81 channels).
    white_luminance_cd_m2
        Emissive files: luminance of RGB (1, 1, 1) (cd/m², default 100), so
        that channels hold spectral radiance in W·m⁻²·sr⁻¹·nm⁻¹ as
        ``emissiveUnits`` says.  Plain reflectance: must be ``None``.
    half
        Store float16 instead of float32.
    compression
        ``"zip"`` (default: readable everywhere), ``"zstd"`` (smaller, needs
        OpenEXR ≥ 3.5 to read), ``"piz"``, ``"zips"``, ``"pxr24"``, ``"rle"``,
        ``"none"``.
    chunk_pixels
        Pixels upsampled per step (bounds the temporary memory; the file's
        channels themselves are held whole: H·W·(m + 3) samples).

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    OptionError
        For a bad image shape, compression or option (and whatever
        :func:`~specsource.spectra.upsample_coefficients` rejects).
    """
    import OpenEXR

    from specsource.spectra._colorimetry import colorimetry
    from specsource.spectra.upsampling import upsample_coefficients

    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.shape[0] == 0 or img.shape[1] == 0:
        raise OptionError("rgb", f"shape {img.shape}; expected an (H, W, 3) image")
    if compression not in _COMPRESSIONS:
        raise OptionError(
            "compression", f"{compression!r}; expected one of {', '.join(_COMPRESSIONS)}"
        )
    emissive = mode == "emission" or illuminant is not None
    if mode == "reflectance" and illuminant is None:
        white_luminance_cd_m2 = None if white_luminance_cd_m2 == 100.0 else white_luminance_cd_m2
    elif white_luminance_cd_m2 is None:
        raise OptionError(
            "white_luminance_cd_m2",
            "an emissive spectral EXR holds W·m⁻²·sr⁻¹·nm⁻¹; give the white's luminance (cd/m²)",
        )
    model = upsample_coefficients(
        img,
        method,
        colourspace=colourspace,
        mode=mode,
        illuminant=illuminant,
        white_luminance_cd_m2=white_luminance_cd_m2,
        dtype=np.float64,  # evaluated in double, stored as float32/half
        **options,
    )
    from specsource.spectra._base import check_wavelengths

    wl = check_wavelengths(wavelengths_nm).reshape(-1)
    if len(np.unique(wl)) != len(wl):
        raise OptionError("wavelengths_nm", "repeated wavelengths; expected distinct values")
    h, w = img.shape[:2]
    n = h * w
    dtype = np.float16 if half else np.float32
    cube = np.empty((len(wl), n), dtype)
    step = max(1, int(chunk_pixels))
    for a in range(0, n, step):
        idx = np.arange(a, min(n, a + step))
        cube[:, idx] = model.evaluate(wl, index=idx).T
    cube = cube.reshape(len(wl), h, w)  # cube[i] is C-contiguous
    layer = "S0" if emissive else "T"
    channels: dict[str, np.ndarray] = {
        channel_name(float(lam), layer): np.ascontiguousarray(cube[i]) for i, lam in enumerate(wl)
    }
    preview = np.asarray(img, np.float32)
    for i, c in enumerate("RGB"):
        channels[c] = np.ascontiguousarray(preview[:, :, i], dtype)
    cm = colorimetry(colourspace)
    white = cm.white_xy
    header: dict[str, Any] = {
        "compression": getattr(OpenEXR, f"{compression.upper()}_COMPRESSION"),
        "type": OpenEXR.scanlineimage,
        "spectralLayoutVersion": "1.0",
        "chromaticities": tuple(float(v) for v in (*cm.primaries.ravel(), *white)),
        "specsourceUpsampling": f"{model.method} ({model.mode}, {model.colourspace})",
    }
    if emissive:
        header["emissiveUnits"] = "W.m^-2.sr^-1"
    out = Path(path)
    if not out.parent.is_dir():
        raise SpecsourceError(f"{out}: directory {out.parent} does not exist")
    with atomic_file(out, ".tmp.exr") as tmp:
        OpenEXR.File(dict(header), dict(channels)).write(tmp)
    return out
