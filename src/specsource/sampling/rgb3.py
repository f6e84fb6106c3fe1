"""Three-colour compatibility mode: the TracePro Bitmap Source Utility's algorithm.

``DESIGN.md`` §4, exactly:

* rays per pixel and channel ``N = max(1, ⌊C·M/255 + ½⌋)`` for a code value
  ``C > 0``, none for ``C = 0`` (nor for a fully transparent pixel, nor where
  the channel's flux ``w_c·L(C)`` is not positive);
* each ray: a uniform random point in the pixel, an independent uniform random
  point on the target, the channel's wavelength and the flux
  ``Φ = w_c · L(C) · (cos θ / π) · Ω / N`` with ``Ω = cos θ_a · A_a / r²`` and
  ``L(C) = k·(C/255)^γ + L0`` (no pixel area, as in the manual).

Rays are generated block by block (64 × 64 pixels, :mod:`specsource.sampling.rng`)
in chunks of bounded size; within a block they are ordered by pixel (row-major),
then channel, then sample.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from specsource.geometry import Scene, Target
from specsource.parallel.threads import ordered_map
from specsource.rays import RayBatch
from specsource.sampling.blocks import BlockTask, block_tasks
from specsource.sampling.options import Rgb3Options
from specsource.sampling.rng import Purpose

__all__ = ["Rgb3Plan", "iter_rgb3_rays", "luminance", "plan_rgb3", "rays_per_channel"]


def rays_per_channel(code: np.ndarray, rays_per_pixel: int) -> np.ndarray:
    """The manual's count rule ``N = max(1, ⌊C·M/255 + ½⌋)`` for ``C > 0``, else 0.

    Computed in exact integer arithmetic: ``⌊C·M/255 + ½⌋ = ⌊(2·C·M + 255) / 510⌋``.

    Parameters
    ----------
    code : array_like of int
        8-bit code values 0–255.
    rays_per_pixel
        ``M`` ≥ 1.

    Returns
    -------
    ndarray of int64
        Rays for each code value.
    """
    c = np.asarray(code, dtype=np.int64)
    n = (2 * c * int(rays_per_pixel) + 255) // 510
    return np.where(c > 0, np.maximum(n, 1), 0)


def luminance(code: np.ndarray, options: Rgb3Options) -> np.ndarray:
    """The manual's luminance mapping ``L(C) = k·(C/255)^γ + L0`` (float64)."""
    c = np.asarray(code, dtype=np.float64) / 255.0
    return options.luminance_scale * c**options.luminance_gamma + options.luminance_offset


@dataclass(frozen=True)
class Rgb3Plan:
    """Ray counts fixed before any ray is drawn.

    Attributes
    ----------
    counts : (H, W, 3) ndarray of int64
        Rays per pixel and channel.
    radiance : (H, W, 3) ndarray of float64
        ``w_c · L(C)`` per pixel and channel.
    """

    counts: np.ndarray
    radiance: np.ndarray

    @property
    def n_rays(self) -> int:
        """Total number of rays."""
        return int(self.counts.sum())

    def rays_per_wavelength(self) -> tuple[int, int, int]:
        """Rays of the red, green and blue channel."""
        return tuple(int(v) for v in self.counts.sum(axis=(0, 1)))  # type: ignore[return-value]


def plan_rgb3(code: np.ndarray, alpha: np.ndarray | None, options: Rgb3Options) -> Rgb3Plan:
    """Fix the ray counts of an image.

    Parameters
    ----------
    code : (H, W, 3) array_like of uint8
        Code values as stored.
    alpha : (H, W) array_like of float, optional
        Alpha in [0, 1]; fully transparent pixels (alpha 0) emit nothing.
        Alpha multiplies nothing else (as in the original tool).
    options
        The mode's options.
    """
    code = np.asarray(code)
    if code.ndim != 3 or code.shape[2] != 3:
        raise ValueError(f"code values: expected (H, W, 3), got shape {code.shape}")
    radiance = luminance(code, options) * np.asarray(options.weights, np.float64)
    counts = rays_per_channel(code, options.rays_per_pixel)
    emits = radiance > 0
    if alpha is not None:
        emits &= (np.asarray(alpha) > 0)[..., None]
    counts = np.where(emits, counts, 0)
    return Rgb3Plan(counts=counts, radiance=np.where(counts > 0, radiance, 0.0))


def iter_rgb3_rays(
    plan: Rgb3Plan,
    scene: Scene,
    target: Target,
    options: Rgb3Options,
    *,
    seed: int,
    chunk_rays: int = 1 << 18,
    frame: int = 0,
    workers: int | None = None,
) -> Iterator[tuple[RayBatch, np.ndarray]]:
    """Generate the rays of a plan in chunks, each with its random order keys.

    Parameters
    ----------
    plan
        Counts and radiances from :func:`plan_rgb3`.
    scene, target
        Geometry; the target must lie on one side of the scene plane.
    options
        Wavelengths of the channels.
    seed
        Job seed.
    chunk_rays
        Upper bound on rays per yielded batch (a block larger than this is split).
    frame
        Video frame index, part of the stream keys.
    workers
        Generator threads (default: the usable cores); output does not depend on it.

    Yields
    ------
    batch : RayBatch
        Rays at the target plane.
    keys : (N,) ndarray of float64
        Uniform keys in [0, 1); sorting all rays by key gives the file order.
    """
    target.check_one_side_of(scene)
    ny, nx = plan.counts.shape[:2]
    wavelengths = np.asarray(options.wavelengths_nm, np.float64)
    area_a = target.area_mm2
    n_hat, na_hat = scene.n_hat, target.n_hat

    def generate(task: BlockTask) -> tuple[RayBatch, np.ndarray]:
        rows, cols = task.pixel_slice()
        counts = plan.counts[rows, cols]
        bw = counts.shape[1]
        flat = counts.reshape(-1)
        # The (pixel, channel) cells of rays start..stop of the block, in ray order.
        ends = np.cumsum(flat)
        c0, c1 = (int(v) for v in np.searchsorted(ends, [task.start, task.stop - 1], side="right"))
        reps = flat[c0 : c1 + 1].copy()
        reps[0] = min(int(ends[c0]), task.stop) - task.start
        if c1 > c0:
            reps[-1] = task.stop - int(ends[c1 - 1])
        cell = np.arange(c0, c1 + 1)
        pix = cell // 3
        row = np.repeat(rows.start + pix // bw, reps)
        col = np.repeat(cols.start + pix % bw, reps)
        ch = np.repeat(cell % 3, reps)
        ab = task.rng(seed, Purpose.PIXEL_POINT, 2, frame=frame).random((task.n, 2))
        uv = task.rng(seed, Purpose.APERTURE_POINT, 2, frame=frame).random((task.n, 2))
        keys = task.rng(seed, Purpose.ORDER_KEY, 1, frame=frame).random(task.n)
        x = scene.pixel_points_mm(nx, ny, row, col, ab[:, 0], ab[:, 1]).T  # (3, N)
        y = target.sample_points_mm(uv[:, 0], uv[:, 1]).T
        d = y - x
        r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        d /= np.sqrt(r2)
        cos_t = np.abs(n_hat[0] * d[0] + n_hat[1] * d[1] + n_hat[2] * d[2])
        cos_a = np.abs(na_hat[0] * d[0] + na_hat[1] * d[1] + na_hat[2] * d[2])
        radiance = plan.radiance[rows, cols].reshape(-1)
        # Φ = w·L(C) · (cos θ / π) · (cos θ_a · A_a / r²) / N
        n_cell = flat[cell]
        per_cell = np.divide(radiance[cell], np.pi * n_cell, out=np.zeros(cell.size), where=n_cell > 0)
        flux = np.repeat(per_cell, reps) * cos_t * cos_a * (area_a / r2)
        batch = RayBatch(
            x_mm=y[0],
            y_mm=y[1],
            z_mm=y[2],
            l=d[0],
            m=d[1],
            n=d[2],
            flux=flux,
            wavelength_nm=wavelengths[ch],
            row=row,
            col=col,
        )
        return batch, keys

    yield from ordered_map(generate, block_tasks(plan.counts, chunk_rays), workers=workers)
