"""The ray container every stage passes on: :class:`RayBatch`.

A batch is a struct of arrays: one 1-D array per field, all the same length
(fields may be strided views into one record array, see :meth:`RayBatch.from_records`).

========================  =========  ==========================================
field                     dtype      meaning
========================  =========  ==========================================
``x_mm, y_mm, z_mm``      float32    position at the target plane, mm
``l, m, n``               float32    direction cosines (unit vector)
``flux``                  float32    flux per ray, W (radiometric) or lm
``wavelength_nm``         float32    wavelength in vacuum, nm
``row, col``              int32      source pixel (row from the top, column
                                     from the left); -1 where unknown
========================  =========  ==========================================

Writers and readers only ever see this type.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = ["RAY_DTYPE", "RayBatch"]

#: The record layout of a ray batch (also the native ``.npy`` layout).
RAY_DTYPE = np.dtype(
    [
        ("x_mm", "<f4"),
        ("y_mm", "<f4"),
        ("z_mm", "<f4"),
        ("l", "<f4"),
        ("m", "<f4"),
        ("n", "<f4"),
        ("flux", "<f4"),
        ("wavelength_nm", "<f4"),
        ("row", "<i4"),
        ("col", "<i4"),
    ]
)


@dataclass(frozen=True, eq=False)
class RayBatch:
    """A batch of rays as field arrays (see the module docstring for units).

    Parameters
    ----------
    x_mm, y_mm, z_mm : (N,) array_like
        Ray positions at the target plane, mm.
    l, m, n : (N,) array_like
        Direction cosines.
    flux : (N,) array_like
        Flux per ray, W or lm.
    wavelength_nm : (N,) array_like
        Wavelength per ray, nm.
    row, col : (N,) array_like of int, optional
        Source pixel of each ray; -1 where unknown.
    """

    x_mm: np.ndarray
    y_mm: np.ndarray
    z_mm: np.ndarray
    l: np.ndarray  # noqa: E741 - direction cosine names are standard
    m: np.ndarray
    n: np.ndarray
    flux: np.ndarray
    wavelength_nm: np.ndarray
    row: np.ndarray | None = None
    col: np.ndarray | None = None

    def __post_init__(self) -> None:
        size = int(np.shape(self.x_mm)[0]) if np.ndim(self.x_mm) == 1 else -1
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                value = np.full(max(size, 0), -1, np.int32)
            arr = np.asarray(value, dtype=RAY_DTYPE[f.name])
            if arr.ndim != 1 or arr.shape[0] != size:
                raise ValueError(
                    f"RayBatch.{f.name}: expected a 1-D array of {size} values like x_mm, "
                    f"got shape {arr.shape}"
                )
            object.__setattr__(self, f.name, arr)

    def __len__(self) -> int:
        return int(self.x_mm.shape[0])

    def __repr__(self) -> str:
        return f"RayBatch({len(self)} rays, total flux {self.total_flux():.6g})"

    @classmethod
    def empty(cls) -> RayBatch:
        """A batch of zero rays."""
        return cls.from_records(np.zeros(0, RAY_DTYPE))

    @classmethod
    def from_records(cls, records: np.ndarray) -> RayBatch:
        """Build a batch from a structured array with (a subset of) :data:`RAY_DTYPE` fields."""
        names = records.dtype.names or ()
        kwargs: dict[str, Any] = {
            f.name: (records[f.name] if f.name in names else None) for f in fields(cls)
        }
        if "wavelength_nm" not in names:
            kwargs["wavelength_nm"] = np.zeros(len(records), np.float32)
        return cls(**kwargs)

    @classmethod
    def concatenate(cls, batches: Iterable[RayBatch]) -> RayBatch:
        """Join batches end to end."""
        parts = [b.to_records() for b in batches]
        if not parts:
            return cls.empty()
        return cls.from_records(np.concatenate(parts))

    def to_records(self) -> np.ndarray:
        """The batch as one structured array of :data:`RAY_DTYPE`."""
        out = np.empty(len(self), RAY_DTYPE)
        for name in RAY_DTYPE.names or ():
            out[name] = getattr(self, name)
        return out

    def take(self, index: np.ndarray | slice) -> RayBatch:
        """The rays selected by ``index`` (boolean mask, integer array or slice)."""
        return RayBatch(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def total_flux(self) -> float:
        """Sum of the ray fluxes, accumulated in float64."""
        return float(np.sum(self.flux, dtype=np.float64))

    def directions(self) -> np.ndarray:
        """Direction cosines as an ``(N, 3)`` float32 array."""
        return np.stack([self.l, self.m, self.n], axis=1)

    def positions_mm(self) -> np.ndarray:
        """Positions as an ``(N, 3)`` float32 array, mm."""
        return np.stack([self.x_mm, self.y_mm, self.z_mm], axis=1)
