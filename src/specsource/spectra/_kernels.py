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
    NumPy's min and max of linear RGB: any non-finite value, the minimum and maximum.
:func:`jakob_lookup`
    The jakob2019 table lookup (grey/black closed forms, emission slice for
    ``max ≤ 0.5`` or all pixels, 3-D table above), interpolating any per-node
    values (the coefficients, or a tabulated integral); the coefficients' slice and
    3-D cells unrolled, the 3-D cells of each group of pixels found (and their nodes
    prefetched) before they are gathered, so that the table's cache misses overlap.
:func:`sigmoid_fill`
    ``scale · S(t; c) · factor`` on a wavelength grid (dense spectra).
:func:`sigmoid_sums`
    ``scale · Σ_m S(t_m; c) · W[m, k]``: weighted sums of each spectrum (integrals,
    XYZ) without forming the spectra.
:func:`basis_fill`, :func:`basis_pairs`, :func:`hat_fill`
    Spectra of basis-weight models (``Σ_k w_k B_k(λ)``) on a grid and per ray, each
    value's sum in a fixed order, so that a pixel's spectrum does not depend on which
    other pixels are evaluated with it (the measured spectra's linear interpolation
    likewise, two samples a wavelength); BLAS's ``matmul`` rounds a row differently by
    the number of rows, and the bytes of a range would depend on how it was split.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps

__all__ = [
    "basis_fill",
    "basis_pairs",
    "hat_fill",
    "jakob_lookup",
    "rgb_summary",
    "sigmoid_fill",
    "sigmoid_node_sums",
    "sigmoid_sums",
]

# error_model="numpy": no check before each division (none of these can divide by zero on
# valid input: the divisors are a pixel's positive maximum or √(x² + 1) ≥ 1), so the loops
# of independent elements vectorise; the results are the same.
_jit = numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")

#: Pixels per thread task (large enough to amortise the scheduling).
_BLOCK = 4096

#: Pixels per group of the 3-D table path: their cells are found (and prefetched) first,
#: then gathered, so that the table's cache misses overlap.
_GATHER = 16

#: Bins of the 3-D table's level search (a power of two: ``g / G`` is exact).
_LEVEL_BINS = 1024


def rgb_summary(flat: np.ndarray) -> tuple[bool, float, float]:
    """Whether any value is NaN/Inf, and the minimum and maximum of the finite ones.

    NumPy's reductions (SIMD, one pass each): the minimum is NaN where any value is NaN
    and −Inf where any is −Inf, the maximum NaN or +Inf likewise, so both are finite
    exactly where every value is.

    Parameters
    ----------
    flat : (n, 3) float32 or float64 ndarray

    Returns
    -------
    nonfinite : bool
    lo, hi : float
        ``+inf``, ``-inf`` for no pixels (or no finite values).
    """
    if not flat.size:
        return False, np.inf, -np.inf
    lo = float(flat.min())
    hi = float(flat.max())
    if math.isfinite(lo) and math.isfinite(hi):
        return False, lo, hi
    finite = flat[np.isfinite(flat)]  # the refusal path only
    if not finite.size:
        return True, np.inf, -np.inf
    return True, float(finite.min()), float(finite.max())


def _prefetch_intrinsic(typingctx, array, row, col):  # pragma: no cover - compiled
    """``_prefetch(array, row, col)``: prefetch ``array[row, col]`` (2-D) into all cache
    levels (``llvm.prefetch``: a hint, no load, no fault)."""
    sig = types.void(array, row, col)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(
            context, builder, signature.args[0], ary, [args[1], args[2]], wraparound=False
        )
        i8p = builder.bitcast(ptr, ir.IntType(8).as_pointer())
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p.type, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        # read, high temporal locality, data cache
        builder.call(fn, [i8p, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


_prefetch: Any = intrinsic(_prefetch_intrinsic)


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


@numba.njit(cache=True, nogil=True, inline="always")
def _corners(
    r0: float,
    r1: float,
    r2: float,
    S: int,
    T: int,
    levels: np.ndarray,
    use_slice: bool,
    use_cube: bool,
    emission_max: float,
    offs: np.ndarray,
    wts: np.ndarray,
):  # pragma: no cover - compiled
    """Nodes and weights of one non-grey pixel: ``(count, scale, in_cube)``.

    Slice nodes are numbered ``(i·S + j)·S + k``, cube nodes
    ``((i·T + L)·T + j)·T + k``; the weights are the NumPy lookup's, in its order.
    """
    vmax = max(r0, max(r1, r2))
    if use_slice and (not use_cube or vmax <= emission_max):
        s = 2.0 * vmax
        i, m, j, tj, k, tk = _chroma(r0 / s, r1 / s, r2 / s, S)
        base = (i * S + j) * S + k
        offs[0] = base
        wts[0] = (1.0 - tj) * (1.0 - tk)
        offs[1] = base + S
        wts[1] = tj * (1.0 - tk)
        offs[2] = base + 1
        wts[2] = (1.0 - tj) * tk
        offs[3] = base + S + 1
        wts[3] = tj * tk
        return 4, s, False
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
    base = ((i * T + L) * T + j) * T + k
    n = 0
    for dl in range(2):
        wl = tl if dl else 1.0 - tl
        for dj in range(2):
            wlj = wl * (tj if dj else 1.0 - tj)
            for dk in range(2):
                offs[n] = base + (dl * T + dj) * T + dk
                wts[n] = wlj * (tk if dk else 1.0 - tk)
                n += 1
    return 8, s, True


@_jit
def jakob_lookup(
    rgb: np.ndarray,
    index: np.ndarray,
    slice_coefficients: np.ndarray,
    cube_coefficients: np.ndarray,
    slice_values: np.ndarray,
    cube_values: np.ndarray,
    levels: np.ndarray,
    S: int,
    T: int,
    use_slice: bool,
    use_cube: bool,
    emission_max: float,
    grey_values: np.ndarray,
    values_out: np.ndarray,
    scale_out: np.ndarray,
    integrals: bool,
    t_exact: np.ndarray,
    weights_exact: np.ndarray,
    spread_max: float,
) -> None:  # pragma: no cover - compiled
    """The jakob2019 lookup of pixels ``rgb[index]``: coefficients, or tabulated integrals.

    Parameters
    ----------
    rgb : (n, 3) float ndarray
        Linear RGB (≥ 0, finite).
    index : (k,) int64 ndarray
        Rows of ``rgb`` to look up; ``index[0] < 0`` means all rows in order.
    slice_coefficients, cube_coefficients : (N, 3) float64 ndarray
        Node coefficients of the emission slice (``N = 3·S²``) and of the 3-D table
        (``N = 3·T³``), flattened in node order; ignored unless used.
    slice_values, cube_values : (N, K·4) float64 ndarray
        ``integrals``: per node the integrals ``I_k`` (K values) then their
        gradients ``∂I_k/∂c_q`` (K·3 values).  Ignored otherwise.
    levels : (T,) float64 ndarray
        The 3-D table's lightness levels.
    S, T
        Nodes per axis of the slice and the 3-D table.
    use_slice, use_cube
        Which tables serve: slice only (emission, or an emission table given for
        reflectance), cube only (``dark="table"``), or both (slice for
        ``max ≤ emission_max``, cube above).
    emission_max
        The slice's maximum component.
    grey_values : (K,) float64 ndarray
        The value of greys ``r = g = b`` (coefficients 0; S = ½).
    values_out : (k, K) ndarray
        Coefficients (K = 3), or the integrals times the scale.
    scale_out : (k,) ndarray
        The pixel's scale: ``2·max`` (slice, greys), ``min(max / level₁, 1)``
        (cube), 0 for black.
    integrals
        ``False``: interpolate the node coefficients (the lookup).  ``True``: the
        integral ``I(c*)`` at the interpolated coefficients ``c*``, as
        ``Σ_i w_i (I_i + ½ ∇I_i · (c* − c_i))`` — the node values corrected half
        way along their gradients, which cancels the second-order error of plain
        interpolation (error O(Δc³) instead of O(Δc²)) — times the scale.
    t_exact : (m,) float64 ndarray
        ``integrals``: the reference quadrature's normalised wavelengths.
    weights_exact : (K, m) float64 ndarray
        Its weights: where the cell's node coefficients differ from ``c*`` by more
        than ``spread_max`` (steep or dark cells, where the expansion fails) the
        pixel's integral is that quadrature of ``S(t; c*)``, exact.
    spread_max
        The largest ``max_i |c* − c_i|_∞`` served from the nodes.
    """
    n = values_out.shape[0]
    K = values_out.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    nb = (n + _BLOCK - 1) // _BLOCK
    # first[g]: the number of levels ≤ g / G; g = ⌊min(m, 1)·G⌋ has g / G ≤ m (G a power of two)
    first = np.zeros(_LEVEL_BINS + 1, np.int64)
    below = 0
    for g in range(_LEVEL_BINS + 1):
        while below < T and levels[below] <= g / _LEVEL_BINS:
            below += 1
        first[g] = below
    for b in numba.prange(nb):
        offs = np.empty(8, np.int64)
        wts = np.empty(8)
        acc = np.empty(K)
        cs = np.empty(3)
        sv = np.empty(t_exact.shape[0])
        pend = np.empty(_GATHER, np.int64)
        pend_o = np.empty(_GATHER, np.int64)
        pend_w = np.empty((_GATHER, 8))
        stop = min(n, (b + 1) * _BLOCK)
        for group in range(b * _BLOCK, stop, _GATHER):
            npend = 0
            for p in range(group, min(stop, group + _GATHER)):
                row = p if all_rows else index[p]
                r0 = float(rgb[row, 0])
                r1 = float(rgb[row, 1])
                r2 = float(rgb[row, 2])
                if r0 == r1 and r1 == r2:
                    s = 2.0 * max(r0, max(r1, r2))
                    scale_out[p] = s
                    for q in range(K):
                        values_out[p, q] = grey_values[q] * s if integrals else grey_values[q]
                    continue
                vmax = max(r0, max(r1, r2))
                if use_slice and (not use_cube or vmax <= emission_max):
                    # The emission slice (most pixels): _corners' four nodes and weights, unrolled.
                    s = 2.0 * vmax
                    i, _m, j, tj, k, tk = _chroma(r0 / s, r1 / s, r2 / s, S)
                    o0 = (i * S + j) * S + k
                    o1 = o0 + S
                    o2 = o0 + 1
                    o3 = o0 + S + 1
                    w0 = (1.0 - tj) * (1.0 - tk)
                    w1 = tj * (1.0 - tk)
                    w2 = (1.0 - tj) * tk
                    w3 = tj * tk
                    co = slice_coefficients
                    scale_out[p] = s
                    for q in range(3):
                        cs[q] = (
                            ((0.0 + w0 * co[o0, q]) + w1 * co[o1, q]) + w2 * co[o2, q]
                        ) + w3 * co[o3, q]
                    if not integrals:
                        for q in range(K):
                            values_out[p, q] = cs[q]
                        continue
                    c0 = cs[0]
                    c1 = cs[1]
                    c2 = cs[2]
                    d00 = c0 - co[o0, 0]
                    d01 = c1 - co[o0, 1]
                    d02 = c2 - co[o0, 2]
                    d10 = c0 - co[o1, 0]
                    d11 = c1 - co[o1, 1]
                    d12 = c2 - co[o1, 2]
                    d20 = c0 - co[o2, 0]
                    d21 = c1 - co[o2, 1]
                    d22 = c2 - co[o2, 2]
                    d30 = c0 - co[o3, 0]
                    d31 = c1 - co[o3, 1]
                    d32 = c2 - co[o3, 2]
                    spread = 0.0  # in _corners' order (c, then q), as the loop below
                    spread = max(spread, abs(d00))
                    spread = max(spread, abs(d01))
                    spread = max(spread, abs(d02))
                    spread = max(spread, abs(d10))
                    spread = max(spread, abs(d11))
                    spread = max(spread, abs(d12))
                    spread = max(spread, abs(d20))
                    spread = max(spread, abs(d21))
                    spread = max(spread, abs(d22))
                    spread = max(spread, abs(d30))
                    spread = max(spread, abs(d31))
                    spread = max(spread, abs(d32))
                    if spread > spread_max:
                        _exact(c0, c1, c2, s, t_exact, weights_exact, sv, values_out, p)
                        continue
                    v = slice_values
                    for q in range(K):
                        g = K + 3 * q
                        a = 0.0
                        a += w0 * (
                            v[o0, q]
                            + 0.5 * (v[o0, g] * d00 + v[o0, g + 1] * d01 + v[o0, g + 2] * d02)
                        )
                        a += w1 * (
                            v[o1, q]
                            + 0.5 * (v[o1, g] * d10 + v[o1, g + 1] * d11 + v[o1, g + 2] * d12)
                        )
                        a += w2 * (
                            v[o2, q]
                            + 0.5 * (v[o2, g] * d20 + v[o2, g + 1] * d21 + v[o2, g + 2] * d22)
                        )
                        a += w3 * (
                            v[o3, q]
                            + 0.5 * (v[o3, g] * d30 + v[o3, g + 1] * d31 + v[o3, g + 2] * d32)
                        )
                        values_out[p, q] = a * s
                    continue
                if use_cube and not integrals:
                    # The 3-D table (the brighter pixels): _corners' eight nodes and weights and
                    # its level search, unrolled; the search starts at the count of levels at
                    # or below ⌊m·G⌋ / G (``first``, exact) and steps on in order.  The cell's
                    # gather waits for the group's end (below); its node pairs are prefetched.
                    s = min(vmax / levels[1], 1.0)
                    i, m, j, tj, k, tk = _chroma(r0 / s, r1 / s, r2 / s, T)
                    lo = first[int(min(m, 1.0) * _LEVEL_BINS)]
                    while lo < T and levels[lo] <= m:
                        lo += 1
                    L = min(max(lo - 1, 0), T - 2)
                    tl = min(max((m - levels[L]) / (levels[L + 1] - levels[L]), 0.0), 1.0)
                    o0 = ((i * T + L) * T + j) * T + k
                    co = cube_coefficients
                    _prefetch(co, o0, 0)
                    _prefetch(co, o0 + 1, 2)
                    _prefetch(co, o0 + T, 0)
                    _prefetch(co, o0 + T + 1, 2)
                    _prefetch(co, o0 + T * T, 0)
                    _prefetch(co, o0 + T * T + 1, 2)
                    _prefetch(co, o0 + T * T + T, 0)
                    _prefetch(co, o0 + T * T + T + 1, 2)
                    ul = 1.0 - tl
                    uj = 1.0 - tj
                    uk = 1.0 - tk
                    a0 = ul * uj
                    a1 = ul * tj
                    a2 = tl * uj
                    a3 = tl * tj
                    wp = pend_w[npend]
                    wp[0] = a0 * uk
                    wp[1] = a0 * tk
                    wp[2] = a1 * uk
                    wp[3] = a1 * tk
                    wp[4] = a2 * uk
                    wp[5] = a2 * tk
                    wp[6] = a3 * uk
                    wp[7] = a3 * tk
                    pend[npend] = p
                    pend_o[npend] = o0
                    npend += 1
                    scale_out[p] = s
                    continue
                nc, s, cube = _corners(
                    r0, r1, r2, S, T, levels, use_slice, use_cube, emission_max, offs, wts
                )
                coef = cube_coefficients if cube else slice_coefficients
                for q in range(3):
                    cs[q] = 0.0
                for c in range(nc):
                    for q in range(3):
                        cs[q] += wts[c] * coef[offs[c], q]
                scale_out[p] = s
                if not integrals:
                    for q in range(K):
                        values_out[p, q] = cs[q]
                    continue
                spread = 0.0
                for c in range(nc):
                    for q in range(3):
                        spread = max(spread, abs(cs[q] - coef[offs[c], q]))
                if spread > spread_max:
                    _exact(cs[0], cs[1], cs[2], s, t_exact, weights_exact, sv, values_out, p)
                    continue
                vals = cube_values if cube else slice_values
                for q in range(K):
                    acc[q] = 0.0
                for c in range(nc):
                    o = offs[c]
                    d0 = cs[0] - coef[o, 0]
                    d1 = cs[1] - coef[o, 1]
                    d2 = cs[2] - coef[o, 2]
                    for q in range(K):
                        g = K + 3 * q
                        acc[q] += wts[c] * (
                            vals[o, q]
                            + 0.5 * (vals[o, g] * d0 + vals[o, g + 1] * d1 + vals[o, g + 2] * d2)
                        )
                for q in range(K):
                    values_out[p, q] = acc[q] * s

            # the group's 3-D table cells: Σ_c w_c · node_c in _corners' order (l, j, k)
            co = cube_coefficients
            for x in range(npend):
                p = pend[x]
                o0 = pend_o[x]
                o2 = o0 + T
                o4 = o0 + T * T
                o6 = o4 + T
                w = pend_w[x]
                for q in range(3):
                    values_out[p, q] = (
                        (
                            (
                                (
                                    (
                                        ((0.0 + w[0] * co[o0, q]) + w[1] * co[o0 + 1, q])
                                        + w[2] * co[o2, q]
                                    )
                                    + w[3] * co[o2 + 1, q]
                                )
                                + w[4] * co[o4, q]
                            )
                            + w[5] * co[o4 + 1, q]
                        )
                        + w[6] * co[o6, q]
                    ) + w[7] * co[o6 + 1, q]


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _exact(c0, c1, c2, s, t, weights, sv, values_out, p):  # pragma: no cover - compiled
    """``values_out[p, q] = s · Σ_m S(t_m; c) · weights[q, m]``, the sum in order of ``m``.

    The sigmoid values first (one vectorisable loop: no division by zero is possible, and
    each value is computed alone), then each weighted sum in order.
    """
    M = t.shape[0]
    for m in range(M):
        tm = t[m]
        x = (c0 * tm + c1) * tm + c2
        sv[m] = x / np.sqrt(x * x + 1.0) * 0.5 + 0.5
    for q in range(values_out.shape[1]):
        a = 0.0
        for m in range(M):
            a += sv[m] * weights[q, m]
        values_out[p, q] = a * s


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


@_jit
def sigmoid_node_sums(
    coefficients: np.ndarray, t: np.ndarray, weights: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """Per node ``I_k = Σ_m S(t_m; c) W[m, k]`` and ``∂I_k/∂c_q`` (float64).

    Parameters
    ----------
    coefficients : (N, 3) float64 ndarray
    t : (m,) float64 ndarray
    weights : (m, K) float64 ndarray
    out : (N, 4·K) float64 ndarray
        ``I_0..I_{K-1}``, then ``∂I_k/∂(c₀, c₁, c₂)`` for each k
        (``∂S/∂x = ½ (1 + x²)^{-3/2}``, ``∂x/∂c = (t², t, 1)``).
    """
    n = coefficients.shape[0]
    M = t.shape[0]
    K = weights.shape[1]
    wt = np.ascontiguousarray(weights.T)
    nb = (n + 255) // 256
    for b in numba.prange(nb):
        sv = np.empty(M)
        dv = np.empty(M)
        for p in range(b * 256, min(n, (b + 1) * 256)):
            c0 = coefficients[p, 0]
            c1 = coefficients[p, 1]
            c2 = coefficients[p, 2]
            for q in range(M):
                x = (c0 * t[q] + c1) * t[q] + c2
                r = 1.0 / np.sqrt(x * x + 1.0)
                sv[q] = x * r * 0.5 + 0.5
                dv[q] = 0.5 * r * r * r
            for k in range(K):
                w = wt[k]
                a = 0.0
                g0 = 0.0
                g1 = 0.0
                g2 = 0.0
                for q in range(M):
                    a += sv[q] * w[q]
                    d = dv[q] * w[q]
                    g2 += d
                    g1 += d * t[q]
                    g0 += d * t[q] * t[q]
                out[p, k] = a
                out[p, K + 3 * k] = g0
                out[p, K + 3 * k + 1] = g1
                out[p, K + 3 * k + 2] = g2


@_jit
def basis_fill(
    weights: np.ndarray,
    index: np.ndarray,
    basis: np.ndarray,
    cluster: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Dense spectra ``Σ_k weights[p, k] · basis[c_p, k, :]`` of pixels ``index``.

    Each value is ``((w₀B₀ + w₁B₁) + w₂B₂) + …`` in the dtype of ``out``: the same
    arithmetic for a pixel whichever pixels are evaluated with it.

    Parameters
    ----------
    weights : (n, K) ndarray
        In the dtype of ``out``.
    index : (k,) int64 ndarray
        Pixels (rows of ``weights``); empty or ``index[0] < 0``: rows ``0..k-1``.
    basis : (C, K, m) ndarray
        The basis (times any factor) on the grid, in the dtype of ``out``.
    cluster : (n,) int ndarray
        Each pixel's basis set; empty: set 0 for all.
    out : (k, m) ndarray
    """
    n = out.shape[0]
    M = out.shape[1]
    K = weights.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    one_set = cluster.shape[0] == 0
    nb = (n + 255) // 256
    for b in numba.prange(nb):
        for p in range(b * 256, min(n, (b + 1) * 256)):
            row = p if all_rows else index[p]
            c = 0 if one_set else cluster[row]
            o = out[p]
            w0 = weights[row, 0]
            for q in range(M):
                o[q] = w0 * basis[c, 0, q]
            for k in range(1, K):
                wk = weights[row, k]
                for q in range(M):
                    o[q] += wk * basis[c, k, q]


@_jit
def basis_pairs(
    wavelengths_nm: np.ndarray,
    index: np.ndarray,
    weights: np.ndarray,
    basis_nm: np.ndarray,
    basis: np.ndarray,
    cluster: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``Σ_k weights[i_r, k] · B_k(λ_r)`` for pairs ``(λ_r, i_r)``, in float64.

    ``B_k`` interpolates the basis linearly between its samples and holds it constant
    beyond them; the sum runs over ``k`` in order.

    Parameters
    ----------
    wavelengths_nm : (r,) float64 ndarray
    index : (r,) int64 ndarray
        Pixel of each pair.
    weights : (n, K) ndarray
    basis_nm : (q,) float64 ndarray
        Increasing sample wavelengths of the basis.
    basis : (C, K, q) ndarray
    cluster : (n,) int ndarray
        Each pixel's basis set; empty: set 0 for all.
    out : (r,) float64 ndarray
    """
    r = wavelengths_nm.shape[0]
    q = basis_nm.shape[0]
    K = weights.shape[1]
    one_set = cluster.shape[0] == 0
    nb = (r + 4095) // 4096
    for b in numba.prange(nb):
        for i in range(b * 4096, min(r, (b + 1) * 4096)):
            wl = wavelengths_nm[i]
            j = np.searchsorted(basis_nm, wl, side="right") - 1
            j = min(max(j, 0), q - 2)
            t = (wl - basis_nm[j]) / (basis_nm[j + 1] - basis_nm[j])
            t = min(max(t, 0.0), 1.0)
            row = index[i]
            c = 0 if one_set else cluster[row]
            acc = 0.0
            for k in range(K):
                v = (1.0 - t) * np.float64(basis[c, k, j]) + t * np.float64(basis[c, k, j + 1])
                acc += np.float64(weights[row, k]) * v
            out[i] = acc


@_jit
def hat_fill(
    rows: np.ndarray, lo: np.ndarray, a: np.ndarray, b: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``out[p, q] = a[q] · rows[p, lo[q]] + b[q] · rows[p, lo[q] + 1]`` in float64, rounded
    once to the dtype of ``out``: linear interpolation between a spectrum's samples (the two
    non-zero hats at each wavelength), the same for a pixel whatever rows come with it.

    Parameters
    ----------
    rows : (n, K) ndarray
        Sampled spectra.
    lo : (m,) int64 ndarray
        The lower sample of each wavelength (``lo + 1 < K`` wherever ``b`` is non-zero).
    a, b : (m,) float64 ndarray
        The two hats' values times any factor (zero outside the samples).
    out : (n, m) ndarray
    """
    n = out.shape[0]
    M = out.shape[1]
    K = rows.shape[1]
    nb = (n + 255) // 256
    for blk in numba.prange(nb):
        for p in range(blk * 256, min(n, (blk + 1) * 256)):
            r = rows[p]
            o = out[p]
            for q in range(M):
                j = lo[q]
                v = a[q] * np.float64(r[j])
                if j + 1 < K:
                    v += b[q] * np.float64(r[j + 1])
                o[q] = v
