"""Wavelength bands of the spectral mode and their colour-exact weights.

``N`` uniform bands over ``[λ_min, λ_max]``; every ray of band ``b`` is launched at
the band centre ``λ_b``.  A pixel's band weights start as its band powers
``P_b = ∫_band L dλ`` and are then corrected so that the rays' tristimulus values
(point CMF values at the ray wavelengths, ``Σ_b w_b·x̄(λ_b)``...) equal the pixel's
own XYZ exactly.  The correction is the smallest one in the χ² sense,
``min Σ_b (w_b − P_b)² / P_b`` subject to ``A·w = XYZ``, which is

    w = P ⊙ (1 + Aᵀλ),   (A·diag(P)·Aᵀ)·λ = XYZ − A·P ,

so empty bands stay empty and the weights stay positive whenever the correction is
small (it is the quadrature error of ``N`` point samples, tiny for ``N ≳ 8``).  With
four or more bands a fourth row of ones in ``A`` (target ``Σ_b P_b``) keeps the
pixel's power as well: the colour is exact and the flux unchanged.  Where it
would make a weight negative, that band is dropped and the system solved again on
the rest; a pixel whose colour no non-negative combination of its bands can reach
(possible with very few bands) keeps its non-negative best fit and is reported.

Each pixel's ``c × c`` system (``c`` = 3 or 4) is solved in a compiled kernel by Cholesky
after Jacobi scaling; a pixel whose system is singular or ill-conditioned (fewer active
bands than constraints, no power) takes the pseudo-inverse instead, as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps

__all__ = ["Bands", "MatchReport", "integrate_bands", "uniform_bands", "xyz_matched_weights"]

#: Compiled solve: a pixel whose Jacobi-scaled system has a Cholesky pivot below this (near
#: singular, e.g. fewer active bands than constraints) takes the pseudo-inverse path.
PIVOT_TOL = 1e-8
#: :func:`xyz_matched_weights` with ``unreachable_as_given``: a pixel this far (× Y) from
#: the span of its bands' colour matching functions cannot be matched by any weights (the
#: match needs 1e-6; the margin leaves rounding no say).
UNREACHABLE = 1e-3


@dataclass(frozen=True)
class Bands:
    """Uniform bands.

    Attributes
    ----------
    edges_nm : (N + 1,) ndarray
        Band edges, nm.
    """

    edges_nm: np.ndarray

    @property
    def n(self) -> int:
        """Number of bands."""
        return int(self.edges_nm.size - 1)

    @property
    def centres_nm(self) -> np.ndarray:
        """Band centres (the ray wavelengths), nm."""
        return 0.5 * (self.edges_nm[1:] + self.edges_nm[:-1])

    @property
    def width_nm(self) -> float:
        """Band width, nm."""
        return float(self.edges_nm[1] - self.edges_nm[0])

    def integration_matrix(self, grid_nm: np.ndarray) -> np.ndarray:
        """``(N, G)`` matrix ``B`` with ``B @ L(grid) = ∫_band L dλ`` for the piecewise-linear
        interpolant of ``L`` on the (increasing) grid, exactly, band edges anywhere."""
        g = np.asarray(grid_nm, np.float64)
        e = self.edges_nm
        # Overlap of every grid interval i with every band b.
        lo = np.maximum(g[:-1, None], e[None, :-1])
        hi = np.minimum(g[1:, None], e[None, 1:])
        width = np.clip(hi - lo, 0.0, None)
        h = (g[1:] - g[:-1])[:, None]
        t_lo, t_hi = (lo - g[:-1, None]) / h, (hi - g[:-1, None]) / h
        # ∫ over [lo, hi] of L_i (1 − t) + L_{i+1} t = width · (L_i (1 − t̄) + L_{i+1} t̄).
        t_mid = 0.5 * (t_lo + t_hi)
        out = np.zeros((self.n, g.size))
        out[:, :-1] += (width * (1.0 - t_mid)).T
        out[:, 1:] += (width * t_mid).T
        return out


def uniform_bands(n: int, range_nm: tuple[float, float]) -> Bands:
    """``n`` equal bands over ``range_nm``."""
    lo, hi = float(range_nm[0]), float(range_nm[1])
    if n < 1:
        raise ValueError(f"bands: expected at least one band, got {n}")
    if not hi > lo:
        raise ValueError(f"bands: expected MIN < MAX, got {lo}, {hi}")
    return Bands(np.linspace(lo, hi, n + 1))


@dataclass(frozen=True)
class MatchReport:
    """How well band weights reproduce the pixels' XYZ.

    Attributes
    ----------
    unmatched
        Pixels whose XYZ no non-negative band combination reaches.
    max_relative_error
        Largest ``|A·w − XYZ| / Y`` over the pixels (0 when all are matched).
    """

    unmatched: int
    max_relative_error: float


def xyz_matched_weights(
    band_power: np.ndarray,
    target_xyz: np.ndarray,
    cmf_at_centres: np.ndarray,
    *,
    max_passes: int = 4,
    preserve_power: bool = True,
    unreachable_as_given: bool = False,
) -> tuple[np.ndarray, MatchReport]:
    """Correct band powers so that each pixel's rays have exactly its XYZ.

    Parameters
    ----------
    band_power : (P, N) array_like
        ``P_b`` per pixel and band (non-negative).
    target_xyz : (P, 3) array_like
        The pixels' XYZ, in the units of ``band_power × cmf``.
    cmf_at_centres : (N, 3) array_like
        ``x̄, ȳ, z̄`` at the band centres.
    max_passes
        Active-set passes that drop bands whose weight would turn negative.
    preserve_power
        Also keep each pixel's total power ``Σ_b w_b = Σ_b P_b`` (a fourth
        constraint; needs at least four bands).
    unreachable_as_given
        A pixel whose XYZ lies provably out of reach of its one or two bands with power —
        farther than :data:`UNREACHABLE` × Y from every combination of their colour
        matching functions, so that no weights can match it — gets its ``band_power``
        back as weights, without the pseudo-inverse of its singular system (a caller that
        keeps such a pixel's powers anyway, as the band generator does, gets the same
        result at a fraction of the cost).  The report then counts it unmatched, with the
        error of those powers.

    Returns
    -------
    weights : (P, N) ndarray
        Non-negative band weights.
    report : MatchReport
    """
    p = np.ascontiguousarray(band_power, np.float64)
    xyz = np.ascontiguousarray(target_xyz, np.float64)
    a = np.asarray(cmf_at_centres, np.float64).T  # (3, N)
    if preserve_power and a.shape[1] >= 4:
        a = np.vstack([a, np.ones(a.shape[1])])
        xyz4 = np.hstack([xyz, p.sum(axis=1, keepdims=True)])
    else:
        xyz4 = xyz
    w = np.empty_like(p)
    fallback = np.zeros(p.shape[0], np.bool_)
    if p.shape[0]:
        _match_rows(
            p, np.ascontiguousarray(xyz4), np.ascontiguousarray(a), max_passes,
            unreachable_as_given, w, fallback,
        )  # fmt: skip
    if fallback.any():
        # Singular or ill-conditioned systems: the exact pseudo-inverse (rows are independent).
        w[fallback] = _weights_pinv(p[fallback], xyz[fallback], cmf_at_centres, max_passes,
                                    preserve_power)  # fmt: skip
    err = np.abs(w @ a.T - xyz4)[:, :3]
    scale = np.maximum(np.abs(xyz[:, 1]), 1e-300)
    rel = err.max(axis=1) / scale
    bad = rel > 1e-6
    return w, MatchReport(unmatched=int(bad.sum()), max_relative_error=float(rel.max(initial=0.0)))


def _weights_pinv(
    band_power: np.ndarray,
    target_xyz: np.ndarray,
    cmf_at_centres: np.ndarray,
    max_passes: int,
    preserve_power: bool,
) -> np.ndarray:
    """:func:`xyz_matched_weights`' weights by the pseudo-inverse (any system, singular too)."""
    p = np.asarray(band_power, np.float64)
    xyz = np.asarray(target_xyz, np.float64)
    a = np.asarray(cmf_at_centres, np.float64).T  # (3, N)
    if preserve_power and a.shape[1] >= 4:
        # A fourth constraint keeps each pixel's total power: Σ_b w_b = Σ_b P_b.
        a = np.vstack([a, np.ones(a.shape[1])])
        xyz = np.hstack([xyz, p.sum(axis=1, keepdims=True)])
    active = p > 0
    w = p.copy()
    for _ in range(max_passes):
        d = np.where(active, p, 0.0)
        m = np.einsum("in,pn,jn->pij", a, d, a)  # A diag(P) Aᵀ per pixel
        r = xyz - d @ a.T
        lam = np.einsum("pij,pj->pi", np.linalg.pinv(m, hermitian=True), r)
        w = d * (1.0 + lam @ a)
        negative = w < 0
        if not negative.any():
            break
        active &= ~negative
    return np.maximum(w, 0.0)


@nb.njit(cache=True, nogil=True, inline="always")
def _out_of_reach(p, xyz, a, q):  # pragma: no cover
    """Whether pixel ``q``'s XYZ is farther than :data:`UNREACHABLE` × Y (max norm) from
    every combination of the colour matching functions ``a[0:3, b]`` of its bands with
    power, when there are one or two (numba).

    Every weight vector of :func:`_weights_pinv` lies in the span of those bands (its
    passes only drop bands, the final clip only zeroes weights), and a residual's max norm
    is at least its Euclidean norm over √3, so the pixel then stays unmatched whatever its
    weights: the distance to the span bounds the error from below."""
    n = p.shape[1]
    b1 = -1
    b2 = -1
    for b in range(n):
        if p[q, b] > 0:
            if b1 < 0:
                b1 = b
            elif b2 < 0:
                b2 = b
            else:
                return False  # three or more: the span may reach it
    if b1 < 0:
        return False
    x0, x1, x2 = xyz[q, 0], xyz[q, 1], xyz[q, 2]
    u0, u1, u2 = a[0, b1], a[1, b1], a[2, b1]
    uu = u0 * u0 + u1 * u1 + u2 * u2
    if not uu > 0:
        return False
    if b2 < 0:
        t = (x0 * u0 + x1 * u1 + x2 * u2) / uu
        r0, r1, r2 = x0 - t * u0, x1 - t * u1, x2 - t * u2
    else:
        v0, v1, v2 = a[0, b2], a[1, b2], a[2, b2]
        uv = u0 * v0 + u1 * v1 + u2 * v2
        vv = v0 * v0 + v1 * v1 + v2 * v2
        det = uu * vv - uv * uv
        if not det > 1e-9 * uu * vv:  # nearly parallel: leave it to the pseudo-inverse
            return False
        xu = x0 * u0 + x1 * u1 + x2 * u2
        xv = x0 * v0 + x1 * v1 + x2 * v2
        al = (xu * vv - xv * uv) / det
        be = (xv * uu - xu * uv) / det
        r0 = x0 - al * u0 - be * v0
        r1 = x1 - al * u1 - be * v1
        r2 = x2 - al * u2 - be * v2
    dist = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2) / np.sqrt(3.0)
    return dist > UNREACHABLE * max(x1, 1e-300)


@nb.njit(cache=True, nogil=True)
def _match_rows(p, xyz, a, max_passes, unreachable_as_given, w, fallback):  # pragma: no cover
    """:func:`_weights_pinv` per pixel with a direct solve: the ``c × c`` system
    ``(A·diag(d)·Aᵀ)·λ = XYZ − A·d`` by Cholesky after Jacobi scaling.  A pixel whose system
    is singular or ill-conditioned (a pivot below :data:`PIVOT_TOL`) is flagged in
    ``fallback`` (its ``w`` row is then undefined) — unless ``unreachable_as_given`` and
    :func:`_out_of_reach`: its ``w`` row is then its ``p`` row."""
    n_pix, n = p.shape
    c = a.shape[0]
    m = np.empty((c, c))
    r = np.empty(c)
    s = np.empty(c)
    d = np.empty(n)
    active = np.empty(n, np.bool_)
    for q in range(n_pix):
        for b in range(n):
            active[b] = p[q, b] > 0
        ok = True
        for _ in range(max_passes):
            for b in range(n):
                d[b] = p[q, b] if active[b] else 0.0
            for i in range(c):
                t = 0.0
                for b in range(n):
                    t += d[b] * a[i, b]
                r[i] = xyz[q, i] - t
                for j in range(i, c):
                    t = 0.0
                    for b in range(n):
                        t += a[i, b] * d[b] * a[j, b]
                    m[i, j] = t
                    m[j, i] = t
            # Jacobi scaling, then Cholesky of S·M·S (lower triangle in m).
            for i in range(c):
                if not m[i, i] > 0.0:
                    ok = False
                    break
                s[i] = 1.0 / np.sqrt(m[i, i])
            if not ok:
                break
            for i in range(c):
                for j in range(c):
                    m[i, j] *= s[i] * s[j]
                r[i] *= s[i]
            for j in range(c):
                t = m[j, j]
                for k in range(j):
                    t -= m[j, k] * m[j, k]
                if not t > PIVOT_TOL:
                    ok = False
                    break
                t = np.sqrt(t)
                m[j, j] = t
                for i in range(j + 1, c):
                    u = m[i, j]
                    for k in range(j):
                        u -= m[i, k] * m[j, k]
                    m[i, j] = u / t
            if not ok:
                break
            for i in range(c):  # L·y = S·r
                t = r[i]
                for k in range(i):
                    t -= m[i, k] * r[k]
                r[i] = t / m[i, i]
            for i in range(c - 1, -1, -1):  # Lᵀ·z = y; λ = S·z
                t = r[i]
                for k in range(i + 1, c):
                    t -= m[k, i] * r[k]
                r[i] = t / m[i, i]
            for i in range(c):
                r[i] *= s[i]
            negative = False
            for b in range(n):
                t = 0.0
                for i in range(c):
                    t += r[i] * a[i, b]
                wb = d[b] * (1.0 + t)
                w[q, b] = wb
                if wb < 0:
                    negative = True
                    active[b] = False
            if not negative:
                break
        if not ok:
            if unreachable_as_given and _out_of_reach(p, xyz, a, q):
                for b in range(n):
                    w[q, b] = p[q, b]
            else:
                fallback[q] = True
            continue
        for b in range(n):
            if w[q, b] < 0:
                w[q, b] = 0.0


def integrate_bands(values: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``max(values, 0) @ matrix.T`` in one compiled pass, without float64 temporaries.

    Parameters
    ----------
    values : (P, G) ndarray
        Spectra on the grid (float32 or float64); negative values count as zero.
    matrix : (N, G) ndarray
        :meth:`Bands.integration_matrix` of that grid.

    Returns
    -------
    (P, N) ndarray
        Band integrals.
    """
    mat = np.ascontiguousarray(matrix, np.float64)
    nz = mat != 0
    any_nz = nz.any(axis=1)
    lo = np.where(any_nz, nz.argmax(axis=1), 0).astype(np.int64)
    hi = np.where(any_nz, mat.shape[1] - nz[:, ::-1].argmax(axis=1), 0).astype(np.int64)
    vals = np.asarray(values)
    if vals.dtype not in (np.float32, np.float64):
        vals = vals.astype(np.float64)
    out = np.empty((vals.shape[0], mat.shape[0]))
    _integrate_rows(np.ascontiguousarray(vals), mat, lo, hi, out)
    return out


@nb.njit(cache=True, nogil=True)
def _integrate_rows(values, mat, lo, hi, out):  # pragma: no cover
    """``out[p, b] = Σ_{lo_b ≤ g < hi_b} mat[b, g]·max(values[p, g], 0)``."""
    for q in range(values.shape[0]):
        for b in range(mat.shape[0]):
            t = 0.0
            for g in range(lo[b], hi[b]):
                v = np.float64(values[q, g])
                if v < 0.0:
                    v = 0.0
                t += mat[b, g] * v
            out[q, b] = t
