"""The bench's error measures, in NumPy only: CIE L*a*b*, CIEDE2000, PSNR, RMSE, Pareto front.

Each function is a closed form, checked against colour-science (CIEDE2000, L*a*b*) and
constructed cases in ``tests/bench/test_metrics.py``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "ciede2000",
    "misplaced_fraction",
    "pareto_front",
    "psnr_db",
    "rmse",
    "summary",
    "xyz_to_lab",
]

_EPSILON = 216.0 / 24389.0  # (6/29)³
_KAPPA = 24389.0 / 27.0  # (29/3)³


def xyz_to_lab(xyz: Any, white_xyz: Any) -> np.ndarray:
    """CIE 1976 L*a*b* of tristimulus values relative to a white.

    Parameters
    ----------
    xyz : (..., 3) array_like
        Tristimulus values, in the units of ``white_xyz``.
    white_xyz : (3,) array_like
        The reference white (its ``L*`` is 100).

    Returns
    -------
    (..., 3) ndarray
        ``L*`` (0–100 for colours darker than the white), ``a*``, ``b*``.
    """
    t = np.asarray(xyz, np.float64) / np.asarray(white_xyz, np.float64)
    f = np.where(t > _EPSILON, np.cbrt(t), (_KAPPA * t + 16.0) / 116.0)
    lab = np.empty_like(f)
    lab[..., 0] = 116.0 * f[..., 1] - 16.0
    lab[..., 1] = 500.0 * (f[..., 0] - f[..., 1])
    lab[..., 2] = 200.0 * (f[..., 1] - f[..., 2])
    return lab


def ciede2000(lab_1: Any, lab_2: Any) -> np.ndarray:
    """CIEDE2000 colour difference (Sharma, Wu & Dalal 2005; ``k_L = k_C = k_H = 1``).

    Parameters
    ----------
    lab_1, lab_2 : (..., 3) array_like
        CIE L*a*b* colours (broadcast against each other).

    Returns
    -------
    (...) ndarray
        ΔE00 per pair (0 for identical colours).
    """
    l1, a1, b1 = np.moveaxis(np.asarray(lab_1, np.float64), -1, 0)
    l2, a2, b2 = np.moveaxis(np.asarray(lab_2, np.float64), -1, 0)
    c_bar = 0.5 * (np.hypot(a1, b1) + np.hypot(a2, b2))
    c7 = c_bar**7
    g = 0.5 * (1.0 - np.sqrt(c7 / (c7 + 25.0**7)))
    a1p, a2p = (1.0 + g) * a1, (1.0 + g) * a2
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360.0
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360.0
    zero = (c1p * c2p) == 0.0

    dl = l2 - l1
    dc = c2p - c1p
    dh = h2p - h1p
    dh = np.where(dh > 180.0, dh - 360.0, np.where(dh < -180.0, dh + 360.0, dh))
    dh = np.where(zero, 0.0, dh)
    dhh = 2.0 * np.sqrt(c1p * c2p) * np.sin(np.radians(dh) / 2.0)

    l_bar = 0.5 * (l1 + l2)
    cp_bar = 0.5 * (c1p + c2p)
    hsum = h1p + h2p
    h_bar = np.where(
        np.abs(h1p - h2p) <= 180.0,
        0.5 * hsum,
        np.where(hsum < 360.0, 0.5 * (hsum + 360.0), 0.5 * (hsum - 360.0)),
    )
    h_bar = np.where(zero, hsum, h_bar)
    t = (
        1.0
        - 0.17 * np.cos(np.radians(h_bar - 30.0))
        + 0.24 * np.cos(np.radians(2.0 * h_bar))
        + 0.32 * np.cos(np.radians(3.0 * h_bar + 6.0))
        - 0.20 * np.cos(np.radians(4.0 * h_bar - 63.0))
    )
    d_theta = 30.0 * np.exp(-(((h_bar - 275.0) / 25.0) ** 2))
    cp7 = cp_bar**7
    r_c = 2.0 * np.sqrt(cp7 / (cp7 + 25.0**7))
    s_l = 1.0 + 0.015 * (l_bar - 50.0) ** 2 / np.sqrt(20.0 + (l_bar - 50.0) ** 2)
    s_c = 1.0 + 0.045 * cp_bar
    s_h = 1.0 + 0.015 * cp_bar * t
    r_t = -np.sin(np.radians(2.0 * d_theta)) * r_c
    return np.sqrt(
        (dl / s_l) ** 2 + (dc / s_c) ** 2 + (dhh / s_h) ** 2 + r_t * (dc / s_c) * (dhh / s_h)
    )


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
