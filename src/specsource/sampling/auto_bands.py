"""``--bands auto``: the fewest bands, over the narrowest range, that represent a scene.

The scene's spectra are examined on a power-weighted systematic sample of its
pixels (at most ``max_pixels``), within the allowed range (``--wavelength-range``).
The range is first trimmed from each end, in 5 nm steps, while the power cut off
stays within ``tolerance / 4`` of the scene's power in the range (at most half
the tolerance in all).  For ``N = 1, 2, ...`` the error of ``N`` bands is

    e(N) = mean over the sampled pixels of ∫ |L_p − Π_N L_p| dλ / ∫ L_p dλ
           + the fraction of power trimmed off the allowed range ,

``Π_N L`` being the band averages of ``L`` (what ``N`` bands can say about a
spectrum); the smallest ``N`` with ``e(N) ≤ tolerance`` is found by bisection
(``e`` falls with ``N``, about as ``1/N`` for smooth spectra, so the default
tolerance of 0.05 gives some twenty bands for natural scenes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from specsource.sampling.bands import Bands, uniform_bands

__all__ = ["AutoBands", "choose_bands"]


@dataclass(frozen=True)
class AutoBands:
    """What ``--bands auto`` chose, and why.

    Attributes
    ----------
    bands
        The chosen bands.
    error
        ``e(N)`` of the choice.
    error_one_fewer
        ``e(N − 1)`` (above the tolerance, which is why ``N − 1`` was not enough), or
        None for ``N = 1``.
    trimmed_fraction
        Power outside the chosen range.
    pixels_examined
        Pixels whose spectra were examined.
    tolerance
        The tolerance asked for.
    """

    bands: Bands
    error: float
    error_one_fewer: float | None
    trimmed_fraction: float
    pixels_examined: int
    tolerance: float

    def describe(self) -> str:
        """One line for the user."""
        lo, hi = self.bands.edges_nm[0], self.bands.edges_nm[-1]
        why = (
            f"; {self.bands.n - 1} bands would give {self.error_one_fewer:.3g}"
            if self.error_one_fewer is not None
            else ""
        )
        return (
            f"--bands auto chose {self.bands.n} bands over {lo:g}-{hi:g} nm: relative spectral error "
            f"{self.error:.3g} <= tolerance {self.tolerance:g}{why} "
            f"({self.trimmed_fraction:.2%} of the power lies outside the range; {self.pixels_examined} pixels examined)"
        )

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly record."""
        return {
            "bands": self.bands.n,
            "range_nm": [float(self.bands.edges_nm[0]), float(self.bands.edges_nm[-1])],
            "error": self.error,
            "error_one_fewer": self.error_one_fewer,
            "trimmed_fraction": self.trimmed_fraction,
            "pixels_examined": self.pixels_examined,
            "tolerance": self.tolerance,
        }


def _sample_pixels(power: np.ndarray, k: int) -> np.ndarray:
    """Power-weighted systematic sample of pixel indices (deterministic)."""
    lit = np.flatnonzero(power > 0)
    if lit.size <= k:
        return lit
    cdf = np.cumsum(power[lit])
    picks = np.searchsorted(cdf, (np.arange(k) + 0.5) / k * cdf[-1])
    return np.unique(lit[np.minimum(picks, lit.size - 1)])


def choose_bands(
    model: object,
    power: np.ndarray,
    range_nm: tuple[float, float],
    tolerance: float,
    *,
    max_bands: int = 400,
    max_pixels: int = 2048,
) -> AutoBands:
    """Pick the band count and range for a scene.

    Parameters
    ----------
    model
        The per-pixel spectral model (``evaluate(wavelengths_nm, index=...)``).
    power : (P,) array_like
        Pixel power (flat index as the model's), the sampling weight.
    range_nm
        The widest range allowed.
    tolerance
        Largest relative error ``e(N)``.
    max_bands
        Give up above this many bands (then ``max_bands`` is returned).
    max_pixels
        Pixels examined at most.
    """
    p = np.asarray(power, np.float64).reshape(-1)
    idx = _sample_pixels(p, max_pixels)
    lo_nm, hi_nm = float(range_nm[0]), float(range_nm[1])
    grid = np.arange(np.floor(lo_nm), np.ceil(hi_nm) + 0.5, 1.0)
    knots = getattr(model, "native_wavelengths_nm", None)
    if knots is not None:  # measured spectra: their own samples too (a narrow line stays)
        grid = np.union1d(grid, np.asarray(knots, np.float64))
        grid = grid[(grid >= 360.0) & (grid <= 830.0)]
    spectra = np.maximum(np.asarray(model.evaluate(grid, index=idx), np.float64), 0.0)  # type: ignore[attr-defined]
    if idx.size == 0 or not np.any(spectra):
        bands = uniform_bands(1, (lo_nm, hi_nm))
        return AutoBands(bands, 0.0, None, 0.0, int(idx.size), tolerance)
    # Only the allowed range counts; each sampled pixel stands for an equal share of its power.
    keep = (grid >= lo_nm) & (grid <= hi_nm)
    grid, spectra = grid[keep], spectra[:, keep]
    spectra /= np.maximum(np.trapezoid(spectra, grid, axis=1), 1e-300)[:, None]
    scene = spectra.mean(axis=0)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (scene[1:] + scene[:-1]) * np.diff(grid))])
    budget = tolerance / 4  # per end: trimming takes at most half the tolerance

    def at(nm: float) -> float:
        return float(np.interp(nm, grid, cum))

    lo = lo_nm
    while lo + 5 < hi_nm and at(lo + 5) <= budget:
        lo += 5
    hi = hi_nm
    while hi - 5 > lo and cum[-1] - at(hi - 5) <= budget:
        hi -= 5
    trimmed = at(lo) + float(cum[-1]) - at(hi)
    sel = (grid >= lo) & (grid <= hi)
    g = grid[sel]
    s = spectra[:, sel]
    n_pix = s.shape[0]

    def error(n: int) -> float:
        bands = uniform_bands(n, (lo, hi))
        b = bands.integration_matrix(g)
        means = (s @ b.T) / bands.width_nm  # band averages
        which = np.clip(np.searchsorted(bands.edges_nm, g, side="right") - 1, 0, n - 1)
        return float(np.trapezoid(np.abs(s - means[:, which]), g, axis=1).mean()) + trimmed

    # e(N) falls with N (about as 1/N for smooth spectra): bisect for the first N within tolerance.
    if error(max_bands) > tolerance:
        return AutoBands(
            uniform_bands(max_bands, (lo, hi)),
            error(max_bands),
            None,
            trimmed,
            int(n_pix),
            tolerance,
        )
    lo_n, hi_n = 0, max_bands  # error(hi_n) <= tolerance; lo_n = 0 stands for "too few"
    while hi_n - lo_n > 1:
        mid = (lo_n + hi_n) // 2
        if error(mid) <= tolerance:
            hi_n = mid
        else:
            lo_n = mid
    fewer = error(hi_n - 1) if hi_n > 1 else None
    return AutoBands(
        uniform_bands(hi_n, (lo, hi)), error(hi_n), fewer, trimmed, int(n_pix), tolerance
    )
