"""Smits (1999): piecewise-constant basis spectra, kept for legacy comparison.

The RGB is decomposed into white (the minimum channel), one secondary (cyan,
magenta or yellow) and one primary, each times a tabulated basis spectrum
(colour-science's ``SDS_SMITS1999``: 10 samples, 380–720 nm, linear between
them, constant beyond).  It is not a round trip (ΔE00 up to about 4 on the sRGB
cube), its basis slightly exceeds 1 (1.0149; such reflectances are counted in
the report), and it is positively homogeneous, so exact in scale and black.
colour-science defines it with sRGB primaries; only sRGB is accepted.

References
----------
B. Smits, "An RGB-to-Spectrum Conversion for Reflectances", Journal of
Graphics Tools 4(4), 1999.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import numpy.typing as npt

from specsource.colourspace._colour import import_colour
from specsource.spectra._base import MODES, UpsampleMethod, begin_request
from specsource.spectra._basis_model import BasisCoefficients, native_range

__all__ = [
    "SMITS1999",
    "SMITS1999_BASIS_NAMES",
    "smits1999_basis",
    "smits1999_weights",
    "upsample_smits1999",
]

#: Order of the basis spectra (and of the weights).
SMITS1999_BASIS_NAMES = ("white", "cyan", "magenta", "yellow", "red", "green", "blue")


@cache
def smits1999_basis() -> tuple[np.ndarray, np.ndarray]:
    """colour-science's Smits (1999) basis spectra.

    Returns
    -------
    wavelengths_nm : (10,) ndarray
        380–720 nm.
    basis : (7, 10) ndarray
        In the order of :data:`SMITS1999_BASIS_NAMES`.
    """
    colour = import_colour()
    sds = colour.recovery.SDS_SMITS1999
    wl = np.array(sds["white"].wavelengths, float)
    basis = np.array([sds[name].values for name in SMITS1999_BASIS_NAMES], float)
    wl.flags.writeable = False
    basis.flags.writeable = False
    return wl, basis


def smits1999_weights(rgb: np.ndarray) -> np.ndarray:
    """Basis weights of Smits' decomposition, branch for branch as colour-science.

    Parameters
    ----------
    rgb : (n, 3) ndarray
        RGB ≥ 0.

    Returns
    -------
    (n, 7) ndarray
        Weights of white, cyan, magenta, yellow, red, green, blue.
    """
    R, G, B = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    w = np.zeros((len(rgb), 7))
    r_min = (R <= G) & (R <= B)
    g_min = ~r_min & (G <= R) & (G <= B)
    b_min = ~r_min & ~g_min
    # channel k smallest (ties to the first): white is that channel, then the secondary
    # opposite to it (cyan, magenta, yellow: weight 1 + k) up to the middle channel, then
    # the primary of the largest (red, green, blue: weight 4 + channel)
    for k, (p, q), m in ((0, (1, 2), r_min), (1, (0, 2), g_min), (2, (0, 1), b_min)):
        low, a, b = rgb[:, k], rgb[:, p], rgb[:, q]
        w[m, 0] = low[m]
        ab = m & (a <= b)
        w[ab, 1 + k] = a[ab] - low[ab]
        w[ab, 4 + q] = b[ab] - a[ab]
        ba = m & ~(a <= b)
        w[ba, 1 + k] = b[ba] - low[ba]
        w[ba, 4 + p] = a[ba] - b[ba]
    return w


def upsample_smits1999(
    rgb: npt.ArrayLike,
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
) -> BasisCoefficients:
    """Upsample linear sRGB with Smits' (1999) decomposition.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear sRGB, ≥ 0 (≤ 1 for reflectance), finite.
    colourspace
        Must be sRGB.
    mode
        ``"emission"`` (× D65, normalised) or ``"reflectance"``.
    illuminant
        Reflectance mode only: a scene illuminant to multiply in.
    white_luminance_cd_m2
        If given, radiance in W·m⁻²·sr⁻¹·nm⁻¹ with this white luminance.
    dtype
        float32 or float64.

    Returns
    -------
    BasisCoefficients
        Seven weights per pixel (at most three non-zero).
    """
    req = begin_request(SMITS1999, rgb, colourspace, mode, illuminant, white_luminance_cd_m2, dtype)
    wl, basis = smits1999_basis()
    weights = smits1999_weights(req.rgb)
    n_out, lo, hi = 0, None, None
    if req.mode == "reflectance":
        n_out, lo, hi = native_range(weights, basis[None])
    report = req.report(
        n_out_of_range=n_out,
        min_value=lo,
        max_value=hi,
        notes=("approximate (not a round trip); basis values up to 1.0149",),
    )
    return BasisCoefficients.from_request(
        req,
        report,
        weights=weights.astype(req.dtype),
        basis=basis[None],
        basis_wavelengths_nm=wl,
    )


#: The registry entry of :func:`upsample_smits1999`.
SMITS1999 = UpsampleMethod(
    name="smits1999",
    function=upsample_smits1999,
    options=(),
    modes=MODES,
    colourspaces=("sRGB",),
    summary="Smits 1999 piecewise-constant basis: legacy, approximate",
)
