"""The bench's error measures: CIE L*a*b*, CIEDE2000, PSNR, RMSE, Pareto front.

CIE L*a*b* and CIEDE2000 are the package's own (:mod:`specsource.colourspace.colorimetry`);
the rest are closed forms in NumPy.  All are checked against colour-science (CIEDE2000,
L*a*b*) and constructed cases in ``tests/bench/test_metrics.py``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from specsource.colourspace.colorimetry import delta_E_2000 as ciede2000
from specsource.colourspace.colorimetry import xyz_to_lab

__all__ = [
    "ciede2000",
    "misplaced_fraction",
    "pareto_front",
    "psnr_db",
    "rmse",
    "summary",
    "xyz_to_lab",
]


def summary(values: Any) -> tuple[float, float]:
    """Mean and 95th percentile (linear interpolation) of an error map."""
    v = np.asarray(values, np.float64).reshape(-1)
    if v.size == 0:
        return math.nan, math.nan
    return float(np.mean(v)), float(np.percentile(v, 95.0))


def psnr_db(image: Any, reference: Any, *, peak: float = 1.0) -> float:
    """Peak signal-to-noise ratio ``10·log10(peak² / MSE)``, dB.

    Parameters
    ----------
    image, reference : array_like
        Same shape; the MSE is over every element.
    peak
        The signal's peak value (the bench uses the reference white's luminance, 1).

    Returns
    -------
    float
        ``inf`` when the image equals the reference.
    """
    diff = np.asarray(image, np.float64) - np.asarray(reference, np.float64)
    mse = float(np.mean(diff * diff))
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(peak * peak / mse)


def rmse(values: Any, reference: Any) -> float:
    """Root-mean-square difference over every element."""
    diff = np.asarray(values, np.float64) - np.asarray(reference, np.float64)
    return float(np.sqrt(np.mean(diff * diff)))


def misplaced_fraction(fractions: Any, reference: Any) -> float:
    """Total-variation distance ``½ Σ |p_k − r_k|`` of two distributions of light over bins.

    With ``p`` and ``r`` the fractions of the light in each bin (each summing to 1, the
    light outside every bin counted as one more bin), this is the fraction of the light
    that would have to move to another bin: 0 for identical distributions, 1 for
    disjoint ones.
    """
    p = np.asarray(fractions, np.float64)
    r = np.asarray(reference, np.float64)
    return float(0.5 * np.sum(np.abs(p - r)))


def pareto_front(cost: Any, error: Any) -> np.ndarray:
    """Which points no other point beats in both cost and error (both minimised).

    Parameters
    ----------
    cost, error : (n,) array_like
        Point coordinates; points with a NaN coordinate are never on the front.

    Returns
    -------
    (n,) ndarray of bool
        True for the points of the front: no other point has ``cost ≤`` and ``error ≤``
        with one of them strictly less.  Of identical points all are kept.
    """
    c = np.asarray(cost, np.float64).reshape(-1)
    e = np.asarray(error, np.float64).reshape(-1)
    if c.shape != e.shape:
        raise ValueError(f"cost and error: expected equal lengths, got {c.size} and {e.size}")
    ok = np.isfinite(c) & np.isfinite(e)
    front = np.zeros(c.size, bool)
    idx = np.flatnonzero(ok)
    order = idx[np.lexsort((e[idx], c[idx]))]  # by cost, then error
    best = math.inf
    last: tuple[float, float] | None = None
    for i in order:
        if e[i] < best or (last is not None and (c[i], e[i]) == last):
            front[i] = True
            best = min(best, e[i])
            last = (c[i], e[i])
    return front
