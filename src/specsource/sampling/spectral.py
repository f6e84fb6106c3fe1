"""Spectral mode: rays carrying each pixel's spectrum (``DESIGN.md`` §5), partition-free.

The pixel ``p`` of linear RGB ``c_p`` has spectral radiance ``L_p(λ)``
(W·m⁻²·sr⁻¹·nm⁻¹) from the upsampling model, area ``A_p`` and, as seen from
it, the target's projected solid angle ``F_p``.  Its power through the target
is ``P_p = (∫ L_p dλ)·A_p·F_p``; rays are allocated in proportion to it
(:mod:`specsource.sampling.budget`).

Every ray is computed on its own: file position ``i`` → generation index ``g = π(i)``
(:mod:`specsource.sampling.order`) → its pixel ``p`` and rank ``k`` among the pixel's
``n_p`` rays (:mod:`specsource.sampling.cells`); every uniform it needs is a
counter-based hash (:mod:`specsource.sampling.rng`).  Nothing is computed over a group
of rays, so any range of the file can be produced alone and gives the bytes of a
serial run.

*Stratified* sampling (``sampler="stratified"``, a Latin hypercube per pixel): ray ``k``
gets ``(σ_d(k) + ξ)/n_p`` in dimension ``d``, ``σ_d`` a keyed Feistel bijection of
``[0, n_p)`` per pixel and dimension (:func:`~specsource.sampling.order.stratum`, a
mixed-radix Feistel network with cycle walking) — one
ray in each of the ``n_p`` strata of every dimension, without a sort.  ``"random"``:
independent uniforms.

*Continuous* (``bands=None``): point in the pixel and on the target uniform (stratified),
the wavelength by inverse CDF of a density ``q`` that follows the pixel's spectrum
(piecewise constant: the trapezoid masses of ``L_p`` on :data:`CDF_STEP_NM` steps, or on
1 nm and the file's samples for measured spectra, plus :data:`CDF_FLOOR` of uniform), and
the unbiased ``Φ = L_p(λ)/q(λ) · A_p · G / n_p`` with ``G = cos θ·cos θ_a·A_a/r²``.

*Bands* (``N`` uniform bands, rays at the band centres; docs/spectral.md says why):

1. band counts by *systematic sampling* over the CDF ``C`` of the pixel's colour-corrected
   band weights ``w⁰`` (:func:`~specsource.sampling.bands.xyz_matched_weights`) with one
   keyed uniform ``U_p`` per pixel: ray ``k`` takes the band containing ``(k + U_p)/n_p``,
   so ``m_b = ⌈n_p C_b − U_p⌉ − ⌈n_p C_{b−1} − U_p⌉`` in closed form (``E m_b = n_p w⁰_b/Σw⁰``);
2. the weights corrected again on those counts (prior ``m_b·Σw⁰/n_p``), so that the
   pixel's rays have exactly its XYZ: ``W_b``.  (When the correction would change a band
   by more than :data:`MAX_CORRECTION` — too few rays for the bands the colour needs —
   the pixel keeps its unbiased prior and is counted as inexact.)
3. the scene point and the aperture point drawn *jointly with density ∝ G* — uniform
   proposals accepted with probability ``G/G_max``, ``G_max`` a bound of ``G`` over the
   pixel and the aperture (:func:`_g_bound`), the tries counter-keyed — so that every ray
   of band ``b`` carries the same flux ``Φ = (W_b/m_b)·A_p·F̄_p``, ``F̄_p`` the pixel's mean
   projected solid angle (closed form at 2 × 2 Gauss points).

The pixel's rays then carry exactly ``A_p·F̄_p·Σ_b W_b·(x̄, ȳ, z̄)(λ_b)``: its colour and
its power, and their directions follow the exact angular distribution.

Photometric output multiplies each ray's flux by ``683·ȳ(λ)`` (lm).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.geometry import Scene, Target
from specsource.rays import RAY_DTYPE, RayBatch
from specsource.sampling.bands import Bands, MatchReport, integrate_bands, xyz_matched_weights
from specsource.sampling.cells import CellIndex, find_cell
from specsource.sampling.geometric import projected_solid_angle
from specsource.sampling.kernels import (
    geometry_vector,
    ray_at,
    record_views,
    record_words,
    store_record,
)
from specsource.sampling.order import (
    STRATUM_ROUNDS,
    FilePermutation,
    in_file_order,
    locality_order_into,
    permute_range,
    round_keys,
    stratum,
    stratum_finish,
    stratum_pass,
    stratum_setup,
)
from specsource.sampling.rng import Purpose, hash64, mix64, stream_key, uniform, uniform5, uniforms

__all__ = ["SpectralGenerator", "SpectralPlan", "iter_spectral_rays"]

#: Lumens per watt at 555 nm (the same constant as the spectra module's ``K_M_LM_PER_W``).
K_M = 683.0
#: Wavelength step of the per-pixel tables (CDF, band integrals), nm.
GRID_STEP_NM = 1.0
#: Continuous mode, smooth (upsampled) spectra: step of the wavelength CDF's grid, nm.  The
#: density ``q`` only proposes the wavelength (each ray carries the exact ``L_p(λ)/q(λ)``),
#: so a coarser grid costs a little weight variance, not accuracy; measured spectra keep
#: :attr:`SpectralPlan.grid_nm` (1 nm and the file's samples: no narrow line is lost).
CDF_STEP_NM = 10.0
#: Continuous mode: part of ``q`` spread uniformly over the range, so that ``q > 0`` wherever
#: ``L_p`` may be (a line between two grid nodes is still drawn, with its exact weight).
CDF_FLOOR = 1e-3
#: Band mode: largest relative change of a band's flux the colour correction may make;
#: a pixel needing more (its rays missed bands its colour needs) is reported as inexact.
MAX_CORRECTION = 0.5
#: Per-pixel tables are kept for the whole image when they take at most this many bytes
#: (else they are computed for the pixels each range of rays touches).
TABLE_BUDGET_BYTES = 256 << 20
#: Pixels per table-building step (bounds its temporaries).
TABLE_BLOCK = 4096
#: Without whole-image tables: most rays whose pixels' tables are built at once (bounds the
#: memory of a range to about this many pixels × the table width).
RANGE_TABLE_RAYS = 1 << 15
#: Band mode: most tries of the rejection sampler (reaching it is a vanishing event).
MAX_TRIES = 10_000
#: Stratified dimensions: pixel a, b; aperture u1, u2; wavelength.
_DIMS = 5


@dataclass(frozen=True, eq=False)
class SpectralPlan:
    """Everything fixed before the first ray is drawn.

    Attributes
    ----------
    counts : (H, W) ndarray of int64
        Rays per pixel.
    model
        The per-pixel spectral model (:class:`~specsource.spectra.SpectralCoefficients`),
        flat C-order pixel index, spectra in W·m⁻²·sr⁻¹·nm⁻¹.
    target_xyz : (H·W, 3) ndarray or None
        Band mode: each pixel's XYZ (∫ L·x̄ dλ, radiometric) that its rays reproduce.
    range_nm
        Wavelength range the rays span.
    bands
        The bands, or None for a continuous spectrum.
    sampler
        ``"stratified"`` or ``"random"``.
    photometric
        Fluxes in lm rather than W.
    pixel_area_m2
        ``A_p``.
    match
        Band mode: how exactly the pixels generated so far reach their XYZ (one report,
        filled while generating).
    """

    counts: np.ndarray
    model: Any
    target_xyz: np.ndarray | None
    range_nm: tuple[float, float]
    bands: Bands | None
    sampler: str
    photometric: bool
    pixel_area_m2: float
    match: list[MatchReport] = field(default_factory=list, repr=False)

    @property
    def n_rays(self) -> int:
        """Total rays."""
        return int(self.counts.sum())

    @property
    def grid_nm(self) -> np.ndarray:
        """The 1 nm table grid over the range, with the model's own knots where it has
        them (measured spectra: the file's wavelengths, so that no narrow line is lost)."""
        lo, hi = self.range_nm
        n = round((hi - lo) / GRID_STEP_NM)
        grid = np.linspace(lo, hi, n + 1)
        knots = getattr(self.model, "native_wavelengths_nm", None)
        if knots is None:
            return grid
        k = np.asarray(knots, np.float64)
        return np.union1d(grid, k[(k > lo) & (k < hi)])

    @property
    def cdf_grid_nm(self) -> np.ndarray:
        """Continuous mode: the grid of the per-pixel wavelength CDFs — :attr:`grid_nm` for
        measured spectra, else steps of :data:`CDF_STEP_NM` (the upsampled spectra are
        smooth; the rays' weights are exact either way)."""
        if getattr(self.model, "native_wavelengths_nm", None) is not None:
            return self.grid_nm
        lo, hi = self.range_nm
        return np.linspace(lo, hi, max(1, math.ceil((hi - lo) / CDF_STEP_NM - 1e-9)) + 1)


def mean_projected_solid_angle(
    scene: Scene, target: Target, nx: int, ny: int, pixels: np.ndarray
) -> np.ndarray:
    """``F̄_p``: the target's projected solid angle averaged over each pixel (2 × 2 Gauss).

    Parameters
    ----------
    scene, target
        Geometry.
    nx, ny
        Image size.
    pixels : (P,) ndarray of int
        Flat pixel indices.
    """
    rows, cols = np.divmod(np.asarray(pixels, np.int64), nx)
    out = np.zeros(rows.size)
    off = 0.5 / np.sqrt(3.0)
    for a in (0.5 - off, 0.5 + off):
        for b in (0.5 - off, 0.5 + off):
            pts = scene.pixel_points_mm(
                nx, ny, rows, cols, np.full(rows.size, a), np.full(rows.size, b)
            )
            out += projected_solid_angle(pts, scene, target)
    return out / 4.0


class SpectralGenerator:
    """The rays of a spectral plan, any range of the file on its own.

    Parameters
    ----------
    plan
        From :func:`specsource.sampling.spectral_plan.plan_spectral`.
    scene, target
        Geometry.
    seed, frame
        Key the random numbers and the file order.
    """

    def __init__(
        self, plan: SpectralPlan, scene: Scene, target: Target, *, seed: int, frame: int = 0
    ) -> None:
        from specsource.spectra._colorimetry import cmfs_at

        target.check_one_side_of(scene)
        self.plan, self.scene, self.target = plan, scene, target
        ny, nx = plan.counts.shape
        self.nx, self.ny = nx, ny
        self.n_rays = plan.n_rays
        counts = np.ascontiguousarray(plan.counts, np.int64).reshape(-1)
        self._counts = counts
        self._cells = CellIndex.of(counts)
        self._geo = geometry_vector(scene, target, nx, ny)
        self._order = FilePermutation.of(self.n_rays, seed=seed, frame=frame)
        self._stratified = plan.sampler == "stratified"
        dims = [(Purpose.PIXEL_POINT, 0), (Purpose.PIXEL_POINT, 1), (Purpose.APERTURE_POINT, 0),
                (Purpose.APERTURE_POINT, 1), (Purpose.WAVELENGTH, 0)]  # fmt: skip
        self._jitter = np.array([stream_key(seed, frame, p, d) for p, d in dims], np.uint64)
        self._strata = np.stack(
            [round_keys(seed, frame, Purpose.STRATUM, d, STRATUM_ROUNDS) for d in range(_DIMS)]
        )
        self._accept = np.uint64(stream_key(seed, frame, Purpose.ACCEPT))
        self._retry = np.uint64(stream_key(seed, frame, Purpose.RETRY))
        self._systematic = stream_key(seed, frame, Purpose.SYSTEMATIC)
        self._grid = plan.grid_nm
        self._bands = plan.bands
        if plan.bands is not None:
            self._integrate = plan.bands.integration_matrix(self._grid)
            self._centres = plan.bands.centres_nm
            self._cmf_centres = cmfs_at(self._centres)
            width = 2 * plan.bands.n
        else:
            self._grid = plan.cdf_grid_nm
            width = self._grid.size
        # Sigmoid spectra (jakob2019): each ray computes its pixel's CDF in the kernel.
        self._sigmoid = _sigmoid_inputs(plan.model) if plan.bands is None else None
        # Per-pixel tables: rows of the lit pixels, kept for the whole image when they fit.
        # (The sigmoid path keeps none: no index of its pixels either.)
        self._lit = np.flatnonzero(counts > 0) if self._sigmoid is None else np.zeros(0, np.int64)
        self._row_of = np.full(counts.size if self._sigmoid is None else 0, -1, np.int64)
        self._row_of[self._lit] = np.arange(self._lit.size)
        self._cache = self._lit.size * width * 8 <= TABLE_BUDGET_BYTES
        self._tables: tuple[np.ndarray, np.ndarray] | None = None
        self._lock = threading.Lock()
        self._local = threading.local()  # each generating thread's buffers (_scratch)
        self._inexact = np.zeros(self._lit.size, bool) if plan.bands is not None else None
        self._max_err = 0.0

    # -- per-pixel tables ------------------------------------------------------------------

    def _build(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tables of the given pixels: band mode ``(M, flux)``, continuous ``(cdf, cdf)``."""
        parts_a, parts_b = [], []
        for a in range(0, pixels.size, TABLE_BLOCK):
            ta, tb = self._build_block(pixels[a : a + TABLE_BLOCK])
            parts_a.append(ta)
            parts_b.append(tb)
        if not parts_a:
            w = 2 * self._bands.n if self._bands is not None else self._grid.size
            return np.zeros((0, w)), np.zeros((0, w))
        return np.concatenate(parts_a), np.concatenate(parts_b)

    def _build_block(self, pix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        plan = self.plan
        if self._bands is None:
            values = np.asarray(plan.model.evaluate(self._grid, index=pix))
            if values.dtype not in (np.float32, np.float64):
                values = values.astype(np.float64)
            cdf = np.empty((pix.size, self._grid.size))
            _cdf_rows(np.ascontiguousarray(values), self._grid, CDF_FLOOR, cdf)
            return cdf, cdf
        # Band integrals of max(L, 0) in one compiled pass, in the model's dtype.
        power = integrate_bands(plan.model.evaluate(self._grid, index=pix), self._integrate)
        assert plan.target_xyz is not None  # band plans always carry their colours
        xyz = plan.target_xyz[pix]
        w0, _ = xyz_matched_weights(power, xyz, self._cmf_centres)
        n = self._counts[pix].astype(np.float64)
        u = uniforms(self._systematic, pix)
        # Systematic sampling: ray k takes the band b with M_{b-1} ≤ k < M_b.
        cum, m, prior = np.empty_like(w0), np.empty_like(w0), np.empty_like(w0)
        _systematic_counts(w0, w0.sum(axis=1), n, u, cum, m, prior)
        # A pixel its few bands cannot match keeps its prior (below): no pseudo-inverse.
        w, _ = xyz_matched_weights(prior, xyz, self._cmf_centres, unreachable_as_given=True)
        fbar = mean_projected_solid_angle(self.scene, self.target, self.nx, self.ny, pix)
        factor = K_M * self._cmf_centres[:, 1] if plan.photometric else np.ones(w.shape[1])
        flux = np.empty_like(w)
        inexact = np.empty(w.shape[0], np.bool_)
        err = _corrected_flux(
            w, prior, m, np.ascontiguousarray(xyz, np.float64), self._cmf_centres,
            plan.pixel_area_m2 * fbar, factor, MAX_CORRECTION, flux, inexact,
        )  # fmt: skip
        assert self._inexact is not None
        self._inexact[self._row_of[pix]] = inexact
        self._max_err = max(self._max_err, err)
        return cum, flux

    def _tables_for(self, pix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tables and the table row of each ray's pixel."""
        if self._cache:
            with self._lock:
                if self._tables is None:
                    self._tables = self._build(self._lit)
            return self._tables[0], self._tables[1], self._row_of[pix]
        unique = np.unique(pix)
        ta, tb = self._build(unique)
        return ta, tb, np.searchsorted(unique, pix)

    def match_report(self) -> MatchReport:
        """Band mode: inexact pixels among those generated so far, and the largest error."""
        unmatched = 0 if self._inexact is None else int(self._inexact.sum())
        return MatchReport(unmatched=unmatched, max_relative_error=self._max_err)

    # -- rays ------------------------------------------------------------------------------

    def rays(self, start: int, stop: int) -> RayBatch:
        """File positions ``start:stop`` (the same rays whatever else is generated)."""
        if not 0 <= start <= stop <= self.n_rays:
            raise ValueError(f"rays {start}:{stop} outside 0:{self.n_rays}")
        if self._sigmoid is None and not self._cache and stop - start > RANGE_TABLE_RAYS:
            # Tables per range: build them for a bounded number of rays at a time (the rays
            # of a range do not depend on how it is split).
            parts = [
                self._rays(a, min(stop, a + RANGE_TABLE_RAYS))
                for a in range(start, stop, RANGE_TABLE_RAYS)
            ]
            return RayBatch.concatenate(parts)
        return self._rays(start, stop)

    def _scratch(self, m: int) -> tuple[np.ndarray, ...]:
        """This thread's buffers for a range of ``m`` rays, kept from range to range: fresh
        arrays of a range's 30 MB would cost a page fault every 4 KiB (about 15 ns a ray)."""
        local = self._local
        have = getattr(local, "buffers", None)
        if have is None or have[0].size < m:
            size = max(m, 1)
            have = (
                np.empty(size, np.int64),  # pos
                np.empty(size, np.uint64),  # gen
                np.empty(size, np.int64),  # pix
                np.empty(size, np.uint64),  # the file order's generation indices
                np.empty(size, np.int64),  # the visit order
                np.empty(size, RAY_DTYPE),  # records in visit order
                np.empty(size),  # wavelengths
            )
            local.buffers = have
        return tuple(b[:m] for b in have)

    def _rays(self, start: int, stop: int) -> RayBatch:
        m = stop - start
        # The rays in visit order (by generation index: the rays of a pixel together), and
        # each one's place in the range.  The kernels compute records in this order, with
        # sequential writes, and :func:`_scatter` puts them in file order at the end.
        pos, gen, pix, g, order, tmp, lam = self._scratch(m)
        c = self._cells
        _visit(start, stop, self.n_rays, self._order.keys,
               c.starts, c.guide, c.bucket, pos, gen, pix, g, order)  # fmt: skip
        f32, i32 = record_words(tmp)
        if self._sigmoid is not None:
            self._sigmoid_rays(gen, pix, f32, i32, lam)
        else:
            self._table_rays(gen, pix, f32, i32, lam)
        rec, _, out = record_views(m)  # fresh: the batch leaves with it
        _scatter(pos, i32, out)
        return RayBatch.from_records(rec)

    def _table_rays(
        self, gen: np.ndarray, pix: np.ndarray, f32: np.ndarray, i32: np.ndarray, lam: np.ndarray
    ) -> None:
        """Band mode, or continuous mode with per-pixel tables: the records in visit order."""
        ta, tb, trow = self._tables_for(pix)
        common = (gen, pix, trow, self._cells.starts, self.nx, self._geo, self._jitter,
                  self._strata, self._stratified)  # fmt: skip
        if self._bands is not None:
            _banded(*common, ta, tb, self._centres, self._accept, self._retry, f32, i32)
            return
        weight = np.empty(gen.size)
        _continuous(*common, ta, self._grid, lam, weight, f32, i32)
        # Φ = L_p(λ)/q(λ) · A_p · G/n_p: the kernel gave G/(n_p·q); L_p(λ) from the model
        # (in float64 until the end: G alone may be below float32's range).
        value = np.asarray(self.plan.model.evaluate_at(lam, pix), np.float64)
        flux = weight * value * self.plan.pixel_area_m2
        if self.plan.photometric:
            from specsource.spectra._colorimetry import cmfs_at

            flux *= K_M * cmfs_at(lam)[:, 1]
        f32[:, 6] = flux
        f32[:, 7] = lam

    def _sigmoid_rays(
        self, gen: np.ndarray, pix: np.ndarray, f32: np.ndarray, i32: np.ndarray, lam: np.ndarray
    ) -> None:
        """Continuous mode for sigmoid spectra: no tables, every ray on its own."""
        assert self._sigmoid is not None
        coef, scale, factor = self._sigmoid
        _continuous_sigmoid(
            gen, pix, self._cells.starts, self.nx, self._geo, self._jitter, self._strata,
            self._stratified, coef, scale, factor, self._grid, CDF_FLOOR,
            float(self.plan.pixel_area_m2), lam, f32, i32,
        )  # fmt: skip
        if self.plan.photometric:
            from specsource.spectra._colorimetry import cmfs_at

            f32[:, 6] = f32[:, 6] * (K_M * cmfs_at(lam)[:, 1])


def _sigmoid_inputs(model: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A sigmoid model's coefficients, scale and its factor (illuminant × radiance scale)
    on the 1 nm grid from :data:`FACTOR_START_NM`, or None for any other model."""
    from specsource.spectra._sigmoid_model import SigmoidCoefficients

    if type(model) is not SigmoidCoefficients:
        return None
    wl = np.arange(FACTOR_START_NM, FACTOR_STOP_NM + 1.0)
    f = model._factor(wl)
    factor = np.ones(wl.size) if f is None else np.asarray(f, np.float64)
    return model.coefficients, model.scale, np.ascontiguousarray(factor)


#: Pixel CDFs a sigmoid generator keeps (per range, direct-mapped by pixel index).
CDF_SLOTS = 256
#: Rays per block of the kernels' dimensions (:func:`_block_dims`): loops across the
#: block's rays, which LLVM vectorises.
BLOCK_RAYS = 512
#: The 1 nm table of a sigmoid model's factor covers these wavelengths (the models' domain).
FACTOR_START_NM, FACTOR_STOP_NM = 360.0, 830.0


@nb.njit(cache=True, nogil=True, inline="always")
def _factor_at(factor, lam):  # pragma: no cover
    """The factor at ``λ``, linear between its 1 nm nodes."""
    u = lam - FACTOR_START_NM
    i = min(max(int(np.floor(u)), 0), factor.size - 2)
    w = u - i
    return (1.0 - w) * factor[i] + w * factor[i + 1]


@nb.njit(cache=True, nogil=True, inline="always")
def _sigmoid_value(coef, scale, factor, p, lam):  # pragma: no cover
    """``scale_p · S(t(λ); c_p) · factor(λ)``."""
    t = (lam - 360.0) / (780.0 - 360.0)
    x = (np.float64(coef[p, 0]) * t + coef[p, 1]) * t + coef[p, 2]
    s = 0.5 + 0.5 * x / np.sqrt(1.0 + x * x)
    return scale[p] * s * _factor_at(factor, lam)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sigmoid_nodes(c0, c1, c2, sc, tn, fn, val):  # pragma: no cover
    """``val[c] = sc · S(x) · fn[c]``, ``x = (c0·t + c1)·t + c2`` at ``t = tn[c]``: a sigmoid
    spectrum at the CDF's nodes, as :func:`_sigmoid_value` computes it.

    NumPy's error model: the one divisor, ``√(1 + x²) ≥ 1``, is never 0, and without the
    zero-division check LLVM vectorises the loop (4–5 × faster, the same bits)."""
    for c in range(tn.size):
        t = tn[c]
        x = (c0 * t + c1) * t + c2
        val[c] = sc * (0.5 + 0.5 * x / np.sqrt(1.0 + x * x)) * fn[c]


@nb.njit(cache=True, nogil=True)
def _continuous_sigmoid(
    gen, pix, starts, nx, geo, jitter, strata, stratified, coef, scale, factor, grid, floor,
    area, lam, f32, i32,
):  # fmt: skip  # pragma: no cover
    """:func:`_continuous` with the pixel's CDF (:func:`_cdf_rows` of its sigmoid spectrum on
    ``grid``) built per ray, and the flux ``L_p(λ)/q(λ) · A_p · G/n_p`` in full."""
    m = grid.size
    # A direct-mapped cache of pixel CDFs: the rays of a few pixels interleave in this order.
    cache = np.empty((CDF_SLOTS, m))
    tag = np.full(CDF_SLOTS, -1, np.int64)
    val = np.empty(m)
    # The nodes' t and factor, as _sigmoid_value computes them.
    tn = (grid - 360.0) / (780.0 - 360.0)
    fn = np.empty(m)
    for c in range(m):
        fn[c] = _factor_at(factor, grid[c])
    buf = _block_buffers()
    dims = buf[8]
    weight = np.empty(BLOCK_RAYS)
    for j0 in range(0, gen.size, BLOCK_RAYS):
        _block_dims(gen, pix, starts, jitter, strata, stratified, True, j0, buf)
        j1 = min(gen.size, j0 + BLOCK_RAYS)
        for j in range(j0, j1):
            p = pix[j]
            n, row, col, uw, y0, y1, y2, d0, d1, d2, gw = _continuous_ray(
                dims, j - j0, p, starts, nx, geo
            )
            slot = p % CDF_SLOTS
            cdf = cache[slot]
            if tag[slot] != p:  # the pixel's CDF
                tag[slot] = p
                _sigmoid_nodes(np.float64(coef[p, 0]), np.float64(coef[p, 1]),
                               np.float64(coef[p, 2]), np.float64(scale[p]), tn, fn, val)  # fmt: skip
                _cdf_of(val, grid, floor, cdf)
            wl, h, width = _invert(cdf, grid, uw)
            lam[j] = wl
            weight[j - j0] = gw * h / (width * n)
            store_record(f32, i32, j, y0, y1, y2, d0, d1, d2, 0.0, wl, row, col)
        # L_p(λ) of the block's rays and their flux: a loop LLVM vectorises
        _sigmoid_flux(pix, lam, weight, coef, scale, factor, area, j0, j1, f32)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sigmoid_flux(pix, lam, weight, coef, scale, factor, area, j0, j1, f32):  # pragma: no cover
    """``f32[j, 6] = G/(n_p·q(λ)) · L_p(λ) · A_p`` for the rays ``j0:j1`` (``weight[j − j0]``
    the first factor), ``L_p`` :func:`_sigmoid_value`: the arithmetic of the ray loop."""
    for j in range(j0, j1):
        f32[j, 6] = weight[j - j0] * _sigmoid_value(coef, scale, factor, pix[j], lam[j]) * area


@nb.njit(cache=True, nogil=True, inline="always")
def _invert(cdf, grid, uw):  # pragma: no cover
    """The wavelength where the piecewise-linear ``cdf`` (on ``grid``, 0 to 1) reaches
    ``uw``, and its cell's width ``h`` and mass ``width`` (the density there is width/h)."""
    # The largest lo ≤ size − 2 with cdf[lo] ≤ uw (cdf[0] = 0 ≤ uw; cdf non-decreasing),
    # halving a fixed number of times: no branch to mispredict.
    lo = 0
    size = grid.size - 1
    while size > 1:
        half = size >> 1
        lo = lo + half if cdf[lo + half] <= uw else lo
        size -= half
    width = cdf[lo + 1] - cdf[lo]
    h = grid[lo + 1] - grid[lo]
    frac = min(max((uw - cdf[lo]) / width, 0.0), 1.0)
    return grid[lo] + frac * h, h, width


@nb.njit(cache=True, nogil=True)
def _visit(
    start, stop, n, pkeys, starts, guide, bucket, pos, gen, pix, g, order
):  # pragma: no cover
    """The rays of file positions ``start:stop`` in visit order (:func:`locality_order`:
    by generation index, so the rays of a pixel come together and its look-ups are nearly
    sequential): ray ``i`` is file position ``start + pos[i]``, generation index ``gen[i]``,
    in pixel ``pix[i]``.  Only the order of the work depends on it, never a result.
    ``g`` and ``order`` are buffers of the range's size."""
    m = stop - start
    permute_range(start, stop, n, pkeys, g)
    locality_order_into(g, n, order)
    for i in range(m):
        j = order[i]
        pos[i] = j
        gen[i] = g[j]
        pix[i] = find_cell(np.int64(g[j]), starts, guide, bucket)


@nb.njit(cache=True, nogil=True)
def _scatter(pos, src, dst):  # pragma: no cover
    """``dst[pos[i]] = src[i]``, rows of int32 words (records from visit to file order)."""
    w = src.shape[1]
    for i in range(pos.size):
        j = pos[i]
        for c in range(w):
            dst[j, c] = src[i, c]


@nb.njit(cache=True, nogil=True, inline="always")
def _continuous_ray(dims, i, p, starts, nx, geo):  # pragma: no cover
    """Continuous mode's ray in pixel ``p``, ray ``i`` of its block (``dims``, from
    :func:`_block_dims`): its pixel, the wavelength uniform ``uw`` and :func:`ray_at` of
    the point and aperture dimensions.

    Returns ``(n_p, row, col, uw, y0, y1, y2, d0, d1, d2, G)``."""
    n = starts[p + 1] - starts[p]
    row = p // nx
    col = p - row * nx
    y0, y1, y2, d0, d1, d2, gw = ray_at(
        geo, row, col, dims[0, i], dims[1, i], dims[2, i], dims[3, i]
    )
    return n, row, col, dims[4, i], y0, y1, y2, d0, d1, d2, gw


@nb.njit(cache=True, nogil=True, inline="always")
def _block_buffers():  # pragma: no cover
    """The buffers of :func:`_block_dims` (separate arrays: its vectorised loops may assume
    they do not overlap): each ray's ``k``, ``n`` and :func:`stratum_setup` of its pixel,
    the strata (first passes, then walked) and the dimensions (jitters, then
    ``(σ_d(k) + ξ_d)/n``)."""
    b = BLOCK_RAYS
    return (
        np.empty(b, np.uint64),
        np.empty(b, np.int64),
        np.empty(b, np.uint64),
        np.empty(b, np.uint64),
        np.empty(b, np.uint64),
        np.empty(b, np.uint64),
        np.empty((5, b), np.uint64),
        np.empty((5, b), np.int64),
        np.empty((5, b)),
    )


@nb.njit(cache=True, nogil=True)
def _block_dims(gen, pix, starts, jitter, strata, stratified, five, j0, buf):  # pragma: no cover
    """The dimensions of the rays ``j0 : j0 + BLOCK_RAYS`` (of those there are) into
    ``buf[8][d, i]``: :func:`_dims` of each ray, the same values, a block at a time.  The
    jitters, the permutations' first passes and the divisions are loops without branches
    across the block's rays, which LLVM vectorises (eight 64-bit lanes with AVX-512); the
    rare cycle walks run ray by ray in between.  (A pixel of one ray: its stratum is
    0 = ``k``, as :func:`_dims` takes it.)  Without ``five``, dimension 4 stays 0."""
    kk, nn, sh, mask, q, tw, first, strat, dims = buf
    w = min(BLOCK_RAYS, gen.size - j0)
    _jitter_rows(gen, j0, w, jitter, five, dims)
    if not stratified:
        return
    for i in range(w):
        p = pix[j0 + i]
        n = starts[p + 1] - starts[p]
        s_, m_, q_, t_ = stratum_setup(n, p)
        kk[i] = np.uint64(np.int64(gen[j0 + i]) - starts[p])
        nn[i] = n
        sh[i] = s_
        mask[i] = m_
        q[i] = q_
        tw[i] = t_
    for d in range(5 if five else 4):
        _pass_rows(kk, sh, mask, q, tw, strata[d], first[d], w)
        keys = strata[d]
        fd = first[d]
        sd = strat[d]
        for i in range(w):
            sd[i] = stratum_finish(fd[i], nn[i], sh[i], mask[i], q[i], tw[i], keys)
        _divide_rows(sd, dims[d], nn, w)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _pass_rows(kk, sh, mask, q, tweak, keys, out, w):  # pragma: no cover
    """``out[i] = stratum_pass(kk[i], sh[i], mask[i], q[i], tweak[i], keys)``, ``i < w``."""
    for i in range(w):
        out[i] = stratum_pass(kk[i], sh[i], mask[i], q[i], tweak[i], keys)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _jitter_rows(gen, j0, w, jitter, five, dims):  # pragma: no cover
    """``dims[:, i] = uniform5(jitter, gen[j0 + i], five)``, ``i < w``."""
    for i in range(w):
        xa, xb, x1, x2, xw = uniform5(jitter, gen[j0 + i], five)
        dims[0, i] = xa
        dims[1, i] = xb
        dims[2, i] = x1
        dims[3, i] = x2
        dims[4, i] = xw


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _divide_rows(s, x, n, w):  # pragma: no cover
    """``x[i] = (s[i] + x[i]) / n[i]``, ``i < w``: a stratum and its jitter, scaled."""
    for i in range(w):
        x[i] = (s[i] + x[i]) / n[i]


@nb.njit(cache=True, nogil=True, inline="always")
def _dims(g, k, n, p, jitter, strata, stratified, five):  # pragma: no cover
    """Dimensions 0–3 (and 4 if ``five``, else 0) of ray ``k`` of ``n`` in pixel ``p``:
    ``(σ_d(k) + ξ_d)/n`` or ``ξ_d``, the jitters ``ξ`` from :func:`uniform5`, ray by ray —
    the definition, and the tests' reference for :func:`_block_dims`, which the kernels
    use."""
    xa, xb, x1, x2, xw = uniform5(jitter, g, five)
    if not stratified:
        return xa, xb, x1, x2, xw
    if n <= 1:
        return (k + xa) / n, (k + xb) / n, (k + x1) / n, (k + x2) / n, (k + xw) / n
    sh, mask, q, tw = stratum_setup(n, p)
    kk = np.uint64(k)
    s0 = stratum_pass(kk, sh, mask, q, tw, strata[0])
    s1 = stratum_pass(kk, sh, mask, q, tw, strata[1])
    s2 = stratum_pass(kk, sh, mask, q, tw, strata[2])
    s3 = stratum_pass(kk, sh, mask, q, tw, strata[3])
    s4 = stratum_pass(kk, sh, mask, q, tw, strata[4]) if five else kk
    s0 = stratum_finish(s0, n, sh, mask, q, tw, strata[0])
    s1 = stratum_finish(s1, n, sh, mask, q, tw, strata[1])
    s2 = stratum_finish(s2, n, sh, mask, q, tw, strata[2])
    s3 = stratum_finish(s3, n, sh, mask, q, tw, strata[3])
    s4 = stratum_finish(s4, n, sh, mask, q, tw, strata[4]) if five else k
    return (s0 + xa) / n, (s1 + xb) / n, (s2 + x1) / n, (s3 + x2) / n, (s4 + xw) / n


@nb.njit(cache=True, nogil=True, inline="always")
def _g_bound(geo, row, col):  # pragma: no cover
    """An upper bound of ``G = A_a cos θ cos θ_a / r²`` over a pixel and the aperture.

    With ``D`` the largest distance of an aperture point from the scene plane and ``E``
    that of a pixel point from the aperture plane, ``cos θ ≤ D/r`` and ``cos θ_a ≤ E/r``;
    ``r`` is at least the distance between the pixel's and the aperture's bounding
    spheres and at least the aperture's distance from the scene plane.  Tight for small
    distant apertures (the bound is then ``G`` at the nearest points), valid for any."""
    s = ((col + 0.5) / geo[31] - 0.5) * geo[9]
    t = (0.5 - (row + 0.5) / geo[32]) * geo[10]
    c0 = s * geo[3] + t * geo[6] + geo[0] - geo[14]
    c1 = s * geo[4] + t * geo[7] + geo[1] - geo[15]
    c2 = s * geo[5] + t * geo[8] + geo[2] - geo[16]
    dist = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    r = max(dist - geo[34] - geo[35], geo[36])
    e = abs(c0 * geo[27] + c1 * geo[28] + c2 * geo[29]) + geo[35]
    return geo[30] * min(1.0, geo[33] / r) * min(1.0, e / r) / (r * r) * (1.0 + 1e-9)


@nb.njit(cache=True, nogil=True)
def _banded(
    gen,
    pix,
    trow,
    starts,
    nx,
    geo,
    jitter,
    strata,
    stratified,
    cum,
    flux,
    centres,
    accept,
    retry,
    f32,
    i32,
):  # pragma: no cover
    nb_ = centres.size
    buf = _block_buffers()
    dims = buf[8]
    for j0 in range(0, gen.size, BLOCK_RAYS):
        _block_dims(gen, pix, starts, jitter, strata, stratified, False, j0, buf)
        for j in range(j0, min(gen.size, j0 + BLOCK_RAYS)):
            i = j - j0
            g = gen[j]
            p = pix[j]
            k = np.int64(g) - starts[p]
            t = trow[j]
            band = 0
            while band < nb_ - 1 and k >= cum[t, band]:
                band += 1
            row = p // nx
            col = p - row * nx
            # Try 0: the stratified point; then counter-keyed fresh uniforms until accepted.
            a, b, u1, u2 = dims[0, i], dims[1, i], dims[2, i], dims[3, i]
            bound = _g_bound(geo, row, col)
            y0, y1, y2, d0, d1, d2, gw = ray_at(geo, row, col, a, b, u1, u2)
            tries = 0
            while (
                uniform(accept, mix64(g + np.uint64(tries) * np.uint64(0x9E3779B97F4A7C15))) * bound
                >= gw
            ):
                tries += 1
                if tries >= MAX_TRIES:
                    break
                key = hash64(retry, np.uint64(tries))
                a = uniform(key ^ jitter[0], g)
                b = uniform(key ^ jitter[1], g)
                u1 = uniform(key ^ jitter[2], g)
                u2 = uniform(key ^ jitter[3], g)
                y0, y1, y2, d0, d1, d2, gw = ray_at(geo, row, col, a, b, u1, u2)
            store_record(
                f32, i32, j, y0, y1, y2, d0, d1, d2, flux[t, band], centres[band], row, col
            )


@nb.njit(cache=True, nogil=True)
def _systematic_counts(w0, total, n, u, cum, m, prior):  # pragma: no cover
    """Band mode, step 1: the CDF of each pixel's weights ``w0`` (sums ``total``), the counts
    ``M_b = clip(⌈n_p C_b − U_p⌉, 0, n_p)`` (``M_N = n_p``), the counts ``m_b`` and the
    prior ``m_b·Σw0/n_p``."""
    nb_ = w0.shape[1]
    for q in range(w0.shape[0]):
        div = total[q] if total[q] > 0 else 1.0
        per = total[q] / n[q]
        acc = 0.0
        prev = 0.0
        for b in range(nb_):
            acc += w0[q, b]
            if b == nb_ - 1:
                c = n[q]
            else:
                c = min(max(np.ceil(acc / div * n[q] - u[q]), 0.0), n[q])
            cum[q, b] = c
            m[q, b] = c - prev
            prior[q, b] = (c - prev) * per
            prev = c


@nb.njit(cache=True, nogil=True)
def _corrected_flux(
    w, prior, m, xyz, cmf, scale, factor, max_corr, flux, inexact
):  # pragma: no cover
    """Band mode, step 2: a pixel whose corrected weights ``w`` change a band by more than
    ``max_corr`` or miss its XYZ by more than 1e-6 of ``Y`` keeps its ``prior`` (inexact);
    the flux of a ray of band ``b`` is ``(W_b/m_b)·scale_p·factor_b``.  Returns the largest
    relative XYZ error of the exact pixels."""
    nb_ = w.shape[1]
    worst = 0.0
    for q in range(w.shape[0]):
        bad = False
        for b in range(nb_):
            if prior[q, b] > 0 and abs(w[q, b] / prior[q, b] - 1.0) > max_corr:
                bad = True
        err = 0.0
        for i in range(3):
            t = 0.0
            for b in range(nb_):
                t += w[q, b] * cmf[b, i]
            err = max(err, abs(t - xyz[q, i]))
        err /= max(xyz[q, 1], 1e-300)
        if err > 1e-6:
            bad = True
        inexact[q] = bad
        if not bad:
            worst = max(worst, err)
        for b in range(nb_):
            wb = prior[q, b] if bad else w[q, b]
            flux[q, b] = wb / m[q, b] * scale[q] * factor[b] if m[q, b] > 0 else 0.0
    return worst


@nb.njit(cache=True, nogil=True)
def _continuous(
    gen, pix, trow, starts, nx, geo, jitter, strata, stratified, cdf, grid, lam, weight, f32, i32
):  # pragma: no cover
    buf = _block_buffers()
    dims = buf[8]
    for j0 in range(0, gen.size, BLOCK_RAYS):
        _block_dims(gen, pix, starts, jitter, strata, stratified, True, j0, buf)
        for j in range(j0, min(gen.size, j0 + BLOCK_RAYS)):
            n, row, col, uw, y0, y1, y2, d0, d1, d2, gw = _continuous_ray(
                dims, j - j0, pix[j], starts, nx, geo
            )
            wl, h, width = _invert(cdf[trow[j]], grid, uw)
            lam[j] = wl
            # G/(n·q), q = width/h; the caller multiplies by L_p(λ)·A_p and writes the flux.
            weight[j] = gw * h / (width * n)
            store_record(f32, i32, j, y0, y1, y2, d0, d1, d2, 0.0, wl, row, col)


@nb.njit(cache=True, nogil=True, inline="always")
def _cdf_of(values, grid, floor, out):  # pragma: no cover
    """``out``: the CDF at the grid nodes of the density ``q`` ∝ trapezoid cell masses of
    ``max(values, 0)`` plus ``floor`` × their total spread uniformly (uniform if no power)."""
    m = grid.size
    span = grid[m - 1] - grid[0]
    total = 0.0
    prev = max(np.float64(values[0]), 0.0)
    out[0] = 0.0
    for i in range(1, m):
        cur = max(np.float64(values[i]), 0.0)
        total += 0.5 * (prev + cur) * (grid[i] - grid[i - 1])
        out[i] = total
        prev = cur
    if total > 0.0 and np.isfinite(total):
        add = floor * total / span
        norm = 1.0 / (total * (1.0 + floor))
        for i in range(1, m):
            out[i] = (out[i] + add * (grid[i] - grid[0])) * norm
    else:  # no power: a uniform density
        for i in range(1, m):
            out[i] = (grid[i] - grid[0]) / span
    out[m - 1] = 1.0


@nb.njit(cache=True, nogil=True)
def _cdf_rows(values, grid, floor, out):  # pragma: no cover
    """:func:`_cdf_of` of every row."""
    for r in range(values.shape[0]):
        _cdf_of(values[r], grid, floor, out[r])


@nb.njit(cache=True, nogil=True)
def _strata_np(k, n, keys, pixel, out):  # pragma: no cover
    for i in range(k.size):
        out[i] = stratum(k[i], n, keys, pixel)


def _strata_of(k: np.ndarray, n: int, keys: np.ndarray, pixel: int) -> np.ndarray:
    """``σ(k)`` of the stratified sampler for NumPy callers (tests)."""
    kk = np.ascontiguousarray(k, np.int64)
    out = np.empty(kk.size, np.int64)
    _strata_np(kk, np.int64(n), keys, np.int64(pixel), out)
    return out


def iter_spectral_rays(
    plan: SpectralPlan,
    scene: Scene,
    target: Target,
    *,
    seed: int,
    chunk_rays: int = 1 << 18,
    frame: int = 0,
    workers: int | None = None,
    start: int = 0,
    stop: int | None = None,
) -> Iterator[RayBatch]:
    """The rays of a spectral plan in file order, in chunks.

    Parameters
    ----------
    plan
        From :func:`specsource.sampling.spectral_plan.plan_spectral`.
    scene, target
        Geometry.
    seed, frame
        Key the random numbers and the file order.
    chunk_rays
        Most rays per batch.
    workers
        Threads; the output does not depend on it.
    start, stop
        File positions wanted (default: all).

    Yields
    ------
    RayBatch
        The concatenation is the file's rays ``start:stop`` whatever ``chunk_rays`` and
        ``workers``.  Band mode: ``plan.match`` holds the colour report afterwards.
    """
    gen = SpectralGenerator(plan, scene, target, seed=seed, frame=frame)
    stop = gen.n_rays if stop is None else min(int(stop), gen.n_rays)
    yield from in_file_order(
        lambda r: gen.rays(*r), max(0, int(start)), stop, chunk_rays=chunk_rays, workers=workers
    )
    if plan.bands is not None:
        plan.match[:] = [gen.match_report()]
