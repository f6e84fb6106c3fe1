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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Bands", "MatchReport", "uniform_bands", "xyz_matched_weights"]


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

    Returns
    -------
    weights : (P, N) ndarray
        Non-negative band weights.
    report : MatchReport
    """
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
    w = np.maximum(w, 0.0)
    err = np.abs(w @ a.T - xyz)[:, :3]
    scale = np.maximum(np.abs(xyz[:, 1]), 1e-300)
    rel = err.max(axis=1) / scale
    bad = rel > 1e-6
    return w, MatchReport(unmatched=int(bad.sum()), max_relative_error=float(rel.max(initial=0.0)))
