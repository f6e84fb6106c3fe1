"""Ray budget: how many rays each pixel gets, fixed before any ray is drawn.

Rays are allocated in proportion to each pixel's power ``P_p`` (``DESIGN.md`` §5) by
deterministic largest-remainder rounding, so every ray carries nearly the same flux
and the total is exactly what was asked for.
"""

from __future__ import annotations

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.errors import OptionError
from specsource.parallel.threads import map_ranges

__all__ = ["allocate_rays", "largest_remainder"]

#: Weights per thread task of the compiled passes.
_BLOCK = 1 << 18

#: Bins of the fractional parts' histogram (:func:`_add_largest`).
_BINS = 1 << 12

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")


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
    flat = np.ascontiguousarray(w.reshape(-1))
    _, unclean, infinite = _survey_all(flat)
    if unclean or infinite:
        raise ValueError("largest_remainder: weights must be finite and non-negative")
    return _hamilton(flat, int(total), 0).reshape(w.shape)


def _hamilton(flat: np.ndarray, total: int, offset: int) -> np.ndarray:
    """Hamilton's method on valid weights, plus ``offset`` for every positive weight.

    The quota ``(w/Σw)·total``, its floor and fractional part in one compiled pass (``Σw``
    NumPy's pairwise sum, as before), with per-block histograms of the fractional parts
    that locate the ``k``-th largest (:func:`_add_largest`): O(n), where a sort was
    O(n log n).
    """
    n = flat.size
    out = np.empty(n, np.int64)
    s = flat.sum()
    if total <= 0 or s <= 0:
        map_ranges(lambda a, b: _offset_positive(flat, offset, out, a, b), n, _BLOCK)
        return out
    frac = np.empty(n)
    hists = np.zeros((-(-n // _BLOCK), _BINS + 1), np.int64)
    q = float(total)
    floors = map_ranges(
        lambda a, b: _quotas(flat, s, q, offset, out, frac, hists[a // _BLOCK], a, b), n, _BLOCK
    )
    left = total - sum(floors)
    if left > 0:
        _add_largest(frac, hists, left, out)
    return out


def _add_largest(frac: np.ndarray, hists: np.ndarray, k: int, out: np.ndarray) -> None:
    """One more to the ``k`` largest ``frac`` (each −1 or in [0, 1)), equal values taken in
    index order: the same set as the first ``k`` of a stable descending sort.

    The ``k``-th largest value ``t`` lies in the highest histogram bin whose count from the
    top reaches ``k``; a partition of that bin's values finds it.  Every value above ``t``
    is taken, then the earliest values equal to ``t``.
    """
    n = frac.size
    if k >= n:  # all of them
        out += 1
        return
    hist = hists.sum(axis=0)
    above = np.cumsum(hist[::-1])[::-1]  # above[j]: values in bins ≥ j
    j = int(np.flatnonzero(above >= k)[-1])
    over = int(above[j + 1]) if j + 1 < hist.size else 0
    starts = np.zeros(hists.shape[0] + 1, np.int64)  # where each block's share of bin j goes
    np.cumsum(hists[:, j], out=starts[1:])
    idx = np.empty(int(starts[-1]), np.int64)
    map_ranges(
        lambda a, b: _in_bin(frac, j, idx, int(starts[a // _BLOCK]), a, b), n, _BLOCK
    )  # the bin's indices, ascending
    vals = frac[idx]
    m = k - over  # t is the m-th largest value of the bin
    t = float(np.partition(vals, vals.size - m)[vals.size - m])
    ties = idx[vals == t][: m - int(np.count_nonzero(vals > t))]
    map_ranges(lambda a, b: _add_above(frac, t, out, a, b), n, _BLOCK)
    out[ties] += 1


def _survey_all(flat: np.ndarray) -> tuple[int, bool, bool]:
    """:func:`_survey` over all weights."""
    parts = map_ranges(lambda a, b: _survey(flat, a, b), flat.size, _BLOCK)
    return sum(p[0] for p in parts), any(p[1] for p in parts), any(p[2] for p in parts)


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
    p = np.ascontiguousarray(power, dtype=np.float64)
    flat = p.reshape(-1)
    n_lit, unclean, infinite = _survey_all(flat)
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
    # Unlit pixels (power ≤ 0 or NaN) weigh 0: the power itself when there is none.
    if infinite:
        raise ValueError("largest_remainder: weights must be finite and non-negative")
    w = np.where(flat > 0, flat, 0.0) if unclean else flat
    return _hamilton(w, total - floor, int(min_rays_per_pixel)).reshape(p.shape)


# --------------------------------------------------------------------------------------
# Compiled passes over the weights ``start:stop`` (threads over fixed blocks; each result is
# an integer count or a value of one element, so none depends on the threads).
# --------------------------------------------------------------------------------------
@_jit
def _survey(flat, start, stop):  # pragma: no cover - compiled
    """Weights above 0; whether one is negative or NaN; whether one is +∞."""
    lit = 0
    unclean = 0
    infinite = 0
    for i in range(start, stop):
        v = flat[i]
        lit += v > 0
        unclean += not v >= 0
        infinite += v == np.inf
    return lit, unclean > 0, infinite > 0


@_jit
def _offset_positive(flat, offset, out, start, stop):  # pragma: no cover - compiled
    """``out = offset`` where the weight is positive, else 0."""
    for i in range(start, stop):
        out[i] = offset if flat[i] > 0 else 0


@nb.njit(cache=True, nogil=True, inline="always")
def _bin(v):  # pragma: no cover - compiled
    """Histogram bin of a fractional part: 0 for −1, ``1 + ⌊v·B⌋`` for ``v`` in [0, 1)."""
    return 0 if v < 0 else 1 + min(np.int64(v * _BINS), _BINS - 1)


@_jit
def _quotas(flat, s, total, offset, out, frac, hist, start, stop):  # pragma: no cover
    """``q = (w/s)·total``: ``out = ⌊q⌋`` (+ ``offset`` where ``w > 0``), ``frac = q − ⌊q⌋``
    (−1 for a zero weight), ``hist`` the counts per :func:`_bin`; returns ``Σ ⌊q⌋``."""
    acc = 0
    for i in range(start, stop):
        v = flat[i]
        q = (v / s) * total
        f = np.floor(q)
        base = np.int64(f)
        acc += base
        r = -1.0 if v == 0 else q - f
        frac[i] = r
        out[i] = base + offset if v > 0 else base
        hist[_bin(r)] += 1
    return acc


@_jit
def _in_bin(frac, j, idx, k, start, stop):  # pragma: no cover - compiled
    """The indices of the values in bin ``j``, ascending, into ``idx[k:]``."""
    for i in range(start, stop):
        if _bin(frac[i]) == j:
            idx[k] = i
            k += 1


@_jit
def _add_above(frac, t, out, start, stop):  # pragma: no cover - compiled
    """One more where ``frac > t``."""
    for i in range(start, stop):
        out[i] += frac[i] > t
