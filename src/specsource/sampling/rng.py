"""Random streams keyed to fixed 64 × 64-pixel blocks (``DESIGN.md`` §7).

Every block of the image owns one independent stream per *purpose*
(``SeedSequence(seed, spawn_key=(purpose, frame, block_y, block_x))``).  A stream
is consumed in ray order, so splitting a block's rays into chunks of any size
draws exactly the same numbers: output is byte-identical whatever the chunking,
the number of workers or the executor.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

__all__ = ["BLOCK_PX", "Purpose", "block_rng", "resolve_seed"]

#: Side of a sampling block, pixels.
BLOCK_PX = 64


class Purpose(IntEnum):
    """What a stream is used for (part of its key, so streams never overlap)."""

    PIXEL_POINT = 0
    APERTURE_POINT = 1
    ORDER_KEY = 2
    WAVELENGTH = 3


def resolve_seed(seed: int | None) -> int:
    """The job seed: ``seed`` itself, or fresh OS entropy (to be recorded) when None."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
    return int(seed)


def block_rng(
    seed: int, purpose: Purpose, block_y: int, block_x: int, *, frame: int = 0
) -> np.random.Generator:
    """The generator of one block and purpose.

    Parameters
    ----------
    seed
        Job seed (non-negative integer).
    purpose
        Which quantity the stream draws.
    block_y, block_x
        Block row and column (pixel row // 64, column // 64).
    frame
        Video frame index (0 for stills).
    """
    ss = np.random.SeedSequence(
        seed, spawn_key=(int(purpose), int(frame), int(block_y), int(block_x))
    )
    return np.random.Generator(np.random.PCG64(ss))
