"""From a generation index to its cell: which pixel (and channel) a ray belongs to.

Generation index ``g`` runs over the cells in order (row-major pixels; in rgb3 the three
channels of a pixel in turn), cell ``c`` owning ``g ∈ [s_c, s_{c+1})`` with ``s`` the
exclusive cumulative counts.  A *guide table* (``guide[j]`` = the cell of
``g = j·B``) narrows the search for ``g`` to the few cells between ``guide[g // B]`` and
``guide[g // B + 1]``: O(1) expected work and two or three memory accesses per ray,
whatever the image size, instead of a binary search over all cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps

__all__ = ["CellIndex", "find_cell"]


@dataclass(frozen=True, eq=False)
class CellIndex:
    """Where each cell's generation indices start, with a guide table.

    Attributes
    ----------
    starts : (C + 1,) ndarray of int64
        ``s_c``; ``starts[-1]`` is the number of rays ``N``.
    guide : (T + 1,) ndarray of int64
        Cell of ``g = j·bucket`` for ``j < T``; ``guide[T]`` the last cell.
    bucket
        Generation indices per guide entry.
    """

    starts: np.ndarray
    guide: np.ndarray
    bucket: int

    @classmethod
    def of(cls, counts: np.ndarray) -> CellIndex:
        """The index of cells with the given ray counts (any shape, C order)."""
        flat = np.asarray(counts, np.int64).reshape(-1)
        starts = np.zeros(flat.size + 1, np.int64)
        np.cumsum(flat, out=starts[1:])
        n = int(starts[-1])
        cells = max(1, flat.size)
        bucket = max(1, -(-n // cells))
        t = -(-n // bucket) if n else 0
        guide = np.empty(t + 1, np.int64)
        guide[:t] = np.searchsorted(starts, np.arange(t, dtype=np.int64) * bucket, side="right") - 1
        guide[t] = max(0, flat.size - 1)
        return cls(starts, guide, bucket)

    @property
    def n(self) -> int:
        """Rays over all cells."""
        return int(self.starts[-1])

    def cell_of(self, g: np.ndarray) -> np.ndarray:
        """Cell of each generation index (NumPy entry, for tests)."""
        g = np.ascontiguousarray(g, np.int64)
        out = np.empty(g.size, np.int64)
        _cells(g, self.starts, self.guide, self.bucket, out)
        return out


@nb.njit(cache=True, nogil=True, inline="always")
def find_cell(g, starts, guide, bucket):  # pragma: no cover
    """The cell ``c`` with ``starts[c] ≤ g < starts[c + 1]`` (numba; ``0 ≤ g < N``)."""
    j = g // bucket
    lo = guide[j]
    hi = guide[j + 1]
    # Largest c in [lo, hi] with starts[c] <= g (starts[lo] <= g always holds).
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if starts[mid] <= g:
            lo = mid
        else:
            hi = mid - 1
    return lo


@nb.njit(cache=True, nogil=True)
def _cells(g, starts, guide, bucket, out):  # pragma: no cover
    for i in range(g.size):
        out[i] = find_cell(g[i], starts, guide, bucket)
