"""Spectral upsampling: linear RGB → per-pixel spectra.

One module per published method, a registry and one dispatcher:

===============  ==========================================================
``jakob2019``    sigmoid-polynomial table (default): smooth, bounded, exact
                 in scale for emission, optional refinement.
``mallett2019``  linear basis, exact round trip, fastest; sRGB only.
``otsu2018``     data-driven PCA, most natural reflectances, unclipped;
                 reflectance only.
``smits1999``    legacy piecewise-constant basis (not a round trip).
===============  ==========================================================

:func:`upsample_coefficients` returns the compact per-pixel model
(:class:`SpectralCoefficients`) that the ray generator evaluates per chunk;
:func:`upsample` returns dense spectra ``(..., n_wavelengths)``.

Examples
--------
>>> import numpy as np
>>> from specsource.spectra import upsample
>>> upsample(np.array([0.2, 0.4, 0.1]), "mallett2019", wavelengths_nm=[450, 550, 650]).shape
(3,)
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np

from specsource.errors import OptionError
from specsource.spectra._base import (
    MODES,
    BasisCoefficients,
    SpectralCoefficients,
    UpsampleMethod,
    UpsampleReport,
)
from specsource.spectra._colorimetry import (
    DEFAULT_WAVELENGTHS_NM,
    K_M_LM_PER_W,
    SPECTRAL_COLOURSPACES,
    WAVELENGTH_DOMAIN_NM,
    illuminant_spd,
)
from specsource.spectra.exr import write_spectral_exr
from specsource.spectra.jakob2019 import (
    Jakob2019Table,
    SigmoidCoefficients,
    build_jakob2019_table,
    jakob2019_table,
    upsample_jakob2019,
)
from specsource.spectra.mallett2019 import upsample_mallett2019
from specsource.spectra.otsu2018 import upsample_otsu2018
from specsource.spectra.plot import plot_pixel_spectra
from specsource.spectra.smits1999 import upsample_smits1999

__all__ = [
    "DEFAULT_WAVELENGTHS_NM",
    "K_M_LM_PER_W",
    "MODES",
    "SPECTRAL_COLOURSPACES",
    "UPSAMPLE_METHODS",
    "WAVELENGTH_DOMAIN_NM",
    "BasisCoefficients",
    "Jakob2019Table",
    "SigmoidCoefficients",
    "SpectralCoefficients",
    "UpsampleMethod",
    "UpsampleReport",
    "build_jakob2019_table",
    "illuminant_spd",
    "jakob2019_table",
    "plot_pixel_spectra",
    "upsample",
    "upsample_coefficients",
    "upsample_jakob2019",
    "upsample_mallett2019",
    "upsample_otsu2018",
    "upsample_smits1999",
    "write_spectral_exr",
]

_ALL_SPACES = tuple(SPECTRAL_COLOURSPACES)

#: The upsampling methods, by name (read-only).
UPSAMPLE_METHODS: MappingProxyType[str, UpsampleMethod] = MappingProxyType(
    {
        "jakob2019": UpsampleMethod(
            name="jakob2019",
            function=upsample_jakob2019,
            options=(
                "refine",
                "table_size",
                "slice_size",
                "refine_step_nm",
                "dark",
                "check_gamut",
                "delta_E_threshold",
                "table",
            ),
            modes=MODES,
            colourspaces=_ALL_SPACES,
            summary="Jakob & Hanika 2019 sigmoid table: smooth, bounded, scale-exact emission",
        ),
        "mallett2019": UpsampleMethod(
            name="mallett2019",
            function=upsample_mallett2019,
            options=(),
            modes=MODES,
            colourspaces=("sRGB",),
            summary="Mallett & Yuksel 2019 linear basis: exact, fastest, blocky; sRGB only",
        ),
        "otsu2018": UpsampleMethod(
            name="otsu2018",
            function=upsample_otsu2018,
            options=("near_black_Y",),
            modes=("reflectance",),
            colourspaces=("sRGB", "Rec.2020", "Display P3"),
            summary="Otsu et al. 2018 data-driven PCA: natural reflectances, unbounded",
        ),
        "smits1999": UpsampleMethod(
            name="smits1999",
            function=upsample_smits1999,
            options=(),
            modes=MODES,
            colourspaces=("sRGB",),
            summary="Smits 1999 piecewise-constant basis: legacy, approximate",
        ),
    }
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
    rgb: Any,
    method: str = "jakob2019",
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: Any = None,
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
    rgb: Any,
    method: str = "jakob2019",
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    wavelengths_nm: Any = None,
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: Any = None,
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
