"""Mallett & Yuksel (2019): spectra as a linear combination of three basis spectra.

``R(λ) = r·B_r(λ) + g·B_g(λ) + b·B_b(λ)`` with the basis colour-science ships
(``MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019``, 380–780 nm every 5 nm).  Each basis
spectrum maps to a unit sRGB primary under D65, the basis is within [0, 1] and
sums to at most 1, so: the round trip is exact up to the integration grid, a
reflectance in [0, 1]³ stays within [0, 1], and the method is linear (exact in
scale, exact black).  It is the fastest method (one small matrix product per
chunk); its spectra are blocky ("pretty-bad-quality", says its author).  No
feasible basis exists for Rec.2020, Display P3 or ACEScg primaries, so only
sRGB is accepted.

Between the basis samples spectra are interpolated linearly, and held constant
beyond 380 and 780 nm (colour-science's extrapolation).

References
----------
I. Mallett and C. Yuksel, "Spectral Primary Decomposition for Rendering with
sRGB Reflectance", EGSR 2019 (DL-only/Industry Track).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import numpy.typing as npt

from specsource.colourspace._colour import import_colour
from specsource.spectra._base import MODES, UpsampleMethod, begin_request
from specsource.spectra._basis_model import BasisCoefficients

__all__ = ["MALLETT2019", "mallett2019_basis", "upsample_mallett2019"]


@cache
def mallett2019_basis() -> tuple[np.ndarray, np.ndarray]:
    """colour-science's sRGB basis of Mallett & Yuksel (2019).

    Returns
    -------
    wavelengths_nm : (81,) ndarray
        380–780 nm every 5 nm.
    basis : (3, 81) ndarray
        ``B_r, B_g, B_b``, dimensionless, within [0, 1].
    """
    colour = import_colour()
    msds = colour.recovery.MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019
    wl = np.array(msds.wavelengths, float)
    basis = np.ascontiguousarray(np.array(msds.values, float).T)
    wl.flags.writeable = False
    basis.flags.writeable = False
    return wl, basis


def upsample_mallett2019(
    rgb: npt.ArrayLike,
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
) -> BasisCoefficients:
    """Upsample linear sRGB with the Mallett & Yuksel (2019) basis.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear sRGB, ≥ 0 (≤ 1 for reflectance), finite.
    colourspace
        Must be sRGB (or an alias such as ``"Rec.709"``).
    mode
        ``"emission"`` (spectrum × D65, normalised) or ``"reflectance"``.
    illuminant
        Reflectance mode only: a scene illuminant to multiply in.
    white_luminance_cd_m2
        If given, radiance in W·m⁻²·sr⁻¹·nm⁻¹ with this white luminance.
    dtype
        float32 or float64.

    Returns
    -------
    BasisCoefficients
        The pixel's RGB as weights of the three basis spectra.

    Raises
    ------
    OptionError
        For a colour space other than sRGB, and for any invalid argument.
    """
    req = begin_request(
        MALLETT2019, rgb, colourspace, mode, illuminant, white_luminance_cd_m2, dtype
    )
    wl, basis = mallett2019_basis()
    report = req.report(
        notes=("linear: exact round trip; reflectance within [0, 1] by construction",)
    )
    return BasisCoefficients.from_request(
        req,
        report,
        weights=req.rgb.astype(req.dtype),
        basis=basis[None],
        basis_wavelengths_nm=wl,
    )


#: The registry entry of :func:`upsample_mallett2019`.
MALLETT2019 = UpsampleMethod(
    name="mallett2019",
    function=upsample_mallett2019,
    options=(),
    modes=MODES,
    colourspaces=("sRGB",),
    summary="Mallett & Yuksel 2019 linear basis: exact, fastest, blocky; sRGB only",
)
