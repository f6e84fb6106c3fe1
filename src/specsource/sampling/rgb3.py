"""Three-colour compatibility mode: the TracePro Bitmap Source Utility's algorithm.

``DESIGN.md`` §4, exactly:

* rays per pixel and channel ``N = max(1, ⌊C·M/255 + ½⌋)`` for a code value
  ``C > 0``, none for ``C = 0`` (nor for a fully transparent pixel, nor where
  the channel's flux ``w_c·L(C)`` is not positive);
* each ray: a uniform random point in the pixel, an independent uniform random
  point on the target, the channel's wavelength and the flux
  ``Φ = w_c · L(C) · (cos θ / π) · Ω / N`` with ``Ω = cos θ_a · A_a / r²`` and
  ``L(C) = k·(C/255)^γ + L0`` (no pixel area, as in the manual).

Generation index ``g`` runs over pixels (row-major), then channels, then samples; the ray
at file position ``i`` is ``g = π(i)`` (:mod:`specsource.sampling.order`), and its four
uniforms are counter-based hashes of ``(seed, frame, purpose, g)``
(:mod:`specsource.sampling.rng`).  One numba kernel does all of it for a range of the
file, writing the ray records directly.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.geometry import Scene, Target
from specsource.parallel.threads import map_ranges
from specsource.rays import RayBatch
from specsource.sampling.cells import CellIndex, find_cell
from specsource.sampling.kernels import geometry_vector, ray_at, record_views, store_record
from specsource.sampling.options import Rgb3Options
from specsource.sampling.order import (
    LOCALITY_CELLS,
    FilePermutation,
    in_file_order,
    locality_order,
    permute_range,
)
from specsource.sampling.rng import Purpose, stream_key, uniform

__all__ = [
    "Rgb3Generator",
    "Rgb3Plan",
    "iter_rgb3_rays",
    "luminance",
    "plan_rgb3",
    "ray_coefficient_max",
    "rays_per_channel",
]

#: Image rows per thread task of the planning kernels.
_ROWS = 64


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

    Notes
    -----
    ``N(C)`` and ``w_c·L(C)`` take 256 values per channel: they are tabulated (by the
    same NumPy expressions) and one compiled pass per block of rows looks every sample
    up, so that the result is :func:`_plan_rgb3_numpy`'s (other dtypes than uint8 take
    that path) without its ``(H, W, 3)`` temporaries.
    """
    code = np.asarray(code)
    if code.ndim != 3 or code.shape[2] != 3:
        raise ValueError(f"code values: expected (H, W, 3), got shape {code.shape}")
    if code.dtype != np.uint8:
        return _plan_rgb3_numpy(code, alpha, options)
    levels = np.arange(256, dtype=np.uint8)
    radiance_lut = np.ascontiguousarray(
        (luminance(levels, options)[:, None] * np.asarray(options.weights, np.float64)).T
    )  # (3, 256): w_c · L(C)
    counts_lut = rays_per_channel(levels, options.rays_per_pixel)
    ny, nx = code.shape[:2]
    counts = np.empty((ny, nx, 3), np.int64)
    radiance = np.empty((ny, nx, 3))
    has_alpha = alpha is not None
    a = np.asarray(alpha) if has_alpha else np.ones((1, 1), np.float32)
    if has_alpha and a.shape != (ny, nx):
        raise ValueError(f"alpha: expected shape {(ny, nx)}, got {a.shape}")
    map_ranges(
        lambda r0, r1: _plan_rows(
            code, a, has_alpha, radiance_lut, counts_lut, counts, radiance, r0, r1
        ),
        ny,
        _ROWS,
    )
    return Rgb3Plan(counts=counts, radiance=radiance)


def _plan_rgb3_numpy(code: np.ndarray, alpha: np.ndarray | None, options: Rgb3Options) -> Rgb3Plan:
    """:func:`plan_rgb3` on any integer code values, in NumPy."""
    radiance = luminance(code, options) * np.asarray(options.weights, np.float64)
    counts = rays_per_channel(code, options.rays_per_pixel)
    emits = radiance > 0
    if alpha is not None:
        emits &= (np.asarray(alpha) > 0)[..., None]
    counts = np.where(emits, counts, 0)
    return Rgb3Plan(counts=counts, radiance=np.where(counts > 0, radiance, 0.0))


@nb.njit(cache=True, nogil=True)
def _plan_rows(
    code, alpha, has_alpha, radiance_lut, counts_lut, counts, radiance, r0, r1
):  # pragma: no cover
    """Rows ``r0:r1``: a channel emits where ``w_c·L(C) > 0`` and alpha > 0; it gets
    ``N(C)`` rays and keeps its radiance, else none and 0."""
    for i in range(r0, r1):
        for j in range(code.shape[1]):
            lit = alpha[i, j] > 0 if has_alpha else True
            for c in range(3):
                v = code[i, j, c]
                r = radiance_lut[c, v]
                n = counts_lut[v] if lit and r > 0 else 0
                counts[i, j, c] = n
                radiance[i, j, c] = r if n > 0 else 0.0


def ray_coefficient_max(plan: Rgb3Plan) -> np.ndarray:
    """Per pixel the largest ``w_c·L(C) / (π N)`` of its channels (0 without rays).

    A ray's flux is this per-channel factor times its geometric weight ``G``
    (:class:`Rgb3Generator`); ``(H, W)`` float64.
    """
    counts = np.asarray(plan.counts)
    rad = np.asarray(plan.radiance, np.float64)
    ny, nx = counts.shape[:2]
    out = np.empty((ny, nx))
    map_ranges(lambda r0, r1: _coefficient_rows(rad, counts, out, r0, r1), ny, _ROWS)
    return out


@nb.njit(cache=True, nogil=True)
def _coefficient_rows(rad, counts, out, r0, r1):  # pragma: no cover - compiled
    """``max_c`` of ``rad / (π · N)`` where ``N > 0``, else 0 (NaN propagating, as ``max``)."""
    for i in range(r0, r1):
        for j in range(rad.shape[1]):
            m = 0.0
            for c in range(3):
                n = counts[i, j, c]
                v = rad[i, j, c] / (np.pi * n) if n > 0 else 0.0
                if c == 0 or v > m or v != v:
                    m = v
                if m != m:
                    break
            out[i, j] = m


class Rgb3Generator:
    """The rays of an rgb3 plan, any range of the file on its own.

    Parameters
    ----------
    plan
        Counts and radiances from :func:`plan_rgb3`.
    scene, target
        Geometry; the target must lie on one side of the scene plane.
    options
        Wavelengths of the channels.
    seed, frame
        Key every random number and the file order.
    """

    def __init__(
        self,
        plan: Rgb3Plan,
        scene: Scene,
        target: Target,
        options: Rgb3Options,
        *,
        seed: int,
        frame: int = 0,
    ) -> None:
        target.check_one_side_of(scene)
        ny, nx = plan.counts.shape[:2]
        self.nx = nx
        self.n_rays = plan.n_rays
        counts = np.ascontiguousarray(plan.counts, np.int64)
        self._cells = CellIndex.of(counts.sum(axis=2))
        self._counts3 = counts.reshape(-1)
        rad = np.asarray(plan.radiance, np.float64).reshape(-1)
        # Φ = w·L(C) · (cos θ / π) · (cos θ_a · A_a / r²) / N: the per-cell factor w·L(C)/(π·N).
        self._coef3 = np.divide(
            rad, np.pi * self._counts3, out=np.zeros(rad.size), where=self._counts3 > 0
        )
        self._wl3 = np.asarray(options.wavelengths_nm, np.float64)
        self._geo = geometry_vector(scene, target, nx, ny)
        self._keys = np.array(
            [
                stream_key(seed, frame, p, d)
                for p in (Purpose.PIXEL_POINT, Purpose.APERTURE_POINT)
                for d in (0, 1)
            ],
            np.uint64,
        )
        self._order = FilePermutation.of(self.n_rays, seed=seed, frame=frame)

    def rays(self, start: int, stop: int) -> RayBatch:
        """File positions ``start:stop`` (the same rays whatever else is generated)."""
        if not 0 <= start <= stop <= self.n_rays:
            raise ValueError(f"rays {start}:{stop} outside 0:{self.n_rays}")
        rec, f32, i32 = record_views(stop - start)
        c = self._cells
        _rgb3_range(
            start, stop, self.n_rays, self._order.keys, c.starts, c.guide, c.bucket,
            self._counts3, self._coef3, self._wl3, self._geo, self._keys, self.nx, f32, i32,
        )  # fmt: skip
        return RayBatch.from_records(rec)


@nb.njit(cache=True, nogil=True)
def _rgb3_range(
    start, stop, n, pkeys, starts, guide, bucket, counts3, coef3, wl3, geo, keys, nx, f32, i32
):  # pragma: no cover
    m = stop - start
    # Three short loops rather than one long one: the cell look-ups of many rays are then
    # in flight at once (they miss the cache on large images), instead of one at a time.
    gen = np.empty(m, np.uint64)
    permute_range(start, stop, n, pkeys, gen)
    # On a large image, look the cells up in the order of the generation index (nearly
    # sequential memory access); the result does not depend on the order.
    order = locality_order(gen, n) if starts.size > LOCALITY_CELLS else np.arange(m)
    cell = np.empty(m, np.int64)
    for i in range(m):
        j = order[i]
        g = np.int64(gen[j])
        p = find_cell(g, starts, guide, bucket)
        k = g - starts[p]
        ch = 0
        if k >= counts3[3 * p]:
            ch = 1
            if k - counts3[3 * p] >= counts3[3 * p + 1]:
                ch = 2
        cell[j] = 3 * p + ch
    for j in range(m):
        gu = gen[j]
        c = cell[j]
        p = c // 3
        ch = c - 3 * p
        row = p // nx
        col = p - row * nx
        a = uniform(keys[0], gu)
        b = uniform(keys[1], gu)
        u1 = uniform(keys[2], gu)
        u2 = uniform(keys[3], gu)
        y0, y1, y2, d0, d1, d2, gw = ray_at(geo, row, col, a, b, u1, u2)
        store_record(f32, i32, j, y0, y1, y2, d0, d1, d2, coef3[c] * gw, wl3[ch], row, col)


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
    start: int = 0,
    stop: int | None = None,
) -> Iterator[RayBatch]:
    """The rays of a plan in file order, in chunks.

    Parameters
    ----------
    plan
        Counts and radiances from :func:`plan_rgb3`.
    scene, target
        Geometry; the target must lie on one side of the scene plane.
    options
        Wavelengths of the channels.
    seed, frame
        Key the random numbers and the file order.
    chunk_rays
        Most rays per yielded batch.
    workers
        Generator threads (default: the usable cores); output does not depend on it.
    start, stop
        File positions wanted (default: all).

    Yields
    ------
    RayBatch
        Rays at the target plane; the concatenation is the file's rays ``start:stop``
        whatever ``chunk_rays`` and ``workers``.
    """
    gen = Rgb3Generator(plan, scene, target, options, seed=seed, frame=frame)
    stop = gen.n_rays if stop is None else min(int(stop), gen.n_rays)
    yield from in_file_order(
        lambda r: gen.rays(*r), max(0, int(start)), stop, chunk_rays=chunk_rays, workers=workers
    )
