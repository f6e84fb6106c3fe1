"""Spectral upsampling: linear RGB → per-pixel spectra.

One module per published method; :mod:`~specsource.spectra.upsampling` holds the
registry and the dispatcher:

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

from typing import TYPE_CHECKING

from specsource._lazy import lazy_exports

# The methods load numba kernels and tables: importing this package (e.g. for its
# options, as the configuration does) loads none of them until a name is used.
if TYPE_CHECKING:
    from specsource.spectra._base import (
        MODES,
        SpectralCoefficients,
        UpsampleMethod,
        UpsampleReport,
    )
    from specsource.spectra._basis_model import BasisCoefficients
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
    from specsource.spectra.upsampling import UPSAMPLE_METHODS, upsample, upsample_coefficients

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

_LAZY = {
    "BasisCoefficients": "specsource.spectra._basis_model",
    "DEFAULT_WAVELENGTHS_NM": "specsource.spectra._colorimetry",
    "Jakob2019Table": "specsource.spectra.jakob2019",
    "K_M_LM_PER_W": "specsource.spectra._colorimetry",
    "MODES": "specsource.spectra._base",
    "SPECTRAL_COLOURSPACES": "specsource.spectra._colorimetry",
    "SigmoidCoefficients": "specsource.spectra.jakob2019",
    "SpectralCoefficients": "specsource.spectra._base",
    "UPSAMPLE_METHODS": "specsource.spectra.upsampling",
    "UpsampleMethod": "specsource.spectra._base",
    "UpsampleReport": "specsource.spectra._base",
    "WAVELENGTH_DOMAIN_NM": "specsource.spectra._colorimetry",
    "build_jakob2019_table": "specsource.spectra.jakob2019",
    "illuminant_spd": "specsource.spectra._colorimetry",
    "jakob2019_table": "specsource.spectra.jakob2019",
    "plot_pixel_spectra": "specsource.spectra.plot",
    "upsample": "specsource.spectra.upsampling",
    "upsample_coefficients": "specsource.spectra.upsampling",
    "upsample_jakob2019": "specsource.spectra.jakob2019",
    "upsample_mallett2019": "specsource.spectra.mallett2019",
    "upsample_otsu2018": "specsource.spectra.otsu2018",
    "upsample_smits1999": "specsource.spectra.smits1999",
    "write_spectral_exr": "specsource.spectra.exr",
}

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
