"""The jakob2019 lookup kernel before its emission-slice path was unrolled (the reference).

:func:`jakob_lookup_reference` is the former
:func:`specsource.spectra._kernels.jakob_lookup` (one loop over the nodes of any cell,
Python's error model), compiled without threads; the tests assert that the present kernel
gives the same coefficients, scales and integrals, bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from specsource.spectra._kernels import _BLOCK, _corners


@numba.njit(cache=True, nogil=True)
def jakob_lookup_reference(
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
    """The former :func:`~specsource.spectra._kernels.jakob_lookup`, verbatim (serial)."""
    n = values_out.shape[0]
    K = values_out.shape[1]
    all_rows = index.shape[0] == 0 or index[0] < 0
    nb = (n + _BLOCK - 1) // _BLOCK
    for b in range(nb):
        offs = np.empty(8, np.int64)
        wts = np.empty(8)
        acc = np.empty(K)
        cs = np.empty(3)
        for p in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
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
                for q in range(K):
                    acc[q] = 0.0
                for m in range(t_exact.shape[0]):
                    tm = t_exact[m]
                    x = (cs[0] * tm + cs[1]) * tm + cs[2]
                    v = x / np.sqrt(x * x + 1.0) * 0.5 + 0.5
                    for q in range(K):
                        acc[q] += v * weights_exact[q, m]
                for q in range(K):
                    values_out[p, q] = acc[q] * s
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
