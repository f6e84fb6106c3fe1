"""Otsu, Yamamoto & Hachisuka (2018): data-driven spectra, per-cluster PCA.

The chromaticity of the colour selects one of 8 clusters of measured
reflectances (a kd-tree in CIE xy, colour-science's reference dataset,
380–730 nm every 10 nm); the spectrum is that cluster's mean plus the three
principal components weighted so that the XYZ (CIE 1931 2°, D65, integrated
as colour-science does at 10 nm) is matched exactly.  Spectra look most like
real surfaces (best RMSE against the measured ColorChecker of all methods
here), but nothing bounds them: **no clipping** is done (clipping, colour's
default, breaks the round trip for saturated colours) and every pixel whose
spectrum leaves [0, 1] is counted in the report.

It is a reflectance method under D65: emission is refused (the mean term makes
it not scale-invariant), D65-white spaces only (sRGB, Rec.2020, Display P3),
and near black — where the mean and components nearly cancel and the relative
luminance error explodes — a :class:`~specsource.errors.SpecsourceWarning`
is issued.  Exact black gives the zero spectrum (colour-science would return
a non-zero metamer of black).

Between the dataset samples spectra are interpolated linearly, and held
constant beyond 380 and 730 nm.

References
----------
H. Otsu, M. Yamamoto and T. Hachisuka, "Reproducing Spectral Reflectances From
Tristimulus Colours", Computer Graphics Forum 37(6), 2018.
"""

from __future__ import annotations

import warnings
from functools import cache

import numpy as np
import numpy.typing as npt

from specsource.colourspace._colour import import_colour
from specsource.errors import OptionError, SpecsourceError, SpecsourceWarning
from specsource.spectra._base import UpsampleMethod, begin_request
from specsource.spectra._basis_model import BasisCoefficients, native_range
from specsource.spectra._colorimetry import quiet_colour

__all__ = [
    "NEAR_BLACK_Y",
    "OTSU2018",
    "otsu2018_dataset",
    "otsu2018_select",
    "upsample_otsu2018",
]

#: Luminance (Y of white = 1) below which a pixel is "near black" for this method.
NEAR_BLACK_Y = 1e-3


@cache
def otsu2018_dataset() -> dict[str, np.ndarray]:
    """colour-science's reference dataset, with the per-cluster XYZ tables.

    Returns
    -------
    dict
        ``wavelengths_nm`` (36,), ``basis`` (8, 3, 36), ``means`` (8, 36),
        ``selector`` (7, 4), ``M_inverse`` (8, 3, 3) and ``XYZ_mean`` (8, 3):
        the inverse of each cluster's basis → XYZ matrix and the XYZ of its
        mean, computed with colour's ``sd_to_XYZ`` as ``XYZ_to_sd_Otsu2018``
        does.
    """
    colour = import_colour()
    from colour.colorimetry import handle_spectral_arguments
    from colour.recovery.otsu2018 import DATASET_REFERENCE_OTSU2018 as data
    from colour.utilities import domain_range_scale

    shape = data.shape
    if shape is None:  # pragma: no cover - colour-science ships the dataset with its shape
        raise SpecsourceError("colour-science's Otsu 2018 dataset has no spectral shape")
    wl = np.array(shape.wavelengths, float)
    cmfs, ill = handle_spectral_arguments(
        None,
        None,
        shape_default=colour.recovery.SPECTRAL_SHAPE_OTSU2018,
        issue_runtime_warnings=False,
    )
    basis = np.array(data.basis_functions, float)
    means = np.array(data.means, float)
    n = len(basis)
    m_inv = np.empty((n, 3, 3))
    xyz_mu = np.empty((n, 3))
    with domain_range_scale("ignore"), quiet_colour():
        for c in range(n):
            M = np.empty((3, 3))
            for i in range(3):
                sd = colour.SpectralDistribution(basis[c, i], wl)
                M[:, i] = colour.sd_to_XYZ(sd, cmfs, ill) / 100
            m_inv[c] = np.linalg.inv(M)
            xyz_mu[c] = colour.sd_to_XYZ(colour.SpectralDistribution(means[c], wl), cmfs, ill) / 100
    out = {
        "wavelengths_nm": wl,
        "basis": basis,
        "means": means,
        "selector": np.array(data.selector_array, float),
        "M_inverse": m_inv,
        "XYZ_mean": xyz_mu,
    }
    for a in out.values():
        a.flags.writeable = False
    return out


def otsu2018_select(xy: np.ndarray, selector: np.ndarray) -> np.ndarray:
    """Cluster index of each chromaticity (vectorised tree walk, as colour's ``select``).

    Parameters
    ----------
    xy : (n, 2) ndarray
        CIE xy.
    selector : (r, 4) ndarray
        Rows ``(origin, direction, lesser, greater)``; a negative child is
        ``-row``, a non-negative one a cluster index.

    Returns
    -------
    (n,) int ndarray
    """
    n = len(xy)
    row = np.zeros(n, int)
    leaf = np.full(n, -1)
    todo = np.arange(n)
    while todo.size:
        r = selector[row[todo]]
        axis = r[:, 1].astype(int)
        go = np.where(xy[todo, axis] <= r[:, 0], r[:, 2], r[:, 3]).astype(int)
        done = go >= 0
        leaf[todo[done]] = go[done]
        row[todo[~done]] = -go[~done]
        todo = todo[~done]
    return leaf


def upsample_otsu2018(
    rgb: npt.ArrayLike,
    *,
    colourspace: str = "sRGB",
    mode: str = "reflectance",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
    near_black_Y: float = NEAR_BLACK_Y,
) -> BasisCoefficients:
    """Upsample linear RGB with Otsu et al. (2018), unclipped.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear RGB in [0, 1], finite.
    colourspace
        ``"sRGB"``, ``"Rec.2020"`` or ``"Display P3"`` (D65 white).
    mode
        ``"reflectance"`` only; emission is refused.
    illuminant
        A scene illuminant to multiply in, or ``None``.
    white_luminance_cd_m2
        With an illuminant: radiance in W·m⁻²·sr⁻¹·nm⁻¹ for this white luminance.
    dtype
        float32 or float64.
    near_black_Y
        Warn (``SpecsourceWarning``) when any non-black pixel is darker than
        this luminance (white: Y = 1); 0 disables the warning.

    Returns
    -------
    BasisCoefficients
        Three PCA weights and the mean (weight 1) per pixel, with its cluster;
        the report counts spectra outside [0, 1] and near-black pixels.

    Raises
    ------
    OptionError
        In emission mode, for ACEScg, and for any invalid argument.
    """
    if mode == "emission":
        raise OptionError(
            "mode",
            "otsu2018 is a reflectance method (its mean term is not scale-invariant); "
            "use mode='reflectance', or jakob2019/mallett2019/smits1999 for emission",
        )
    if not (np.isfinite(near_black_Y) and near_black_Y >= 0):
        raise OptionError("near_black_Y", f"{near_black_Y!r}; expected a luminance ≥ 0")
    req = begin_request(OTSU2018, rgb, colourspace, mode, illuminant, white_luminance_cd_m2, dtype)
    d = otsu2018_dataset()
    XYZ = req.rgb @ req.colorimetry.rgb_to_xyz.T
    total = XYZ.sum(-1)
    black = total == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = np.where(black[:, None], 0.0, XYZ[:, :2] / np.where(black, 1.0, total)[:, None])
    cl = otsu2018_select(xy, d["selector"])
    w = np.einsum("nij,nj->ni", d["M_inverse"][cl], XYZ - d["XYZ_mean"][cl])
    weights = np.concatenate([w, np.ones((len(w), 1))], -1)
    weights[black] = 0.0
    basis = np.concatenate([d["basis"], d["means"][:, None, :]], 1)  # (8, 4, 36)
    near = (~black) & (XYZ[:, 1] < near_black_Y)
    n_near = int(near.sum())
    if n_near:
        warnings.warn(
            f"otsu2018: {n_near} pixels are darker than Y = {near_black_Y:g}; this method's "
            "spectra there are a near-cancellation of its mean and components (large relative "
            "luminance errors) — prefer jakob2019 for dark pixels",
            SpecsourceWarning,
            stacklevel=2,
        )
    n_out, lo, hi = native_range(weights, basis, cl)
    report = req.report(
        n_out_of_range=n_out,
        min_value=lo,
        max_value=hi,
        n_near_black=n_near,
        notes=("unclipped: exact metamer at colour's 10 nm integration; out-of-range counted",),
    )
    return BasisCoefficients.from_request(
        req,
        report,
        weights=weights.astype(req.dtype),
        basis=basis,
        basis_wavelengths_nm=d["wavelengths_nm"],
        cluster=cl.astype(np.int8),
    )


#: The registry entry of :func:`upsample_otsu2018`.
OTSU2018 = UpsampleMethod(
    name="otsu2018",
    function=upsample_otsu2018,
    options=("near_black_Y",),
    modes=("reflectance",),
    colourspaces=("sRGB", "Rec.2020", "Display P3"),
    summary="Otsu et al. 2018 data-driven PCA: natural reflectances, unbounded",
)
