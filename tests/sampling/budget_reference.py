"""The NumPy ray budget that the compiled passes replaced (the reference).

:func:`largest_remainder` and :func:`allocate_rays` are the former
:mod:`specsource.sampling.budget`, verbatim (``np.partition`` selection, ``(N,)``
temporaries); the tests assert that the compiled budget gives the same counts.
"""

from __future__ import annotations

import numpy as np

from specsource.errors import OptionError

__all__ = ["allocate_rays", "largest_remainder"]


def largest_remainder(weights: np.ndarray, total: int) -> np.ndarray:
    """Split ``total`` into integers proportional to ``weights`` (Hamilton's method).

    Each share is ``⌊total·w/Σw⌋``; the rays left over go to the largest fractional
    parts, ties broken by position (deterministic).  Zero weights get nothing.

    Parameters
    ----------
    weights : array_like of float, non-negative
        Any shape.
    total
        Non-negative number of items to distribute.

    Returns
    -------
    ndarray of int64
        Same shape as ``weights``, summing to ``total`` (or 0 when all weights are 0).
    """
    w = np.asarray(weights, dtype=np.float64)
    flat = w.reshape(-1)
    if np.any(~np.isfinite(flat)) or np.any(flat < 0):
        raise ValueError("largest_remainder: weights must be finite and non-negative")
    s = flat.sum()
    if total <= 0 or s <= 0:
        return np.zeros(w.shape, np.int64)
    quota = (flat / s) * total
    base = np.floor(quota).astype(np.int64)
    left = int(total - base.sum())
    if left > 0:
        frac = quota - base
        frac[flat == 0] = -1.0
        base[_largest(frac, left)] += 1
    return base.reshape(w.shape)


def _largest(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` largest values, equal values taken in index order.

    The same set as the first ``k`` of a stable descending sort, in O(n): a selection finds
    the ``k``-th largest value ``t``; every value above ``t`` is taken, then the earliest
    values equal to ``t``.
    """
    if k >= values.size:
        return np.arange(values.size)
    t = np.partition(values, values.size - k)[values.size - k]
    above = np.flatnonzero(values > t)
    ties = np.flatnonzero(values == t)[: k - above.size]
    return np.concatenate([above, ties])


def allocate_rays(
    power: np.ndarray,
    *,
    rays: int | None = None,
    rays_per_pixel: float | None = None,
    min_rays_per_pixel: int = 0,
) -> np.ndarray:
    """Rays per pixel, proportional to pixel power.

    Parameters
    ----------
    power : (H, W) array_like of float
        Pixel power ``P_p`` (any unit); zero for black or transparent pixels.
    rays
        Total rays (``--rays``); or
    rays_per_pixel
        Mean rays per lit pixel (``--rays-per-pixel``), total = round(M × lit pixels).
    min_rays_per_pixel
        Lower bound for every lit pixel (``--min-rays-per-pixel``); the rest is
        allocated by power.

    Returns
    -------
    (H, W) ndarray of int64

    Raises
    ------
    OptionError
        For a missing or conflicting budget, or a minimum the total cannot meet.
    """
    p = np.asarray(power, dtype=np.float64)
    lit = p > 0
    n_lit = int(lit.sum())
    if (rays is None) == (rays_per_pixel is None):
        raise OptionError("--rays", "give exactly one of --rays and --rays-per-pixel")
    if rays is not None:
        if rays < 0:
            raise OptionError("--rays", f"expected a non-negative whole number, got {rays}")
        total = int(rays)
    else:
        if not rays_per_pixel or rays_per_pixel <= 0:
            raise OptionError(
                "--rays-per-pixel", f"expected a positive number, got {rays_per_pixel}"
            )
        total = round(float(rays_per_pixel) * n_lit)
    if min_rays_per_pixel < 0:
        raise OptionError(
            "--min-rays-per-pixel",
            f"expected a non-negative whole number, got {min_rays_per_pixel}",
        )
    floor = min_rays_per_pixel * n_lit
    if floor > total:
        raise OptionError(
            "--min-rays-per-pixel",
            f"{min_rays_per_pixel} rays for each of {n_lit} lit pixels needs {floor} rays, "
            f"more than the budget of {total}",
        )
    counts = np.where(lit, min_rays_per_pixel, 0).astype(np.int64)
    return counts + largest_remainder(np.where(lit, p, 0.0), total - floor)
