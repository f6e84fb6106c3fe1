"""Compiled one-pass checks and packing for the writers (numba).

:func:`scan_normalise` does in one pass what :meth:`RayWriter._prepare` and
:meth:`RayWriter._account` do with NumPy for a batch that needs neither an error nor a
dropped ray: check every value, renormalise the directions in float32 (the same
operations, so the same bits) and find the bounds.  A batch it refuses goes through the
NumPy path, which names the offending ray.  :func:`pack_table` fills a float32 table
``x y z l m n flux [λ]`` (:func:`~specsource.formats.records.ray_tables`).
:func:`scan_pack` is :func:`scan_normalise` for the formats whose records are that table:
in the same pass it writes the table (the renormalised directions go straight into it),
so a batch is read once and no direction array is written.
"""

from __future__ import annotations

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps

__all__ = ["N_STATS", "pack_table", "scan_normalise", "scan_pack"]

#: Bounds gathered by :func:`scan_normalise`: x, y, z low, x, y, z high, λ low, λ high.
N_STATS = 8


@nb.njit(cache=True, nogil=True, inline="always")
def _scan(x, y, z, l, m, n, flux, wl, out_l, out_m, out_n, wavelength, table, stats):  # noqa: E741  # pragma: no cover
    """The one pass of :func:`scan_normalise` and :func:`scan_pack`: the renormalised
    directions go to ``out_l, out_m, out_n``, or with ``table`` rows (when it has any) the
    whole record does."""
    inf = np.inf
    thousand = np.float32(1000.0)
    packed = table.shape[0] > 0
    lo0 = lo1 = lo2 = wlo = inf
    hi0 = hi1 = hi2 = whi = -inf
    for i in range(flux.size):
        f = flux[i]
        if not (f > 0 and f < inf):
            return False
        a, b, c, w = x[i], y[i], z[i], wl[i]
        if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c) and w >= 0 and w < inf):
            return False
        p, q, r = l[i], m[i], n[i]
        norm = np.sqrt(p * p + q * q + r * r)
        if not (norm > 0 and norm < inf):
            return False
        if packed:
            table[i, 0] = a
            table[i, 1] = b
            table[i, 2] = c
            table[i, 3] = p / norm
            table[i, 4] = q / norm
            table[i, 5] = r / norm
            table[i, 6] = f
            if wavelength == 1:
                table[i, 7] = w
            elif wavelength == 2:
                table[i, 7] = w / thousand
        else:
            out_l[i] = p / norm
            out_m[i] = q / norm
            out_n[i] = r / norm
        lo0 = min(lo0, a)
        hi0 = max(hi0, a)
        lo1 = min(lo1, b)
        hi1 = max(hi1, b)
        lo2 = min(lo2, c)
        hi2 = max(hi2, c)
        wlo = min(wlo, w)
        whi = max(whi, w)
    stats[0], stats[1], stats[2], stats[3] = lo0, lo1, lo2, hi0
    stats[4], stats[5], stats[6], stats[7] = hi1, hi2, wlo, whi
    return True


@nb.njit(cache=True, nogil=True)
def scan_normalise(x, y, z, l, m, n, flux, wl, out_l, out_m, out_n, stats):  # noqa: E741  # pragma: no cover
    """Check and renormalise a batch; False (outputs unspecified) if any ray needs the
    NumPy path: a flux that is not finite and > 0, a non-finite position or wavelength,
    a negative wavelength, or a direction whose float32 norm is not finite and > 0.

    ``stats`` (float64, :data:`N_STATS`) receives the bounds of x, y, z and λ."""
    no_table = np.empty((0, 8), np.float32)
    return _scan(x, y, z, l, m, n, flux, wl, out_l, out_m, out_n, 0, no_table, stats)


@nb.njit(cache=True, nogil=True)
def pack_table(x, y, z, l, m, n, flux, wl, start, wavelength, out):  # noqa: E741  # pragma: no cover
    """Rows ``start:start + len(out)`` as ``x y z l m n flux`` and, for ``wavelength`` 1,
    λ in nm, for 2 λ/1000 in float32 (µm); 0: seven columns."""
    thousand = np.float32(1000.0)
    for j in range(out.shape[0]):
        i = start + j
        out[j, 0] = x[i]
        out[j, 1] = y[i]
        out[j, 2] = z[i]
        out[j, 3] = l[i]
        out[j, 4] = m[i]
        out[j, 5] = n[i]
        out[j, 6] = flux[i]
        if wavelength == 1:
            out[j, 7] = wl[i]
        elif wavelength == 2:
            out[j, 7] = wl[i] / thousand


@nb.njit(cache=True, nogil=True)
def scan_pack(x, y, z, l, m, n, flux, wl, wavelength, table, stats):  # noqa: E741  # pragma: no cover
    """:func:`scan_normalise` that writes the checked rays straight into their records.

    The checks, the float32 renormalisation and the bounds are :func:`scan_normalise`'s
    (the same operations, so the same bits); ``table`` receives the rows as
    :func:`pack_table` writes them, with the renormalised directions (``wavelength``: 0
    seven columns, 1 λ in nm, 2 λ/1000 in µm).  False (outputs unspecified) if any ray
    needs the NumPy path."""
    no_out = np.empty(0, table.dtype)
    return _scan(x, y, z, l, m, n, flux, wl, no_out, no_out, no_out, wavelength, table, stats)
