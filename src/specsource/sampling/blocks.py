"""Work units of ray generation: ray ranges inside 64 × 64-pixel blocks.

A :class:`BlockTask` is a range ``[start, stop)`` of a block's rays.  Its random
streams are the block's streams (:func:`specsource.sampling.rng.block_rng`)
advanced past the draws of the rays before ``start``, so tasks can run in any
order or in parallel and still draw exactly what one sequential pass would.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from specsource.sampling.rng import BLOCK_PX, Purpose, block_rng

__all__ = ["BlockTask", "block_tasks"]


@dataclass(frozen=True)
class BlockTask:
    """Rays ``start:stop`` of the block at block row ``by``, block column ``bx``.

    Attributes
    ----------
    by, bx
        Block indices (pixel row // 64, pixel column // 64).
    start, stop
        Range of the block's rays, in the block's ray order.
    """

    by: int
    bx: int
    start: int
    stop: int

    @property
    def n(self) -> int:
        """Rays in the task."""
        return self.stop - self.start

    def pixel_slice(self) -> tuple[slice, slice]:
        """Rows and columns of the block in the image."""
        y0, x0 = self.by * BLOCK_PX, self.bx * BLOCK_PX
        return slice(y0, y0 + BLOCK_PX), slice(x0, x0 + BLOCK_PX)

    def rng(self, seed: int, purpose: Purpose, draws_per_ray: int, *, frame: int = 0) -> np.random.Generator:
        """The block's stream for ``purpose``, positioned at this task's first ray.

        Parameters
        ----------
        seed
            Job seed.
        purpose
            Which stream.
        draws_per_ray
            64-bit draws each ray takes from this stream (one per ``random()`` double).
        frame
            Video frame index.
        """
        gen = block_rng(seed, purpose, self.by, self.bx, frame=frame)
        gen.bit_generator.advance(self.start * draws_per_ray)  # type: ignore[attr-defined]
        return gen


def block_tasks(rays_per_cell: np.ndarray, chunk_rays: int, *, whole_pixels: bool = False) -> Iterator[BlockTask]:
    """Split an image's rays into tasks of at most ``chunk_rays`` rays, block by block.

    Parameters
    ----------
    rays_per_cell : (H, W, ...) ndarray of int
        Rays per pixel (and per channel or band in the trailing axes).
    chunk_rays
        Most rays per task.
    whole_pixels
        Cut only between pixels (a sampler that stratifies over a pixel's rays
        needs them together); a pixel with more than ``chunk_rays`` rays is then
        a task of its own.  The cuts depend on ``chunk_rays`` but the rays drawn
        do not (streams are advanced to each task's first ray).
    """
    ny, nx = rays_per_cell.shape[:2]
    for by in range(0, ny, BLOCK_PX):
        for bx in range(0, nx, BLOCK_PX):
            block = rays_per_cell[by : by + BLOCK_PX, bx : bx + BLOCK_PX]
            total = int(block.sum())
            if not whole_pixels:
                for start in range(0, total, chunk_rays):
                    yield BlockTask(by // BLOCK_PX, bx // BLOCK_PX, start, min(total, start + chunk_rays))
                continue
            ends = np.cumsum(block.reshape(block.shape[0] * block.shape[1], -1).sum(axis=1))
            start = 0
            while start < total:
                # The last pixel end within start + chunk_rays, or the next one if none.
                k = int(np.searchsorted(ends, start + chunk_rays, side="right")) - 1
                stop = int(ends[k]) if k >= 0 and ends[k] > start else int(ends[np.searchsorted(ends, start, side="right")])
                yield BlockTask(by // BLOCK_PX, bx // BLOCK_PX, start, stop)
                start = stop
