"""Spectra as per-pixel weights of tabulated basis spectra (mallett2019, smits1999,
otsu2018): :class:`BasisCoefficients` and the check :func:`native_range`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.spectra._base import SpectralCoefficients
from specsource.spectra._colorimetry import interpolation_matrix

__all__ = ["BasisCoefficients", "native_range"]

_CHUNK = 1 << 16  # pixels per block of the per-pixel integrals


@dataclass(frozen=True, eq=False)
class BasisCoefficients(SpectralCoefficients):
    """Spectra as per-pixel weights of tabulated basis spectra.

    ``base_p(λ) = Σₖ weights[p, k] · basis[cluster[p], k](λ)``, the basis
    linearly interpolated between its samples and held constant beyond them
    (colour-science's extrapolation).

    Parameters
    ----------
    weights : (n, K) ndarray
        Per-pixel weights.
    basis : (C, K, q) ndarray
        ``C`` sets of ``K`` basis spectra sampled at ``basis_wavelengths_nm``.
    basis_wavelengths_nm : (q,) ndarray
        Increasing sample wavelengths of the basis (nm).
    cluster : (n,) int ndarray or None
        Which basis set each pixel uses (``None``: set 0 for all).
    """

    weights: np.ndarray = field(repr=False, kw_only=True)
    basis: np.ndarray = field(repr=False, kw_only=True)
    basis_wavelengths_nm: np.ndarray = field(repr=False, kw_only=True)
    cluster: np.ndarray | None = field(default=None, repr=False, kw_only=True)

    @property
    def nbytes(self) -> int:
        """Memory held (bytes)."""
        n = self.weights.nbytes + self.basis.nbytes
        return n + (0 if self.cluster is None else self.cluster.nbytes)

    def _basis_at(self, wl: np.ndarray) -> np.ndarray:
        P = interpolation_matrix(self.basis_wavelengths_nm, wl)  # (m, q)
        return np.einsum("ckq,mq->ckm", self.basis, P)

    def _prepare(self, wavelengths_nm: np.ndarray, factor: np.ndarray | None) -> Any:
        B = self._basis_at(wavelengths_nm)
        if factor is not None:
            B = B * factor
        return np.ascontiguousarray(B, self.dtype)

    def _fill_all(self, ctx: Any, sel: slice | np.ndarray, out: np.ndarray) -> bool:
        # A compiled sum in a fixed order, not BLAS (whose rounding of a row depends on
        # the number of rows): a pixel's spectrum whatever else is evaluated with it.
        from specsource.spectra._kernels import basis_fill

        w, cl = self.weights, self._cluster_array()
        index = np.zeros(0, np.int64)
        if isinstance(sel, slice) and (sel.step or 1) == 1:
            w = w[sel]
            cl = cl[sel] if cl.size else cl
        else:
            index = np.arange(len(self))[sel] if isinstance(sel, slice) else np.asarray(sel)
            index = index.astype(np.int64, copy=False)
        if w.dtype != out.dtype:  # gather, then convert the rows asked for only
            if index.size:
                w, cl, index = w[index], (cl[index] if cl.size else cl), np.zeros(0, np.int64)
            w = w.astype(out.dtype)
        basis_fill(np.ascontiguousarray(w), index, ctx, cl, out)
        return True

    def _cluster_array(self) -> np.ndarray:
        """Each pixel's basis set for the kernels (empty: one set)."""
        if self.cluster is None or self.basis.shape[0] == 1:
            return np.zeros(0, np.int64)
        return np.asarray(self.cluster)

    def _fill(self, ctx: Any, rows: slice | np.ndarray, out: np.ndarray) -> None:
        self._fill_all(ctx, rows, out)

    # Per-pixel integrals: the model is linear in its weights, so
    # ∫ L · g dλ = Σ_k w_k ∫ B_k · E · g dλ with the basis integrals computed once.
    # With the clip max(L, 0) this is exact where L ≥ 0 everywhere: the spectrum is
    # the linear interpolant of its samples (constant beyond), so it is non-negative
    # iff its native samples are (always, for a non-negative basis and weights);
    # other pixels take the dense reference.
    def basis_integrals(self, grid_nm: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """``∫ B_ck(λ) · g(λ) dλ`` of every basis spectrum for a quadrature.

        Parameters
        ----------
        grid_nm : (m,) ndarray
            Quadrature nodes (nm).
        weights : (m,) or (m, J) ndarray
            Quadrature weights times the integrand's other factors.

        Returns
        -------
        (C, K) or (C, K, J) ndarray of float64
        """
        P = interpolation_matrix(self.basis_wavelengths_nm, np.asarray(grid_nm, float))
        B = np.einsum("ckq,mq->ckm", np.asarray(self.basis, np.float64), P)
        return np.asarray(B @ np.asarray(weights, np.float64))

    def _weighted(self, values: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """``weights[idx] @ values[cluster[idx]]`` in float64, in chunks."""
        out = np.empty((idx.size, *values.shape[2:]))
        for a in range(0, idx.size, _CHUNK):
            sub = idx[a : a + _CHUNK]
            w = np.asarray(self.weights[sub], np.float64)
            if self.cluster is None or values.shape[0] == 1:
                out[a : a + _CHUNK] = w @ values[0]
                continue
            cl = self.cluster[sub]
            o = out[a : a + _CHUNK]
            for c in np.unique(cl):
                m = cl == c
                o[m] = w[m] @ values[c]
        return out

    def may_be_negative(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """Pixels whose spectrum is negative somewhere (where the clip of the integral acts).

        Parameters
        ----------
        index
            Flat pixel indices; default all.

        Returns
        -------
        ndarray of bool
            Flat, one per index.
        """
        idx, _ = self._pixels(index)
        basis_ok = np.all(self.basis >= 0, axis=(1, 2))  # (C,)
        out = np.empty(idx.size, bool)
        for a in range(0, idx.size, _CHUNK):
            sub = idx[a : a + _CHUNK]
            w = self.weights[sub]
            neg = np.any(w < 0, axis=1)
            cl = np.zeros(sub.size, np.intp) if self.cluster is None else self.cluster[sub]
            check = ~basis_ok[cl] | neg
            if check.any():
                ws = np.asarray(w[check], np.float64)
                native = np.einsum("nk,nkq->nq", ws, self.basis[cl[check]])
                neg[check] = native.min(axis=1) < 0
            out[a : a + _CHUNK] = neg
        return out

    def integrated_radiance(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """``∫ max(L, 0) dλ`` per pixel: basis integrals, exact (see :meth:`may_be_negative`).

        Parameters
        ----------
        range_nm, index
            As :meth:`SpectralCoefficients.integrated_radiance`.

        Returns
        -------
        ndarray of float64
        """
        idx, shape = self._pixels(index)
        grid, w = self.radiance_weights(range_nm)
        out = self._weighted(self.basis_integrals(grid, w), idx)
        neg = self.may_be_negative(idx)
        if neg.any():
            out[neg] = self.integrated_radiance_dense(range_nm, idx[neg])
        return out.reshape(shape)

    def xyz(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """Per-pixel XYZ from the basis spectra's XYZ (exact: linear, no clip).

        Parameters
        ----------
        index
            As :meth:`SpectralCoefficients.xyz`.

        Returns
        -------
        ndarray of float64
            ``(*shape, 3)``.
        """
        idx, shape = self._pixels(index)
        grid, W = self.xyz_weights()
        return self._weighted(self.basis_integrals(grid, W), idx).reshape(*shape, 3)

    def _base_pairs(self, wavelengths_nm: np.ndarray, idx: np.ndarray) -> np.ndarray:
        from specsource.spectra._kernels import basis_pairs

        wl = np.ascontiguousarray(wavelengths_nm, np.float64)
        out = np.empty(wl.size)
        basis_pairs(
            wl, np.ascontiguousarray(idx, np.int64), np.ascontiguousarray(self.weights),
            np.ascontiguousarray(self.basis_wavelengths_nm, np.float64),
            np.ascontiguousarray(self.basis), self._cluster_array(), out,
        )  # fmt: skip
        return out.astype(self.dtype)


def native_range(
    weights: np.ndarray, basis: np.ndarray, cluster: np.ndarray | None = None, chunk: int = 1 << 14
) -> tuple[int, float | None, float | None]:
    """How far spectra ``weights @ basis`` leave [0, 1] on the basis samples.

    Parameters
    ----------
    weights : (n, K) ndarray
        Per-pixel weights.
    basis : (C, K, q) ndarray
        Basis spectra, as :class:`BasisCoefficients` holds them.
    cluster : (n,) int ndarray, optional
        Which basis set each pixel uses (``None``: set 0).
    chunk
        Pixels per block (bounds the memory of the (chunk, q) spectra).

    Returns
    -------
    n_out : int
        Pixels whose spectrum is below 0 or above 1 somewhere.
    lo, hi : float or None
        The smallest and largest value of all spectra (``None`` without pixels).
    """
    n = len(weights)
    if n == 0:
        return 0, None, None
    count, lo, hi = 0, np.inf, -np.inf
    for s in range(0, n, chunk):
        sl = slice(s, s + chunk)
        if cluster is None:
            native = weights[sl] @ basis[0]
        else:
            native = np.einsum("nk,nkq->nq", weights[sl], basis[cluster[sl]])
        count += int(np.sum((native.min(-1) < 0) | (native.max(-1) > 1)))
        lo, hi = min(lo, float(native.min())), max(hi, float(native.max()))
    return count, lo, hi
