"""The prism's verdict: how well a setting's rays carry the spectrum of a white patch.

A white slit (:data:`specsource.bench.scene.SLIT_SIZE_PX`, code value 255, one pixel high;
DESIGN's manual geometry, 300 mm wide at 10 m) is converted with the setting and traced
through the 60° Schott F2 prism at minimum deviation for 550 nm and its ideal camera lens
(:class:`specsource.preview.systems.PrismSystem`, optiland).  Each wavelength images the slit
at its own height, so the flux profile down the picture *is* the dispersed spectrum.

**Reference** — the same slit as a continuous spectrum (``jakob2019``, emission, stratified,
:data:`REFERENCE_RAYS_PER_PIXEL` rays per pixel): for white, the working space's white,
CIE D65.  Its render fixes where each wavelength lands: the centroid height ``y(λ)`` of each
5 nm bin of ray wavelengths, interpolated to the bin edges 380, 385, …, 780 nm.

**Error** — the picture is cut at the heights ``y(380), y(385), …, y(780)`` into 80 bins, 5 nm
of the reference spectrum each (a 5 nm spectrometer), plus one bin for everything outside;
``p_k`` is the fraction of the setting's flux in bin ``k``, ``r_k`` the reference's, and the
error is the *misplaced fraction* ``½ Σ_k |p_k − r_k|``
(:func:`specsource.bench.metrics.misplaced_fraction`): the share of the light that lands at
the wrong wavelength — 0 for the reference spectrum, about 0.95 for three lines.  The
reference's own floor (a second reference, another seed) is reported with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BIN_NM", "REFERENCE_RAYS_PER_PIXEL", "DispersionBench", "dispersion_errors"]

#: Width of the spectrometer bins, nm.
BIN_NM = 5.0
#: Rays per slit pixel of the reference continuous source.
REFERENCE_RAYS_PER_PIXEL = 2000
_RANGE_NM = (380.0, 780.0)
_ROW_MM = 0.002
_MARGIN_MM = 0.1
_FOCUS_NM = 550.0


@dataclass
class DispersionBench:
    """The slit, the prism and the reference, ready to score settings.

    Use :meth:`prepare` (builds the reference), then :meth:`error` per setting.
    """

    work_dir: Path
    seed: int = 1
    reference_rays_per_pixel: int = REFERENCE_RAYS_PER_PIXEL

    def prepare(self) -> None:
        """Write the slit, build the reference and the spectrometer bins.

        Raises
        ------
        specsource.preview.systems.MissingDependencyError
            Without optiland.
        """
        from specsource.bench.grid import BASELINE
        from specsource.bench.scene import write_slit
        from specsource.preview import make_system, render
        from specsource.preview.renderer import ImageGrid
        from specsource.preview.studies import prism_metrics

        self.work_dir.mkdir(parents=True, exist_ok=True)
        self.system = make_system("prism", focus_wavelength_nm=_FOCUS_NM)
        self.slit = write_slit(self.work_dir)
        reference = self._convert(BASELINE, "reference", self.reference_rays_per_pixel, self.seed)
        coarse = render(reference, self.system, grid="auto", spectral=True)
        bands = prism_metrics(coarse)["bands"]
        wl = np.array([b["wavelength_nm"] for b in bands])
        y = np.array([b["centroid_y_mm"] for b in bands])
        self.edges_nm = np.arange(_RANGE_NM[0], _RANGE_NM[1] + 1e-9, BIN_NM)
        self.edges_y_mm = _interp_linear(self.edges_nm, wl, y)
        lo, hi = float(self.edges_y_mm.min()), float(self.edges_y_mm.max())
        g = coarse.grid
        self.grid = ImageGrid(
            x_min_mm=g.x_min_mm,
            y_max_mm=hi + _MARGIN_MM,
            pixel_width_mm=g.nx * g.pixel_width_mm,
            pixel_height_mm=_ROW_MM,
            nx=1,
            ny=math.ceil((hi - lo + 2 * _MARGIN_MM) / _ROW_MM),
            kind="fixed",
        )
        self.reference = self._fractions(reference)
        floor = self._convert(BASELINE, "reference-2", self.reference_rays_per_pixel, self.seed + 1)
        self.floor = self.score(floor)
        for p in (reference, floor):
            _remove(p)

    def _convert(self, setting: Any, name: str, rays_per_pixel: int, seed: int) -> Path:
        from specsource import convert
        from specsource.bench.scene import SLIT_GEOMETRY_OPTIONS

        options = {**setting.convert_options(), "rays_per_pixel": rays_per_pixel}
        out = self.work_dir / f"slit-{name}.npy"
        convert(self.slit, out, seed=seed, **SLIT_GEOMETRY_OPTIONS, **options)
        return out

    def _fractions(self, rayfile: Path) -> np.ndarray:
        """Fraction of the flux in each spectrometer bin, and outside them (last entry)."""
        from specsource.preview import render

        result = render(rayfile, self.system, grid=self.grid, spectral=True)
        rows = result.band_flux_image().sum(axis=(0, 2))
        g = self.grid
        tops = g.y_max_mm - np.arange(g.ny + 1) * g.pixel_height_mm  # decreasing
        above = np.concatenate([[0.0], np.cumsum(rows)])  # flux above each row boundary
        at_edges = np.interp(self.edges_y_mm, tops[::-1], above[::-1])
        per_bin = np.abs(np.diff(at_edges))
        total = float(result.stats.flux_out)
        if not total > 0:
            return np.r_[np.zeros(per_bin.size), 1.0]
        return np.r_[per_bin / total, max(0.0, 1.0 - float(per_bin.sum()) / total)]

    def score(self, rayfile: Path) -> float:
        """Misplaced fraction of a slit ray file against the reference."""
        from specsource.bench.metrics import misplaced_fraction

        return misplaced_fraction(self._fractions(rayfile), self.reference)

    def error(self, setting: Any) -> float:
        """Convert the slit with ``setting`` and score it."""
        path = self._convert(setting, setting.key, setting.rays_per_pixel, self.seed)
        try:
            return self.score(path)
        finally:
            _remove(path)


def _interp_linear(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``np.interp`` continued linearly past both ends."""
    out = np.interp(x, xp, fp)
    lo, hi = x < xp[0], x > xp[-1]
    out[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
    out[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return out


def _remove(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.with_name(path.name + ".json").unlink(missing_ok=True)  # its sidecar


def dispersion_errors(
    settings: Sequence[Any],
    work_dir: str | Path,
    *,
    seed: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[str, float | None], dict[str, Any]]:
    """The prism error of every setting.

    Returns
    -------
    errors : dict
        Setting key → misplaced fraction (None for all without optiland).
    info : dict
        ``available``, ``reference_floor``, ``bins``, ``seconds``, or ``reason``.
    """
    import time

    from specsource.bench.scene import SLIT_SIZE_PX
    from specsource.preview.systems import MissingDependencyError

    start = time.perf_counter()
    bench = DispersionBench(Path(work_dir), seed=seed)
    try:
        bench.prepare()
    except MissingDependencyError as exc:
        return {s.key: None for s in settings}, {"available": False, "reason": str(exc)}
    errors: dict[str, float | None] = {}
    for k, s in enumerate(settings):
        errors[s.key] = bench.error(s)
        if progress is not None:
            progress(k + 1, len(settings))
    info = {
        "available": True,
        "reference_floor": bench.floor,
        "bins": int(bench.edges_nm.size - 1),
        "bin_nm": BIN_NM,
        "dispersion_mm": float(abs(bench.edges_y_mm[-1] - bench.edges_y_mm[0])),
        "slit_px": list(SLIT_SIZE_PX),
        "reference_rays_per_pixel": bench.reference_rays_per_pixel,
        "seconds": time.perf_counter() - start,
    }
    return errors, info
