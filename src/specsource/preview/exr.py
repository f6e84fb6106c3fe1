"""Spectral irradiance images as OpenEXR in the Fichet, Pacanowski & Wilkie (2021) layout.

One float32 channel per wavelength band, named ``S0.<λ>nm`` with a comma as the decimal
separator (``S0.549,000000nm``, as the reference implementation writes it), plus ``R, G, B``
(linear sRGB, exposed) so that ordinary viewers show the picture.  Header attributes:
``spectralLayoutVersion = "1.0"``, ``emissiveUnits = "W.m^-2"`` (band *irradiance*, not
radiance: each ``S0`` channel holds the irradiance of the rays of that band, W·m⁻²),
``EV`` (the exposure of the RGB channels) and ``specsourceBandEdgesNm`` (when the bands
are wavelength bins rather than distinct wavelengths).

This is a minimal writer for the renderer; channels are always written C-contiguous
(the OpenEXR Python binding writes strided arrays wrong, openexr#1929).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from specsource.errors import SpecsourceError

__all__ = ["fichet_channel_name", "write_spectral_exr"]


def fichet_channel_name(wavelength_nm: float, layer: str = "S0") -> str:
    """Channel name of one band: ``S0.550,000000nm`` (the spectral-EXR naming of :mod:`specsource.spectra.exr`)."""
    from specsource.spectra.exr import channel_name

    return channel_name(wavelength_nm, layer)


def write_spectral_exr(
    path: str | os.PathLike[str],
    bands: npt.ArrayLike,
    wavelengths_nm: npt.ArrayLike,
    *,
    rgb: npt.ArrayLike | None = None,
    attributes: Mapping[str, object] | None = None,
) -> Path:
    """Write a spectral image (atomically).

    Parameters
    ----------
    path
        Output ``.exr`` file.
    bands : (B, H, W) array_like
        One image per band (band irradiance, W·m⁻²).
    wavelengths_nm : (B,) array_like of float
        Band wavelengths, nm (distinct).
    rgb : (H, W, 3) array_like, optional
        Preview channels ``R, G, B``.
    attributes
        Extra header attributes (strings or floats).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    SpecsourceError
        If the directory does not exist or the write fails; no file is left behind.
    """
    import OpenEXR

    path = Path(path)
    if not path.parent.is_dir():
        raise SpecsourceError(f"{path}: directory {path.parent} does not exist")
    cube = np.asarray(bands, np.float32)
    wl = [float(v) for v in np.asarray(wavelengths_nm, np.float64).reshape(-1)]
    if cube.ndim != 3 or cube.shape[0] != len(wl):
        raise ValueError(f"bands: expected ({len(wl)}, H, W), got shape {cube.shape}")
    channels: dict[str, np.ndarray] = {}
    for k, lam in enumerate(wl):
        name = fichet_channel_name(lam)
        if name in channels:
            raise ValueError(f"wavelengths_nm: {lam} nm appears twice")
        channels[name] = np.ascontiguousarray(cube[k])
    if rgb is not None:
        preview = np.asarray(rgb, np.float32)
        for k, name in enumerate("RGB"):
            channels[name] = np.ascontiguousarray(preview[..., k])
    header: dict[str, object] = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "spectralLayoutVersion": "1.0",
        "emissiveUnits": "W.m^-2",
        # the R, G, B preview channels are linear sRGB (Rec.709 primaries, D65 white)
        "chromaticities": (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290),
    }
    header.update(attributes or {})
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.exr")
    try:
        OpenEXR.File(header, dict(channels)).write(str(tmp))
        os.replace(tmp, path)
    except (OSError, RuntimeError, TypeError, ValueError) as exc:
        raise SpecsourceError(f"{path}: cannot write the spectral EXR ({exc})") from exc
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
