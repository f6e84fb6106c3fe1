"""Compiled per-pixel kernels of the spectral models (numba, cached, threaded).

Every kernel does per pixel exactly the arithmetic, in the same order and
precision, as the NumPy code it replaces (see :mod:`specsource.spectra.jakob2019`
and :mod:`specsource.spectra._sigmoid`), so results are identical to the last
bit where the NumPy code had no reassociation; only the loop structure changes:
one pass over the pixels, threads over pixel blocks, nothing per pixel kept but
the output.

Kernels
-------
:func:`rgb_summary`
    One pass over linear RGB: any non-finite value, the minimum and maximum.
:func:`jakob_lookup`
    The jakob2019 table lookup (grey/black closed forms, emission slice for
    ``max ≤ 0.5`` or all pixels, 3-D table above), interpolating any per-node
    values (the coefficients, or a tabulated integral).
:func:`sigmoid_fill`
    ``scale · S(t; c) · factor`` on a wavelength grid (dense spectra).
:func:`sigmoid_sums`
    ``scale · Σ_m S(t_m; c) · W[m, k]``: weighted sums of each spectrum (integrals,
    XYZ) without forming the spectra.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["jakob_lookup", "rgb_summary", "sigmoid_fill", "sigmoid_sums"]

_jit = numba.njit(cache=True, nogil=True, parallel=True)

#: Pixels per thread task (large enough to amortise the scheduling).
_BLOCK = 4096


@_jit
def rgb_summary(flat: np.ndarray) -> tuple[bool, float, float]:  # pragma: no cover - compiled
    """Whether any value is NaN/Inf, and the minimum and maximum of the finite ones.

    Parameters
    ----------
    flat : (n, 3) float32 or float64 ndarray

    Returns
    -------
    nonfinite : bool
    lo, hi : float
        ``+inf``, ``-inf`` for no pixels.
    """
    n = flat.shape[0]
    nb = (n + _BLOCK - 1) // _BLOCK
    bad = np.zeros(nb, np.bool_)
    los = np.full(nb, np.inf)
    his = np.full(nb, -np.inf)
    for b in numba.prange(nb):
        lo = np.inf
        hi = -np.inf
        nf = False
        for p in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            for q in range(3):
                v = float(flat[p, q])
                if not math.isfinite(v):
                    nf = True
                else:
                    lo = min(lo, v)
                    hi = max(hi, v)
        bad[b] = nf
        los[b] = lo
        his[b] = hi
    return bool(bad.any()), float(los.min()) if nb else np.inf, float(his.max()) if nb else -np.inf


@numba.njit(cache=True, nogil=True, inline="always")
def _chroma(r0: float, r1: float, r2: float, size: int):  # pragma: no cover - compiled
    """Maximum channel, its value, the two ratio cells and their fractions."""
    # np.argmax: the first maximum
    i = 0
    m = r0
    if r1 > m:
        i, m = 1, r1
    if r2 > m:
        i, m = 2, r2
    c = (r0, r1, r2)
    u = c[(i + 2) % 3]
    w = c[(i + 1) % 3]
    if m > 0:
        u = u / m
        w = w / m
    else:
        u = 0.0
        w = 0.0
    u *= size - 1
    w *= size - 1
    u = min(max(u, 0.0), size - 1.0)
    w = min(max(w, 0.0), size - 1.0)
    j = min(int(u), size - 2)
    k = min(int(w), size - 2)
    return i, m, j, u - j, k, w - k


@_jit
def jakob_lookup(
    rgb: np.ndarray,
    index: np.ndarray,
    slice_values: np.ndarray,
    cube_values: np.ndarray,
    levels: np.ndarray,
    use_slice: bool,
    use_cube: bool,
    emission_max: float,
    grey_values: np.ndarray,
    values_out: np.ndarray,
    scale_out: np.ndarray,
    times_scale: bool,
) -> None:  # pragma: no cover - compiled
    """The jakob2019 lookup of pixels ``rgb[index]``: interpolated node values and scale.

    Parameters
    ----------
    rgb : (n, 3) float ndarray
        Linear RGB (≥ 0, finite).
    index : (k,) int64 ndarray
        Rows of ``rgb`` to look up; ``index[0] < 0`` means all rows in order.
    slice_values : (3, S, S, K) float64 ndarray
        Per-node values of the emission slice (max component 0.5); ignored
        unless ``use_slice``.
    cube_values : (3, T, T, T, K) float64 ndarray
        Per-node values of the 3-D reflectance table; ignored unless ``use_cube``.
    levels : (T,) float64 ndarray
        The 3-D table's lightness levels.
    use_slice, use_cube
        Which tables serve: slice only (emission, or an emission table given for
        reflectance), cube only (``dark="table"``), or both (slice for
        ``max ≤ emission_max``, cube above).
    emission_max
        The slice's maximum component.
    grey_values : (K,) float64 ndarray
        The value of greys ``r = g = b`` (coefficients 0; S = ½).
    values_out : (k, K) ndarray
        Interpolated values (times the scale if ``times_scale``).
    scale_out : (k,) ndarray
        The pixel's scale: ``2·max`` (slice, greys), ``min(max / level₁, 1)``
        (cube), 0 for black.
    times_scale
        Multiply the values by the scale (integrals) or not (coefficients).
    """
    n = values_out.shape[0]
    K = values_out.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    S = slice_values.shape[1]
    T = cube_values.shape[1]
    nb = (n + _BLOCK - 1) // _BLOCK
    for b in numba.prange(nb):
        acc = np.empty(K)
        for p in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            row = p if all_rows else index[p]
            r0 = float(rgb[row, 0])
            r1 = float(rgb[row, 1])
            r2 = float(rgb[row, 2])
            vmax = max(r0, max(r1, r2))
            if r0 == r1 and r1 == r2:
                s = 2.0 * vmax
                scale_out[p] = s
                for q in range(K):
                    values_out[p, q] = grey_values[q] * s if times_scale else grey_values[q]
                continue
            slice_here = use_slice and (not use_cube or vmax <= emission_max)
            if slice_here:
                s = 2.0 * vmax
                i, m, j, tj, k, tk = _chroma(r0 / s, r1 / s, r2 / s, S)
                w00 = (1.0 - tj) * (1.0 - tk)
                w10 = tj * (1.0 - tk)
                w01 = (1.0 - tj) * tk
                w11 = tj * tk
                for q in range(K):
                    acc[q] = (
                        w00 * slice_values[i, j, k, q]
                        + w10 * slice_values[i, j + 1, k, q]
                        + w01 * slice_values[i, j, k + 1, q]
                        + w11 * slice_values[i, j + 1, k + 1, q]
                    )
            else:
                s = min(vmax / levels[1], 1.0)
                i, m, j, tj, k, tk = _chroma(r0 / s, r1 / s, r2 / s, T)
                # np.searchsorted(levels, m, side="right") - 1, clipped to 0..T-2
                lo = 0
                hi = T
                while lo < hi:
                    mid = (lo + hi) // 2
                    if levels[mid] <= m:
                        lo = mid + 1
                    else:
                        hi = mid
                L = min(max(lo - 1, 0), T - 2)
                tl = min(max((m - levels[L]) / (levels[L + 1] - levels[L]), 0.0), 1.0)
                for q in range(K):
                    acc[q] = 0.0
                for dl in range(2):
                    wl = tl if dl else 1.0 - tl
                    for dj in range(2):
                        wlj = wl * (tj if dj else 1.0 - tj)
                        for dk in range(2):
                            w = wlj * (tk if dk else 1.0 - tk)
                            for q in range(K):
                                acc[q] += w * cube_values[i, L + dl, j + dj, k + dk, q]
            scale_out[p] = s
            for q in range(K):
                values_out[p, q] = acc[q] * s if times_scale else acc[q]


@_jit
def sigmoid_fill(
    coefficients: np.ndarray,
    scale: np.ndarray,
    index: np.ndarray,
    t: np.ndarray,
    factor: np.ndarray,
    use_factor: bool,
    constants: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Dense sigmoid spectra ``scale · S(t; c) · factor`` of pixels ``index``.

    The arithmetic is that of :func:`~specsource.spectra._sigmoid.quadratic` and
    :func:`~specsource.spectra._sigmoid.sigmoid` in the dtype of ``out`` (the
    coefficients, scale, ``t`` and factor are given in that dtype).

    Parameters
    ----------
    coefficients : (n, 3) ndarray
    scale : (n,) ndarray
    index : (k,) int64 ndarray
        Pixels (rows of ``coefficients``); ``index[0] < 0``: rows ``0..k-1``.
    t : (m,) ndarray
        Normalised wavelengths.
    factor : (m,) ndarray
        Illuminant × radiance scale (ignored unless ``use_factor``).
    use_factor
        Multiply by ``factor``.
    constants : (2,) ndarray
        ``(0.5, 1.0)`` in the dtype of ``out`` (so float32 stays float32).
    out : (k, m) ndarray
    """
    n = out.shape[0]
    M = out.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    half = constants[0]
    one = constants[1]
    nb = (n + 255) // 256
    for b in numba.prange(nb):
        for p in range(b * 256, min(n, (b + 1) * 256)):
            row = p if all_rows else index[p]
            c0 = coefficients[row, 0]
            c1 = coefficients[row, 1]
            c2 = coefficients[row, 2]
            s = scale[row]
            o = out[p]
            if use_factor:
                for q in range(M):
                    x = (c0 * t[q] + c1) * t[q] + c2
                    v = x / np.sqrt(x * x + one) * half + half
                    o[q] = v * s * factor[q]
            else:
                for q in range(M):
                    x = (c0 * t[q] + c1) * t[q] + c2
                    v = x / np.sqrt(x * x + one) * half + half
                    o[q] = v * s


@_jit
def sigmoid_sums(
    coefficients: np.ndarray,
    scale: np.ndarray,
    index: np.ndarray,
    t: np.ndarray,
    weights: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``out[p, k] = scale · Σ_m S(t_m; c) · weights[m, k]`` of pixels ``index``, in float64.

    Parameters
    ----------
    coefficients : (n, 3) ndarray
    scale : (n,) ndarray
    index : (k,) int64 ndarray
        Pixels; ``index[0] < 0``: rows ``0..k-1``.
    t : (m,) float64 ndarray
        Normalised wavelengths.
    weights : (m, K) float64 ndarray
        Quadrature weights times illuminant (times CMFs for XYZ).
    out : (k, K) float64 ndarray
    """
    n = out.shape[0]
    M = t.shape[0]
    K = weights.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    wt = np.ascontiguousarray(weights.T)
    nb = (n + 255) // 256
    for b in numba.prange(nb):
        sv = np.empty(M)
        for p in range(b * 256, min(n, (b + 1) * 256)):
            row = p if all_rows else index[p]
            c0 = float(coefficients[row, 0])
            c1 = float(coefficients[row, 1])
            c2 = float(coefficients[row, 2])
            s = float(scale[row])
            for q in range(M):
                x = (c0 * t[q] + c1) * t[q] + c2
                sv[q] = x / np.sqrt(x * x + 1.0) * 0.5 + 0.5
            for k in range(K):
                a = 0.0
                w = wt[k]
                for q in range(M):
                    a += sv[q] * w[q]
                out[p, k] = a * s
