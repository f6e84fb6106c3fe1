"""The job seed (no compiled code: a job can be created before numba is loaded)."""

from __future__ import annotations

import numpy as np

__all__ = ["resolve_seed"]


def resolve_seed(seed: int | None) -> int:
    """The job seed: ``seed`` itself, or fresh OS entropy (to be recorded) when None."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
    return int(seed)
