"""Spectral mode: rays carrying each pixel's spectrum (``DESIGN.md`` §5).

The pixel ``p`` of linear RGB ``c_p`` has spectral radiance ``L_p(λ)``
(W·m⁻²·sr⁻¹·nm⁻¹) from the upsampling model, area ``A_p`` and, as seen from
it, the target's projected solid angle ``F_p``.  Its power through the target
is ``P_p = (∫ L_p dλ)·A_p·F_p``; rays are allocated in proportion to it
(:mod:`specsource.sampling.budget`).

Each ray of the pixel gets a point in the pixel, a point on the target and a
wavelength, stratified over the pixel's ``n_p`` rays (Latin hypercube: sample
``k`` of each dimension falls in its own ``1/n_p`` stratum, strata assigned by
an independent random permutation per dimension) or independent
(``sampler="random"``).  Its geometric weight is ``G = cos θ·cos θ_a·A_a/r²``.

*Continuous* (``bands=None``): the wavelength is drawn from the pixel's own
spectrum (inverse CDF of ``L_p`` on a 1 nm grid, piecewise-constant density
``q``), and the flux is the unbiased ``Φ = L_p(λ)/q(λ) · A_p · G / n_p``.

*Bands*: ``N`` uniform bands; the ray takes its band's centre wavelength, bands
chosen over the CDF of the pixel's colour-corrected band weights
(:func:`~specsource.sampling.bands.xyz_matched_weights`), the weights then
corrected again on the bands the rays actually took, so that the pixel's rays
have exactly the pixel's XYZ.  (When a pixel has too few rays for the bands its
colour needs — the correction would change a band's flux by more than
:data:`MAX_CORRECTION` — it keeps its uncorrected, unbiased weights and is
counted as inexact.)  Within a (pixel, band) group the geometric
weights are normalised to the pixel's mean ``Ḡ_p``:
``Φ = (W_b/m_b) · A_p · G·Ḡ_p/Ḡ_{p,b}``, so the colour does not depend on which
aperture points each band drew, while the pixel's total
``A_p·Ḡ_p·Σ W_b`` stays an unbiased estimate of its power.

Photometric output multiplies each ray's flux by ``683·ȳ(λ)`` (lm).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from specsource.geometry import Scene, Target
from specsource.parallel.threads import ordered_map
from specsource.rays import RayBatch
from specsource.sampling.bands import Bands, MatchReport, xyz_matched_weights
from specsource.sampling.blocks import BlockTask, block_tasks
from specsource.sampling.geometric import ray_geometry
from specsource.sampling.rng import Purpose

__all__ = ["SpectralPlan", "iter_spectral_rays", "lhs"]

#: Lumens per watt at 555 nm (the same constant as the spectra module's ``K_M_LM_PER_W``).
K_M = 683.0
#: Wavelength step of the per-pixel tables (CDF, band integrals), nm.
GRID_STEP_NM = 1.0
#: Band mode: largest relative change of a band's flux the colour correction may make;
#: a pixel needing more (its rays missed bands its colour needs) is reported as inexact.
MAX_CORRECTION = 0.5
#: Most rays per generation task in spectral mode.
SPECTRAL_TASK_RAYS = 1 << 16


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
        Band mode: how exactly each chunk's pixels reached their XYZ (filled while
        generating).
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
        """The 1 nm table grid over the range."""
        lo, hi = self.range_nm
        n = round((hi - lo) / GRID_STEP_NM)
        return np.linspace(lo, hi, n + 1)


def lhs(key: np.ndarray, jitter: np.ndarray, group_start: np.ndarray, group_size: np.ndarray) -> np.ndarray:
    """One stratified (Latin hypercube) dimension for rays grouped by pixel.

    Ray ``k`` of a group of ``n`` gets ``(π(k) + ξ_k)/n``, ``π`` the uniformly random
    permutation of the group that sorts its ``key`` values and ``ξ`` the jitter:
    every stratum ``[j/n, (j+1)/n)`` holds exactly one ray of the group, and each
    ray is marginally uniform on [0, 1).

    Parameters
    ----------
    key, jitter : (N,) ndarray
        Independent uniform draws per ray.
    group_start : (N,) ndarray of int
        Index of the first ray of each ray's group (rays of a group are contiguous).
    group_size : (N,) ndarray of int
        ``n`` of each ray's group.
    """
    n = key.size
    # Sort by group, then by key, in one float sort: groups start at distinct ray indices
    # at least one apart, so ``start + key`` (key < 1) orders by group first.
    order = np.argsort(group_start + key)
    perm = np.empty(n, np.int64)
    perm[order] = np.arange(n)
    perm -= group_start  # rank of the ray's key within its group: a random permutation
    return (perm + jitter) / group_size


def _cell_reps(flat: np.ndarray, task: BlockTask) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (block-local flat index) of a whole-pixel task and their ray counts."""
    ends = np.cumsum(flat)
    c0, c1 = (int(v) for v in np.searchsorted(ends, [task.start, task.stop - 1], side="right"))
    cells = np.arange(c0, c1 + 1)
    reps = flat[cells]
    return cells[reps > 0], reps[reps > 0]


def iter_spectral_rays(
    plan: SpectralPlan,
    scene: Scene,
    target: Target,
    *,
    seed: int,
    chunk_rays: int = 1 << 18,
    frame: int = 0,
    workers: int | None = None,
) -> Iterator[tuple[RayBatch, np.ndarray]]:
    """Generate the rays of a spectral plan in chunks, with their file-order keys.

    Parameters
    ----------
    plan
        From :func:`specsource.sampling.spectral_plan.plan_spectral`.
    scene, target
        Geometry.
    seed, frame
        Stream keys.
    chunk_rays
        About how many rays per chunk (chunks hold whole pixels).
    workers
        Threads; the output does not depend on it.

    Yields
    ------
    batch : RayBatch
    keys : (N,) ndarray of float64
    """
    from specsource.spectra._colorimetry import cmfs_at

    target.check_one_side_of(scene)
    ny, nx = plan.counts.shape
    grid = plan.grid_nm
    stratified = plan.sampler == "stratified"
    bands = plan.bands
    if bands is not None:
        integrate = bands.integration_matrix(grid)
        centres = bands.centres_nm
        cmf_centres = cmfs_at(centres)

    def generate(task: BlockTask) -> tuple[RayBatch, np.ndarray]:
        rows, cols = task.pixel_slice()
        counts = plan.counts[rows, cols]
        bw = counts.shape[1]
        cells, reps = _cell_reps(counts.reshape(-1), task)
        n = task.n
        starts = np.repeat(np.cumsum(reps) - reps, reps)
        sizes = np.repeat(reps, reps)
        group = np.repeat(np.arange(cells.size), reps)
        row_c = rows.start + cells // bw
        col_c = cols.start + cells % bw
        pixel = row_c * nx + col_c  # global flat pixel index
        row, col = np.repeat(row_c, reps), np.repeat(col_c, reps)

        def uniform(purpose: Purpose, dims: int) -> list[np.ndarray]:
            # Two draws per ray and dimension, laid out ray by ray so that a chunk's draws
            # are the same whatever the chunking.
            u = task.rng(seed, purpose, 2 * dims, frame=frame).random((n, 2 * dims))
            if stratified:
                return [lhs(u[:, 2 * i], u[:, 2 * i + 1], starts, sizes) for i in range(dims)]
            return [u[:, 2 * i + 1] for i in range(dims)]

        a, b = uniform(Purpose.PIXEL_POINT, 2)
        u1, u2 = uniform(Purpose.APERTURE_POINT, 2)
        (uw,) = uniform(Purpose.WAVELENGTH, 1)
        keys = task.rng(seed, Purpose.ORDER_KEY, 1, frame=frame).random(n)
        x = scene.pixel_points_mm(nx, ny, row, col, a, b).T
        y = target.sample_points_mm(u1, u2).T
        d, g = ray_geometry(x, y, scene, target)

        spectra = plan.model.evaluate(grid, index=pixel).astype(np.float64)  # (pixels, G)
        spectra = np.maximum(spectra, 0.0)
        if bands is None:
            wl, flux = _continuous(spectra, grid, group, uw, plan, pixel, reps, g)
        else:
            assert plan.target_xyz is not None  # band plans always carry their colours
            xyz = plan.target_xyz[pixel]
            wl, flux = _banded(spectra @ integrate.T, xyz, cmf_centres, centres, group, reps, uw, g, plan)
        if plan.photometric:
            flux = flux * (K_M * cmfs_at(wl)[:, 1])
        batch = RayBatch(
            x_mm=y[0], y_mm=y[1], z_mm=y[2], l=d[0], m=d[1], n=d[2], flux=flux, wavelength_nm=wl, row=row, col=col
        )
        return batch, keys

    # A spectral ray needs several times the temporaries of an rgb3 ray: smaller tasks keep the
    # memory of the tasks in flight (threads × window) bounded; the output does not change.
    tasks = block_tasks(plan.counts, min(chunk_rays, SPECTRAL_TASK_RAYS), whole_pixels=True)
    yield from ordered_map(generate, tasks, workers=workers)


def _continuous(
    spectra: np.ndarray,
    grid: np.ndarray,
    group: np.ndarray,
    u: np.ndarray,
    plan: SpectralPlan,
    pixel: np.ndarray,
    reps: np.ndarray,
    g: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Wavelengths drawn from each pixel's spectrum (piecewise-constant pdf) and fluxes."""
    h = np.diff(grid)
    cell_power = 0.5 * (spectra[:, 1:] + spectra[:, :-1]) * h  # (pixels, G-1)
    total = cell_power.sum(axis=1)
    cdf = np.cumsum(cell_power, axis=1) / np.where(total > 0, total, 1.0)[:, None]
    cdf[:, -1] = 1.0
    # One search over all pixels: offset each pixel's CDF by its index.
    offset = np.arange(spectra.shape[0])[:, None] * 2.0
    k = np.searchsorted((cdf + offset).reshape(-1), u + 2.0 * group, side="right")
    k = np.minimum(k - group * cdf.shape[1], cdf.shape[1] - 1)
    lo_cdf = np.where(k > 0, cdf[group, np.maximum(k - 1, 0)], 0.0)
    frac = (u - lo_cdf) / np.maximum(cdf[group, k] - lo_cdf, 1e-300)
    wl = grid[k] + np.clip(frac, 0.0, 1.0) * h[k]
    q = cell_power[group, k] / (h[k] * total[group])  # pdf of the drawn wavelength, nm⁻¹
    value = plan.model.evaluate_at(wl, pixel[group]).astype(np.float64)
    flux = value / q * (plan.pixel_area_m2 * g / reps[group])
    return wl, flux


def _banded(
    band_power: np.ndarray,
    target_xyz: np.ndarray,
    cmf_centres: np.ndarray,
    centres: np.ndarray,
    group: np.ndarray,
    reps: np.ndarray,
    u: np.ndarray,
    g: np.ndarray,
    plan: SpectralPlan,
) -> tuple[np.ndarray, np.ndarray]:
    """Band choice over the colour-corrected weights, then the exact correction and fluxes."""
    n_bands = centres.size
    w0, _ = xyz_matched_weights(band_power, target_xyz, cmf_centres)
    cdf = np.cumsum(w0, axis=1)
    total = cdf[:, -1]
    cdf = cdf / np.where(total > 0, total, 1.0)[:, None]
    cdf[:, -1] = 1.0
    offset = np.arange(w0.shape[0])[:, None] * 2.0
    band = np.searchsorted((cdf + offset).reshape(-1), u + 2.0 * group, side="right") - group * n_bands
    band = np.clip(band, 0, n_bands - 1)
    # Skip bands of zero weight that a rounding edge could select.
    band = np.where(w0[group, band] > 0, band, np.argmax(w0[group] > 0, axis=1))
    m = np.zeros_like(w0)
    np.add.at(m, (group, band), 1.0)
    prior = m * (total / reps)[:, None]
    w, _ = xyz_matched_weights(prior, target_xyz, cmf_centres)
    # A pixel whose rays missed bands its colour needs could only be matched by inflating
    # the bands it has: it keeps its prior (the unbiased estimate of its band powers).
    active = prior > 0
    ratio = np.where(active, w / np.where(active, prior, 1.0), 1.0)
    err = np.abs(w @ cmf_centres - target_xyz).max(axis=1) / np.maximum(target_xyz[:, 1], 1e-300)
    inexact = (np.abs(ratio - 1.0) > MAX_CORRECTION).any(axis=1) | (err > 1e-6)
    w[inexact] = prior[inexact]
    exact_err = err[~inexact]
    plan.match.append(
        MatchReport(unmatched=int(inexact.sum()), max_relative_error=float(exact_err.max(initial=0.0)))
    )
    # Normalise G within each (pixel, band) group to the pixel's mean.
    gsum_pb = np.zeros_like(w0)
    np.add.at(gsum_pb, (group, band), g)
    gmean_p = np.bincount(group, weights=g, minlength=w0.shape[0]) / reps
    per_ray = w[group, band] / gsum_pb[group, band] * g * gmean_p[group]
    return centres[band], per_ray * plan.pixel_area_m2
