"""How close a setting's spectra come to real ones: RMSE against the measured ColorChecker.

The 24 ColorChecker colours (:func:`specsource.bench.scene.colorchecker_linear_srgb`) are
upsampled by the method in the **reflectance** interpretation (every method has one; the
result is a reflectance, comparable with the measured one) and compared with
colour-science's measured reflectances (``ColorChecker N Ohta``) at their 5 nm samples,
380–780 nm: each patch's ``RMSE = sqrt(mean over wavelengths of (S − R)²)``, averaged over
the 24 patches (as in ``docs/spectra.md``).

What a setting's rays carry is not always the whole spectrum:

* **continuous** — the upsampled spectrum itself;
* **N bands** — only each band's power, so the spectrum the rays describe is the band
  average ``Π_N S`` (constant over each of the N equal bands over 380–780 nm, computed on
  a 1 nm grid), evaluated at the same 5 nm samples;
* **rgb3** — three lines: no spectrum to compare (``None``).
"""

from __future__ import annotations

from functools import cache

import numpy as np

__all__ = ["colorchecker_rmse"]

_RANGE_NM = (380.0, 780.0)


@cache
def _upsampled(method: str) -> tuple[np.ndarray, np.ndarray]:
    """(1 nm grid, (24, n) reflectances) of the ColorChecker colours by ``method``."""
    from specsource.bench.scene import colorchecker_linear_srgb
    from specsource.spectra import upsample

    grid = np.arange(_RANGE_NM[0], _RANGE_NM[1] + 1e-9, 1.0)
    return grid, upsample(
        colorchecker_linear_srgb(), method, mode="reflectance", wavelengths_nm=grid
    )


def colorchecker_rmse(method: str | None, bands: int | None, *, rgb3: bool = False) -> float | None:
    """RMSE of the spectra a setting carries against the measured ColorChecker reflectances.

    Parameters
    ----------
    method
        Upsampling method (ignored for rgb3).
    bands
        Number of bands, or None for a continuous spectrum.
    rgb3
        The three-line mode: returns None.

    Returns
    -------
    float or None
        Dimensionless (reflectance units).
    """
    from specsource.bench.scene import colorchecker_reflectances
    from specsource.sampling.bands import uniform_bands

    if rgb3 or method is None:
        return None
    grid, s = _upsampled(method)
    samples = np.arange(_RANGE_NM[0], _RANGE_NM[1] + 1e-9, 5.0)
    if bands is None:
        values = s[:, np.searchsorted(grid, samples)]
    else:
        b = uniform_bands(int(bands), _RANGE_NM)
        mean = (s @ b.integration_matrix(grid).T) / b.width_nm  # (24, N) band averages
        which = np.clip(np.searchsorted(b.edges_nm, samples, side="right") - 1, 0, b.n - 1)
        values = mean[:, which]
    measured = colorchecker_reflectances(samples)
    return float(np.mean(np.sqrt(np.mean((values - measured) ** 2, axis=1))))
