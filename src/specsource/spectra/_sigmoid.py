"""Numerical core of the sigmoid-polynomial model (Jakob & Hanika 2019).

``S(λ) = ½ + x / (2 √(1 + x²))`` with ``x = c₀ t² + c₁ t + c₂`` and the
normalised wavelength ``t = (λ − 360 nm) / (780 nm − 360 nm)``.  Coefficients
are kept in this *dimensionless* form (better conditioned than the nm form,
also in float32); :func:`to_dimensional` gives colour-science's nm form.

The batched Gauss–Newton solver minimises the CIELAB residual (ΔE76) of the
spectrum's XYZ against a target, for many colours at once, with the analytic
Jacobian and per-colour step halving.  It serves both the table builder and the
refinement step of the lookup.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from specsource.colourspace.colorimetry import LAB_MATRIX, lab_f_derivative, xyz_to_lab
from specsource.spectra._colorimetry import Colorimetry

__all__ = [
    "LAMBDA_MAX_NM",
    "LAMBDA_MIN_NM",
    "ForwardModel",
    "gauss_newton",
    "grey_coefficients",
    "sigmoid",
    "sigmoid_spectra",
    "to_dimensional",
    "to_dimensionless",
]

#: The wavelength interval that the normalised wavelength t = 0..1 spans (nm).
LAMBDA_MIN_NM = 360.0
LAMBDA_MAX_NM = 780.0
_SPAN = LAMBDA_MAX_NM - LAMBDA_MIN_NM


def sigmoid(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``½ + x / (2 √(1 + x²))``, in (0, 1) for every finite x.

    Parameters
    ----------
    x : ndarray
        The polynomial's values.
    out : ndarray, optional
        Where to write the result (may be ``x``); default a new array.

    Returns
    -------
    ndarray
        ``out``, of the shape and dtype of ``x``.
    """
    s = np.multiply(x, x)
    s += 1.0
    np.sqrt(s, out=s)
    out = s if out is None else out
    np.divide(x, s, out=out)
    out *= 0.5
    out += 0.5
    return out


def quadratic(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, t: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """The sigmoid's quadratic ``x = (c₀ t + c₁) t + c₂`` (Horner's scheme).

    Parameters
    ----------
    c0, c1, c2 : ndarray
        The coefficients, broadcast against ``t`` (``c[:, 0:1]``... for spectra on a
        grid, ``c[:, 0]``... for one wavelength per colour).
    t : ndarray
        Normalised wavelengths (:func:`normalised_wavelength`).
    out : ndarray, optional
        Where to write the result; default a new array.

    Returns
    -------
    ndarray
        ``out``.
    """
    out = np.multiply(c0, t, out=out)
    out += c1
    out *= t
    out += c2
    return out


def normalised_wavelength(wavelengths_nm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The quadratic's variable ``t = (λ − 360 nm) / (780 nm − 360 nm)``.

    Parameters
    ----------
    wavelengths_nm : array_like
        Wavelengths (nm).

    Returns
    -------
    ndarray
        ``t``, float64, of the same shape.
    """
    return (np.asarray(wavelengths_nm, np.float64) - LAMBDA_MIN_NM) / _SPAN


def sigmoid_spectra(
    coefficients: npt.ArrayLike,
    wavelengths_nm: npt.ArrayLike,
    dtype: npt.DTypeLike = np.float64,
) -> np.ndarray:
    """Evaluate sigmoid spectra on a wavelength grid.

    Parameters
    ----------
    coefficients : (n, 3) array_like
        Dimensionless coefficients ``c₀, c₁, c₂``.
    wavelengths_nm : (m,) array_like
        Wavelengths (nm).
    dtype
        ``float32`` or ``float64``: the arithmetic and the result.

    Returns
    -------
    (n, m) ndarray
        Values in (0, 1).
    """
    c = np.asarray(coefficients, dtype)
    t = normalised_wavelength(wavelengths_nm).astype(dtype)
    x = quadratic(c[:, 0:1], c[:, 1:2], c[:, 2:3], t)
    return sigmoid(x, out=x)


def to_dimensional(c: np.ndarray) -> np.ndarray:
    """Dimensionless coefficients → colour-science's nm form (1/nm², 1/nm, 1).

    Parameters
    ----------
    c : (..., 3) array_like

    Returns
    -------
    (..., 3) ndarray
        ``A, B, C`` with ``x = A λ² + B λ + C``, λ in nm.
    """
    c = np.asarray(c, float)
    a, b, cc = c[..., 0], c[..., 1], c[..., 2]
    lo, s = LAMBDA_MIN_NM, _SPAN
    return np.stack([a / s**2, b / s - 2.0 * a * lo / s**2, a * lo**2 / s**2 - b * lo / s + cc], -1)


def to_dimensionless(coefficients_nm: np.ndarray) -> np.ndarray:
    """Colour-science's nm form → dimensionless coefficients (inverse of :func:`to_dimensional`).

    Parameters
    ----------
    coefficients_nm : (..., 3) array_like
        ``A, B, C`` with ``x = A λ² + B λ + C``, λ in nm.

    Returns
    -------
    (..., 3) ndarray
        ``c₀, c₁, c₂`` with ``x = c₀ t² + c₁ t + c₂``.
    """
    d = np.asarray(coefficients_nm, float)
    A, B, C = d[..., 0], d[..., 1], d[..., 2]
    lo, s = LAMBDA_MIN_NM, _SPAN
    return np.stack([A * s * s, s * (2.0 * A * lo + B), A * lo * lo + B * lo + C], -1)


def grey_coefficients(v: np.ndarray) -> np.ndarray:
    """Closed-form coefficients of the flat spectrum ``S = v`` (pbrt-v4's).

    Parameters
    ----------
    v : array_like
        Values in (0, 1).

    Returns
    -------
    (..., 3) ndarray
        ``(0, 0, (v − ½) / √(v (1 − v)))``.
    """
    v = np.asarray(v, float)
    c = np.zeros((*v.shape, 3))
    c[..., 2] = (v - 0.5) / np.sqrt(v * (1.0 - v))
    return c


@dataclass(frozen=True, eq=False)
class ForwardModel:
    """Spectrum → XYZ on a wavelength grid, with what the solver needs.

    Parameters
    ----------
    T : (3, N) ndarray
        ``t², t, 1`` at the grid wavelengths.
    W : (N, 3) ndarray
        Quadrature weights: ``XYZ = S @ W`` for the spectrum S on the grid.
    TW : (N, 9) ndarray
        ``TW[:, 3 k + a] = T[k] · W[:, a]`` (for the Jacobian).
    white : (3,) ndarray
        Reference white of CIELAB.
    """

    T: np.ndarray
    W: np.ndarray
    TW: np.ndarray
    white: np.ndarray

    @classmethod
    def from_colorimetry(cls, cm: Colorimetry, step_nm: float = 1.0) -> ForwardModel:
        """The model of ``cm`` at 1 nm, or a coarser grid with matching weights.

        A coarser grid (``step_nm`` = 5, say) integrates the cubic
        (Catmull–Rom) interpolant of S against the 1 nm reference weights
        (``Wc = Pᵀ W``): a fourth-order approximation of the reference integral
        (ΔE76 ≤ 0.01 against it at 5 nm for colours of the sRGB cube).

        Parameters
        ----------
        cm
            The colorimetry (its 1 nm weights and white).
        step_nm
            Grid step: 1, or a divisor of the 360–780 nm span.

        Returns
        -------
        ForwardModel

        Raises
        ------
        ValueError
            If ``step_nm`` does not divide the span.
        """
        wl1 = cm.wavelengths_nm
        if step_nm == 1.0:
            wl, W = wl1, np.array(cm.weights)
        else:
            wl = np.arange(wl1[0], wl1[-1] + 0.5 * step_nm, step_nm)
            if wl[-1] != wl1[-1]:
                raise ValueError(f"step_nm={step_nm} does not divide {wl1[0]}–{wl1[-1]} nm")
            W = _catmull_rom_matrix(wl, wl1).T @ cm.weights
        t = normalised_wavelength(wl)
        T = np.stack([t * t, t, np.ones_like(t)])
        TW = (T[:, :, None] * W[None, :, :]).transpose(1, 0, 2).reshape(len(wl), 9)
        return cls(T=T, W=W, TW=TW, white=np.array(cm.white_XYZ))

    def xyz(self, c: np.ndarray) -> np.ndarray:
        """XYZ of sigmoid spectra.

        Parameters
        ----------
        c : (n, 3) ndarray
            Dimensionless coefficients.

        Returns
        -------
        (n, 3) ndarray
        """
        return sigmoid(c @ self.T) @ self.W

    def lab(self, XYZ: np.ndarray) -> np.ndarray:
        """CIELAB relative to :attr:`white`.

        Parameters
        ----------
        XYZ : (n, 3) ndarray
            Tristimulus values on the scale of :attr:`white`.

        Returns
        -------
        (n, 3) ndarray
        """
        return xyz_to_lab(XYZ, self.white)


def _catmull_rom_matrix(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Cubic (Catmull–Rom) interpolation from a uniform grid, ends clamped, as a matrix."""
    h = src[1] - src[0]
    n = len(src)
    u = (dst - src[0]) / h
    j = np.clip(np.floor(u).astype(int), 0, n - 2)
    t = u - j
    w = np.stack(
        [
            (-(t**3) + 2 * t**2 - t) / 2,
            (3 * t**3 - 5 * t**2 + 2) / 2,
            (-3 * t**3 + 4 * t**2 + t) / 2,
            (t**3 - t**2) / 2,
        ],
        -1,
    )
    P = np.zeros((len(dst), n))
    rows = np.arange(len(dst))
    for k in range(4):
        np.add.at(P, (rows, np.clip(j - 1 + k, 0, n - 1)), w[:, k])
    return P


def _solve3(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve ``J x = r`` for stacks of 3×3 systems by Cramer's rule (0 where singular)."""
    a, b, c = J[:, 0, 0], J[:, 0, 1], J[:, 0, 2]
    d, e, f = J[:, 1, 0], J[:, 1, 1], J[:, 1, 2]
    g, h, i = J[:, 2, 0], J[:, 2, 1], J[:, 2, 2]
    A = e * i - f * h
    B = f * g - d * i
    C = d * h - e * g
    det = a * A + b * B + c * C
    inv = np.stack(
        [
            np.stack([A, c * h - b * i, b * f - c * e], -1),
            np.stack([B, a * i - c * g, c * d - a * f], -1),
            np.stack([C, b * g - a * h, a * e - b * d], -1),
        ],
        -2,
    )
    with np.errstate(all="ignore"):
        x = np.einsum("nij,nj->ni", inv, r) / det[:, None]
    ok = np.isfinite(x).all(-1) & (det != 0)
    x[~ok] = 0.0
    return x


def gauss_newton(
    lab_target: np.ndarray,
    c: np.ndarray,
    model: ForwardModel,
    iterations: int = 30,
    tolerance: np.ndarray | float = 1e-5,
    c_max: float = 1e5,
    halvings: int = 10,
    chunk: int = 8192,
) -> tuple[np.ndarray, np.ndarray]:
    """Batched Gauss–Newton on the CIELAB residual of sigmoid spectra.

    Parameters
    ----------
    lab_target : (n, 3) ndarray
        Target CIELAB (relative to ``model.white``).
    c : (n, 3) ndarray
        Starting dimensionless coefficients (not modified).
    model
        The forward model.
    iterations
        Gauss–Newton iterations at most.
    tolerance : float or (n,) ndarray
        Stop a colour once its residual ΔE76 is at most this.
    c_max
        Coefficients are scaled back so that ``max |cᵢ| ≤ c_max``.
    halvings
        Step halvings tried when a step does not reduce the residual; a colour
        whose step cannot be reduced is left where it is.
    chunk
        Colours solved together (bounds the memory of the (chunk, N) arrays).

    Returns
    -------
    c : (n, 3) ndarray
        Solved coefficients.
    residual : (n,) ndarray
        Final ΔE76 per colour.
    """
    c = np.array(c, float, copy=True)
    n = len(c)
    tol = np.broadcast_to(np.asarray(tolerance, float), (n,))
    err = np.empty(n)

    def work(sl: slice) -> None:
        c[sl], err[sl] = _gn_chunk(
            lab_target[sl], c[sl], model, iterations, tol[sl], c_max, halvings
        )

    _for_chunks(n, chunk, work)
    return c, err


def _for_chunks(n: int, chunk: int, work: Callable[[slice], None]) -> None:
    """Call ``work`` on consecutive slices of ``chunk`` of ``n`` items, on threads if several.

    NumPy releases the GIL in its loops, so threads share the cores (at most 8, those
    this process may run on); the slices are disjoint, so the results do not depend on
    the number of threads.
    """
    slices = [slice(s, min(n, s + chunk)) for s in range(0, n, chunk)]
    workers = min(len(slices), _workers())
    if workers <= 1:
        for sl in slices:
            work(sl)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(work, slices))


def _workers() -> int:
    import os

    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 8))


def _gn_chunk(lab_t, c, model, iterations, tol, c_max, halvings):
    T, W, TW, white = model.T, model.W, model.TW, model.white
    x = c @ T
    XYZ = sigmoid(x) @ W
    res = xyz_to_lab(XYZ, white) - lab_t
    r2 = np.einsum("ni,ni->n", res, res)
    active = r2 > tol * tol
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xa = x[idx]
        q = np.multiply(xa, xa)
        q += 1.0
        np.sqrt(q, out=q)
        np.reciprocal(q, out=q)
        dS = q * q
        dS *= q
        dS *= 0.5
        JX = (dS @ TW).reshape(-1, 3, 3)  # [n, k (coefficient), a (XYZ)]
        dfx = lab_f_derivative(XYZ[idx], white)
        J = np.einsum("ij,nj,nkj->nik", LAB_MATRIX, dfx, JX)
        step = _solve3(J, res[idx])
        ca = c[idx]
        r2a = r2[idx]
        alpha = np.ones(idx.size)
        todo = np.ones(idx.size, bool)
        accepted = np.zeros(idx.size, bool)
        for _h in range(halvings + 1):
            t_idx = np.flatnonzero(todo)
            cn = _clamp(ca[t_idx] - alpha[t_idx, None] * step[t_idx], c_max)
            xn = cn @ T
            XYZn = sigmoid(xn) @ W
            resn = xyz_to_lab(XYZn, white) - lab_t[idx[t_idx]]
            r2n = np.einsum("ni,ni->n", resn, resn)
            good = r2n < r2a[t_idx]
            g_loc = t_idx[good]
            g_glob = idx[g_loc]
            c[g_glob] = cn[good]
            x[g_glob] = xn[good]
            XYZ[g_glob] = XYZn[good]
            res[g_glob] = resn[good]
            r2[g_glob] = r2n[good]
            accepted[g_loc] = True
            todo[g_loc] = False
            if not todo.any():
                break
            alpha[todo] *= 0.5
        # a colour whose step never helped has stalled (at a bound, or converged
        # as far as round-off allows)
        active[idx[~accepted]] = False
        active[idx] &= r2[idx] > tol[idx] ** 2
    return c, np.sqrt(r2)


def refine(
    lab_target: np.ndarray,
    c: np.ndarray,
    model: ForwardModel,
    steps: int = 1,
    c_max: float = 1e5,
    chunk: int = 4096,
) -> np.ndarray:
    """Gauss–Newton refinement steps from good starting coefficients (fast path).

    Each step is taken whole where it lowers the CIELAB residual, halved once
    where only half of it does, and skipped otherwise, so a colour never gets
    worse.  Same mathematics as :func:`gauss_newton`, fewer passes over the
    (chunk, N) arrays.

    Parameters
    ----------
    lab_target : (n, 3) ndarray
        Target CIELAB (relative to ``model.white``).
    c : (n, 3) ndarray
        Starting dimensionless coefficients (not modified).
    model
        The forward model.
    steps
        Gauss–Newton steps.
    c_max
        Bound on ``max |cᵢ|``.
    chunk
        Colours per block.

    Returns
    -------
    (n, 3) ndarray
    """
    out = np.array(c, float, copy=True)

    def work(sl: slice) -> None:
        for _ in range(steps):
            out[sl] = _refine_block(lab_target[sl], out[sl], model, c_max)

    _for_chunks(len(out), chunk, work)
    return out


def _clamp(c: np.ndarray, c_max: float) -> np.ndarray:
    m = np.max(np.abs(c), -1)
    over = m > c_max
    if over.any():
        c[over] *= (c_max / m[over])[:, None]
    return c


def _refine_block(lab_t, c, model: ForwardModel, c_max: float) -> np.ndarray:
    T, W, TW, white = model.T, model.W, model.TW, model.white
    x = c @ T
    q = np.multiply(x, x)
    q += 1.0
    np.sqrt(q, out=q)
    np.reciprocal(q, out=q)  # q = 1/√(1+x²)
    S = x * q
    S *= 0.5
    S += 0.5
    XYZ = S @ W
    np.multiply(q, q, out=S)  # reuse: dS = q³/2
    S *= q
    S *= 0.5
    JX = (S @ TW).reshape(-1, 3, 3)
    res = xyz_to_lab(XYZ, white) - lab_t
    r2 = np.einsum("ni,ni->n", res, res)
    J = np.einsum("ij,nj,nkj->nik", LAB_MATRIX, lab_f_derivative(XYZ, white), JX)
    step = _solve3(J, res)
    best = c.copy()
    todo = np.ones(len(c), bool)
    for alpha in (1.0, 0.5):
        idx = np.flatnonzero(todo)
        if idx.size == 0:
            break
        cn = _clamp(c[idx] - alpha * step[idx], c_max)
        resn = model.lab(model.xyz(cn)) - lab_t[idx]
        good = np.einsum("ni,ni->n", resn, resn) < r2[idx]
        best[idx[good]] = cn[good]
        todo[idx[good]] = False
    return best
