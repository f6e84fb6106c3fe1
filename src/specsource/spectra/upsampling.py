"""The registry of upsampling methods and the dispatcher over it.

Each method's module defines its function and its registry entry
(:class:`~specsource.spectra._base.UpsampleMethod`: options, modes, colour spaces);
:data:`UPSAMPLE_METHODS` lists them, :func:`upsample_coefficients` checks the options
against the entry and calls the function, :func:`upsample` evaluates the result.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError
from specsource.spectra._base import SpectralCoefficients, UpsampleMethod
from specsource.spectra.jakob2019 import JAKOB2019
from specsource.spectra.mallett2019 import MALLETT2019
from specsource.spectra.otsu2018 import OTSU2018
from specsource.spectra.smits1999 import SMITS1999

__all__ = ["UPSAMPLE_METHODS", "upsample", "upsample_coefficients"]

#: The upsampling methods, by name (read-only).
UPSAMPLE_METHODS: MappingProxyType[str, UpsampleMethod] = MappingProxyType(
    {m.name: m for m in (JAKOB2019, MALLETT2019, OTSU2018, SMITS1999)}
)


def _method(method: str) -> UpsampleMethod:
    key = method.lower() if isinstance(method, str) else method
    if key not in UPSAMPLE_METHODS:
        raise OptionError(
            "method",
            f"unknown upsampling method {method!r}; expected one of {', '.join(UPSAMPLE_METHODS)}",
        )
    return UPSAMPLE_METHODS[key]


def upsample_coefficients(
    rgb: npt.ArrayLike,
    method: str = "jakob2019",
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
    **options: Any,
) -> SpectralCoefficients:
    """Upsample linear RGB to a compact per-pixel spectral model.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear RGB of ``colourspace``: finite, ≥ 0, and ≤ 1 in reflectance mode.
    method
        A key of :data:`UPSAMPLE_METHODS`.
    colourspace
        ``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"`` or ``"Display P3"`` (aliases
        accepted); some methods accept fewer.
    mode
        ``"emission"`` (default; ``DESIGN.md`` §5: spectral radiance, the
        working space's white illuminant multiplied in, any HDR value) or
        ``"reflectance"`` (dimensionless reflectance, or times ``illuminant``).
    illuminant
        Reflectance mode only: scene illuminant name (colour-science's
        ``SDS_ILLUMINANTS``: ``"D65"``, ``"A"``, ``"FL2"``, ``"LED-B1"``...).
    white_luminance_cd_m2
        If given, spectra are in W·m⁻²·sr⁻¹·nm⁻¹ such that RGB (1, 1, 1) (or the
        white reflector) has this luminance; otherwise relative, ``Y = 1``.
    dtype
        float32 or float64 (default: float32 for float32 input, else float64).
    **options
        Method-specific options (see each method; e.g. ``refine=1`` for
        jakob2019).  Unknown options are rejected.

    Returns
    -------
    SpectralCoefficients
        ``.evaluate(wavelengths_nm, index=...)`` gives spectra, ``.report``
        what could not be done exactly.

    Raises
    ------
    OptionError
        For an unknown method or option (the message lists the valid ones),
        and for invalid values.
    """
    spec = _method(method)
    unknown = sorted(set(options) - set(spec.options))
    if unknown:
        valid = ", ".join(spec.options) if spec.options else "none"
        raise OptionError(
            unknown[0],
            f"not an option of {spec.name}; its options are: {valid}",
        )
    return spec.function(
        rgb,
        colourspace=colourspace,
        mode=mode,
        illuminant=illuminant,
        white_luminance_cd_m2=white_luminance_cd_m2,
        dtype=dtype,
        **options,
    )


def upsample(
    rgb: npt.ArrayLike,
    method: str = "jakob2019",
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    wavelengths_nm: npt.ArrayLike | None = None,
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
    **options: Any,
) -> np.ndarray:
    """Upsample linear RGB to dense spectra.

    Parameters
    ----------
    rgb : (..., 3) array_like
        As :func:`upsample_coefficients`.
    method, colourspace, mode, illuminant, white_luminance_cd_m2, dtype, **options
        As :func:`upsample_coefficients`.
    wavelengths_nm : (m,) array_like, optional
        Wavelengths (nm, within 360–830); default 380–780 nm every 5 nm.

    Returns
    -------
    (..., m) ndarray
        Spectral radiance (relative, or W·m⁻²·sr⁻¹·nm⁻¹), or reflectance.
    """
    model = upsample_coefficients(
        rgb,
        method,
        colourspace=colourspace,
        mode=mode,
        illuminant=illuminant,
        white_luminance_cd_m2=white_luminance_cd_m2,
        dtype=dtype,
        **options,
    )
    return model.evaluate(wavelengths_nm)
