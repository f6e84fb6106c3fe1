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
from typing import Any

import numpy as np

from specsource.colourspace._colour import import_colour
from specsource.spectra._base import BasisCoefficients, UpsampleReport, begin_request

__all__ = ["SMITS1999_BASIS_NAMES", "smits1999_basis", "smits1999_weights", "upsample_smits1999"]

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
    # red smallest: white R, cyan, then blue or green
    m = r_min
    w[m, 0] = R[m]
    gb = m & (G <= B)
    w[gb, 1] = G[gb] - R[gb]
    w[gb, 6] = B[gb] - G[gb]
    bg = m & ~(G <= B)
    w[bg, 1] = B[bg] - R[bg]
    w[bg, 5] = G[bg] - B[bg]
    # green smallest: white G, magenta, then blue or red
    m = g_min
    w[m, 0] = G[m]
    rb = m & (R <= B)
    w[rb, 2] = R[rb] - G[rb]
    w[rb, 6] = B[rb] - R[rb]
    br = m & ~(R <= B)
    w[br, 2] = B[br] - G[br]
    w[br, 4] = R[br] - B[br]
    # blue smallest: white B, yellow, then green or red
    m = b_min
    w[m, 0] = B[m]
    rg = m & (R <= G)
    w[rg, 3] = R[rg] - B[rg]
    w[rg, 5] = G[rg] - R[rg]
    gr = m & ~(R <= G)
    w[gr, 3] = G[gr] - B[gr]
    w[gr, 4] = R[gr] - G[gr]
    return w


def upsample_smits1999(
    rgb: Any,
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: Any = None,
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
    req = begin_request(
        "smits1999",
        rgb,
        colourspace,
        mode,
        illuminant,
        white_luminance_cd_m2,
        dtype,
        colourspaces=("sRGB",),
    )
    wl, basis = smits1999_basis()
    weights = smits1999_weights(req.rgb)
    n_out, lo, hi = 0, None, None
    if req.mode == "reflectance" and len(weights):
        native = weights @ basis
        n_out = int(np.sum((native.min(-1) < 0) | (native.max(-1) > 1)))
        lo, hi = float(native.min()), float(native.max())
    report = UpsampleReport(
        method="smits1999",
        colourspace=req.colorimetry.name,
        mode=req.mode,
        n_pixels=len(req.rgb),
        n_out_of_range=n_out,
        min_value=lo,
        max_value=hi,
        notes=("approximate (not a round trip); basis values up to 1.0149",),
    )
    return BasisCoefficients(
        method="smits1999",
        colourspace=req.colorimetry.name,
        mode=req.mode,
        pixel_shape=req.pixel_shape,
        dtype=req.dtype,
        illuminant=req.illuminant,
        radiance_scale=req.radiance_scale,
        report=report,
        weights=weights.astype(req.dtype),
        basis=basis[None],
        basis_wavelengths_nm=wl,
    )
