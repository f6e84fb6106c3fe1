"""The per-pixel sigmoid model of jakob2019 and its compiled table lookup.

:class:`SigmoidCoefficients` (``scale · S(λ; c) · E(λ)`` per pixel) evaluates
spectra through :func:`~specsource.spectra._kernels.sigmoid_fill` and computes the
per-pixel integrals (``integrated_radiance``, ``xyz``) from per-node values of the
lookup tables (see ``docs/spectral.md``, "Per-pixel integrals");
:func:`run_lookup` runs :func:`~specsource.spectra._kernels.jakob_lookup` over a
pair of tables (duck-typed :class:`~specsource.spectra.jakob2019.Jakob2019Table`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.spectra._base import SpectralCoefficients, check_range, trapezoid_grid
from specsource.spectra._cache import atomic_file, cache_dir, input_key
from specsource.spectra._kernels import jakob_lookup, sigmoid_fill, sigmoid_node_sums, sigmoid_sums
from specsource.spectra._sigmoid import normalised_wavelength, quadratic, sigmoid

# The tables are jakob2019.Jakob2019Table (``coefficients``, ``levels``, ``size``, ``key``,
# ``kind``), typed Any here: jakob2019 imports this module.
Jakob2019Table = Any

__all__ = ["EMISSION_MAX", "SPREAD_MAX", "SigmoidCoefficients", "run_lookup"]

#: Maximum component of the emission slice (pbrt-v4 and Mitsuba 3 use 0.5).
EMISSION_MAX = 0.5


# --------------------------------------------------------------------------
# The per-pixel model
# --------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SigmoidCoefficients(SpectralCoefficients):
    """Per-pixel sigmoid coefficients and scale (Jakob & Hanika 2019).

    ``base_p(λ) = scale[p] · S(λ; coefficients[p])``.

    Parameters
    ----------
    coefficients : (n, 3) ndarray
        Dimensionless coefficients (normalised wavelength over 360–780 nm).
    scale : (n,) ndarray
        ``2·max(rgb)`` for emission; 1 for reflectance (2v for greys, 0 for
        black, below 1 for reflectances darker than the table's first level).
    source : (n, 3) ndarray or None
        The RGB the coefficients were looked up from (unrefined coefficients
        only): per-pixel integrals are then interpolated from per-node integrals
        of the same tables with the same weights.  ``None`` (refined
        coefficients): the integrals are computed from the coefficients.
    tables : tuple
        ``(slice_table, cube_table)`` of the lookup (either may be ``None``).
    lookup : callable or None
        If given, ``coefficients`` and ``scale`` are placeholders and this computes them
        (``() -> (coefficients, scale)``) the first time either is read: the per-pixel
        integrals of a plan need only ``source`` and the tables, so a dry run never pays
        for the coefficients.  :attr:`pending` says whether it has run.
    """

    coefficients: np.ndarray = field(repr=False, kw_only=True)
    scale: np.ndarray = field(repr=False, kw_only=True)
    source: np.ndarray | None = field(default=None, repr=False, kw_only=True)
    tables: tuple[Jakob2019Table | None, Jakob2019Table | None] = field(
        default=(None, None), repr=False, kw_only=True
    )
    lookup: Callable[[], tuple[np.ndarray, np.ndarray]] | None = field(
        default=None, repr=False, kw_only=True
    )

    def __post_init__(self) -> None:
        if self.lookup is not None:
            # Not in the instance: __getattr__ runs the lookup on the first read.
            object.__delattr__(self, "coefficients")
            object.__delattr__(self, "scale")
            object.__setattr__(self, "_lookup_lock", threading.Lock())

    def __getattr__(self, name: str) -> Any:
        # Only reached for attributes the instance lacks: the deferred arrays.
        if name in ("coefficients", "scale") and "_lookup_lock" in self.__dict__:
            self.resolve()
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def pending(self) -> bool:
        """Whether the deferred coefficient lookup has still to run."""
        return "coefficients" not in self.__dict__

    def resolve(self) -> None:
        """Run the deferred coefficient lookup now (once; any thread may call it)."""
        if not self.pending:
            return
        with self.__dict__["_lookup_lock"]:
            if self.pending:
                lookup = self.__dict__["lookup"]
                coefficients, scale = lookup()
                object.__setattr__(self, "scale", scale)
                object.__setattr__(self, "coefficients", coefficients)
                object.__setattr__(self, "lookup", None)  # its request is not needed now

    def __getstate__(self) -> dict[str, Any]:
        # A pickled model (a Dask worker's copy) carries its coefficients, not the lookup.
        self.resolve()
        state = dict(self.__dict__)
        state.pop("_lookup_lock", None)
        state["lookup"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def nbytes(self) -> int:
        """Memory held (bytes), the lookup's RGB included (tables excluded); a deferred
        lookup's arrays are counted as if it had run."""
        extra = 0 if self.source is None else int(self.source.nbytes)
        if self.pending:
            return 4 * len(self) * np.dtype(self.dtype).itemsize + extra
        return int(self.coefficients.nbytes + self.scale.nbytes) + extra

    def _prepare(self, wavelengths_nm: np.ndarray, factor: np.ndarray | None) -> Any:
        return normalised_wavelength(wavelengths_nm).astype(self.dtype), factor

    def _fill(self, ctx: Any, rows: slice | np.ndarray, out: np.ndarray) -> None:
        t, factor = ctx
        c = self.coefficients[rows]
        sigmoid(quadratic(c[:, 0:1], c[:, 1:2], c[:, 2:3], t, out=out), out=out)
        out *= self.scale[rows][:, None]
        if factor is not None:
            out *= factor

    def _fill_all(self, ctx: Any, sel: slice | np.ndarray, out: np.ndarray) -> bool:
        t, factor = ctx
        dt = out.dtype
        c, sc, idx = _rows(self.coefficients, self.scale, sel)
        if c.dtype != dt or sc.dtype != dt:
            return False
        f = t if factor is None else np.ascontiguousarray(factor, dt)
        sigmoid_fill(
            c, sc, idx, np.ascontiguousarray(t, dt), f, factor is not None,
            np.array([0.5, 1.0], dt), out,
        )  # fmt: skip
        return True

    def _base_pairs(self, wavelengths_nm: np.ndarray, idx: np.ndarray) -> np.ndarray:
        dt = self.dtype
        t = normalised_wavelength(wavelengths_nm).astype(dt)
        c = self.coefficients[idx].astype(dt, copy=False)
        s = sigmoid(quadratic(c[:, 0], c[:, 1], c[:, 2], t))
        return (s * self.scale[idx].astype(dt, copy=False)).astype(dt, copy=False)

    # ------------------------------------------------------------------
    # Per-pixel integrals.  S > 0 and E ≥ 0, so the clip max(L, 0) never acts.
    # Unrefined coefficients are a bi/trilinear interpolation of node coefficients in
    # the normalised RGB; the integral ∫ S(λ; c(rgb)) g(λ) dλ is a smooth function of
    # the same coordinates, tabulated at the nodes (1 nm reference quadrature) and
    # interpolated with the same weights, times the scale.  Refined coefficients have
    # no node structure: their integrals are the reference quadrature, fused (one
    # compiled pass, no dense spectra held).
    # ------------------------------------------------------------------
    def _integrals(self, grid: np.ndarray, W: np.ndarray, tag: Any, idx: np.ndarray) -> np.ndarray:
        W2 = np.ascontiguousarray(W.reshape(len(grid), -1), np.float64)
        out = np.empty((idx.size, W2.shape[1]))
        if self.source is not None:
            slice_t, cube_t = self.tables
            node = [
                None if tb is None else _node_integrals(tb, grid, W2, (tag, self.illuminant))
                for tb in (slice_t, cube_t)
            ]
            sc = np.empty(idx.size)
            run_lookup(
                self.source, idx, slice_t, cube_t, node[0], node[1], 0.5 * W2.sum(0), out, sc,
                True, grid, W2,
            )  # fmt: skip
        else:
            t = normalised_wavelength(grid)
            sigmoid_sums(self.coefficients, self.scale, _index_or_all(idx, len(self)), t, W2, out)
        return out

    def integrated_radiance_exact(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """:meth:`integrated_radiance_dense` in one compiled pass (same quadrature).

        Parameters
        ----------
        range_nm, index
            As :meth:`integrated_radiance`.

        Returns
        -------
        ndarray of float64
        """
        idx, shape = self._pixels(index)
        grid, w = self.radiance_weights(range_nm)
        out = np.empty((idx.size, 1))
        t = normalised_wavelength(grid)
        sigmoid_sums(
            self.coefficients, self.scale, _index_or_all(idx, len(self)), t, w[:, None], out
        )
        return out.reshape(shape)

    def integrated_radiance(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """``∫ L dλ`` per pixel: per-node integrals, interpolated (or exact for refined).

        Parameters
        ----------
        range_nm, index
            As :meth:`SpectralCoefficients.integrated_radiance`.

        Returns
        -------
        ndarray of float64
        """
        idx, shape = self._pixels(index)
        lo, hi = check_range(range_nm)
        grid, w = trapezoid_grid((lo, hi))
        f = self._factor(grid)
        rs = float(self.radiance_scale)
        base = w if f is None else w * (f / rs)  # per-node tables without the radiance scale
        out = self._integrals(grid, base, ("radiance", lo, hi), idx)[:, 0]
        out *= rs  # in place: a 4K frame's 66 MB are not copied
        return out.reshape(shape)

    def xyz(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """Per-pixel XYZ: per-node XYZ interpolated (or exact for refined coefficients).

        Parameters
        ----------
        index
            As :meth:`SpectralCoefficients.xyz`.

        Returns
        -------
        ndarray of float64
            ``(*shape, 3)``.
        """
        idx, shape = self._pixels(index)
        grid, W = self.xyz_weights()
        rs = float(self.radiance_scale)
        out = self._integrals(grid, W / rs, ("xyz", self.colourspace), idx) * rs
        return out.reshape(*shape, 3)


def _index_or_all(idx: np.ndarray, n: int) -> np.ndarray:
    """``idx``, or ``[-1]`` (the kernels' "all rows") where it is ``0..n-1``."""
    if idx.size == n and n and idx[0] == 0 and idx[-1] == n - 1 and _is_range(idx):
        return _ALL
    return idx


def _is_range(idx: np.ndarray) -> bool:
    """Whether ``idx`` is ``0, 1, …, n−1``, checked in chunks (no ``(n,)`` temporary)."""
    step = 1 << 16
    ramp = np.arange(min(step, idx.size), dtype=np.int64)
    for a in range(0, idx.size, step):
        part = idx[a : a + step]
        if not np.array_equal(part, ramp[: part.size] + a):
            return False
    return True


_ALL = np.array([-1], np.int64)


def _rows(
    coefficients: np.ndarray, scale: np.ndarray, sel: slice | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrays and index for the kernels: contiguous views for a unit-step slice."""
    if isinstance(sel, slice) and (sel.step or 1) == 1:
        return coefficients[sel], scale[sel], _ALL
    if isinstance(sel, slice):
        sel = np.arange(len(scale))[sel]
    return coefficients, scale, np.asarray(sel, np.int64)


_NODE_CACHE: dict[tuple[Any, ...], np.ndarray] = {}


def _node_integrals(table: Jakob2019Table, grid: np.ndarray, W: np.ndarray, tag: Any) -> np.ndarray:
    """Per node of a table: ``Σ_m S(t_m; c_node) W[m, k]`` and its gradient (cached).

    Cached in memory, and on disk (:func:`_node_file`) for the package's own tables: a 4K
    frame's plan needs the emission slice's 196,608 nodes at 1 nm, a tenth of a second
    of compiled work that every run would repeat.
    """
    key = (table.key, id(table), table.kind, tag, W.shape)
    got = _NODE_CACHE.get(key)
    if got is not None:
        return got
    path = _node_file(table, grid, W)
    vals = _load_nodes(path, (table.coefficients.size // 3, 4 * W.shape[1]))
    if vals is None:
        c = _flat_nodes(table)
        vals = np.empty((len(c), 4 * W.shape[1]))
        sigmoid_node_sums(c, normalised_wavelength(grid), W, vals)
        if path is not None:
            _save_nodes(path, vals)
    if len(_NODE_CACHE) > 32:
        _NODE_CACHE.clear()
    _NODE_CACHE[key] = vals
    return vals


#: Version of the node-integral files; bump when :func:`sigmoid_node_sums` changes.
_NODE_FORMAT = 1


def _node_file(table: Jakob2019Table, grid: np.ndarray, W: np.ndarray) -> Path | None:
    """The cache file of a table's node integrals for ``(grid, W)``; None for a table read
    from a file (its key names the file, not its contents)."""
    if not isinstance(table.key, str) or table.key.startswith("file:"):
        return None
    digest = input_key(
        {"table": table.key, "kind": table.kind, "grid": grid, "W": W, "format": _NODE_FORMAT}
    )
    return cache_dir() / f"jakob2019-nodes-{table.kind}-{digest}.npy"


def _load_nodes(path: Path | None, shape: tuple[int, int]) -> np.ndarray | None:
    if path is None or not path.is_file():
        return None
    try:
        vals = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    if vals.shape != shape or vals.dtype != np.float64:
        return None
    return vals


def _save_nodes(path: Path, vals: np.ndarray) -> None:
    # A plain .npy, not _cache.save_npz: the emission slice's compressed archive reads in
    # about 40 ms, half the computation, the .npy in 3 ms; the digest in the name is the key.
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path, suffix=".npy") as tmp, open(tmp, "wb") as f:
            np.save(f, vals, allow_pickle=False)
    except OSError:  # a read-only cache only costs the computation next time
        pass


def _flat_nodes(table: Jakob2019Table) -> np.ndarray:
    return np.ascontiguousarray(table.coefficients.reshape(-1, 3), np.float64)


_DUMMY_NODES = np.zeros((1, 3))
_DUMMY_VALUES = np.zeros((1, 4))
_DUMMY_LEVELS = np.array([0.0, 1.0])


def run_lookup(
    rgb: np.ndarray,
    idx: np.ndarray | None,
    slice_table: Jakob2019Table | None,
    cube_table: Jakob2019Table | None,
    slice_values: np.ndarray | None,
    cube_values: np.ndarray | None,
    grey_values: np.ndarray,
    out: np.ndarray,
    scale_out: np.ndarray,
    integrals: bool,
    grid_nm: np.ndarray | None = None,
    weights: np.ndarray | None = None,
) -> None:
    """Run :func:`~specsource.spectra._kernels.jakob_lookup` over the given tables."""
    t = _DUMMY_LEVELS if grid_nm is None else normalised_wavelength(grid_nm)
    W = np.zeros((out.shape[1], len(t))) if weights is None else np.ascontiguousarray(weights.T)
    jakob_lookup(
        rgb,
        _ALL if idx is None else _index_or_all(idx, len(rgb)),
        _DUMMY_NODES if slice_table is None else _flat_nodes(slice_table),
        _DUMMY_NODES if cube_table is None else _flat_nodes(cube_table),
        _DUMMY_VALUES if slice_values is None else slice_values,
        _DUMMY_VALUES if cube_values is None else cube_values,
        _DUMMY_LEVELS if cube_table is None else np.ascontiguousarray(cube_table.levels, float),
        2 if slice_table is None else slice_table.size,
        2 if cube_table is None else cube_table.size,
        slice_table is not None,
        cube_table is not None,
        EMISSION_MAX,
        np.ascontiguousarray(grey_values, np.float64),
        out,
        scale_out,
        integrals,
        t,
        W,
        SPREAD_MAX,
    )


#: Cells whose node coefficients differ from the pixel's by more than this (∞-norm)
#: have their integrals computed exactly (see :func:`~specsource.spectra._kernels.jakob_lookup`).
SPREAD_MAX = 0.5
