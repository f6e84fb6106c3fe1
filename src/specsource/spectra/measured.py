"""Measured spectra as the job's spectral model: a spectral image's cube, not an upsampling.

A spectral image (:attr:`specsource.imaging.image.Image.spectral`, a
:class:`~specsource.imaging.spectral.SpectralCube`) already holds each pixel's spectrum at
the file's wavelengths ``λ_0 < … < λ_{K−1}`` (any grid, uneven included).  The model is
the piecewise-linear interpolant of those samples, zero outside the file's range::

    L_p(λ) = f(λ) · Σ_k v_pk h_k(λ)

with ``h_k`` the hat function of sample ``k`` and ``f`` the factor that makes the values
spectral radiance in W·m⁻²·sr⁻¹·nm⁻¹: ``2^EV`` for a radiance cube (the file states the
scale), ``2^EV · Y_w/683 · E(λ)`` for a reflectance cube under the illuminant ``E``
(``Y = 1``; ``Y_w`` the luminance of the white reflector, ``--white-luminance``).

The per-pixel integrals are exact for that interpolant: ``∫ h_k · g dλ`` is computed once
for the integrand's other factor ``g`` (1, the illuminant, the CMFs) by the exact rule for
the product of two piecewise-linear functions on the union of their knots, and a pixel's
integral is the dot product of its samples with those weights.

Memory: the region's values are held as ``(pixels, K)`` float32, in memory when they take
at most :data:`CUBE_BUDGET_BYTES`, else in a temporary file read back by blocks
(:class:`_Store`) — the per-pixel power and XYZ stream over it in blocks, and the
generator gathers the rows of the pixels each range of rays touches.
"""

from __future__ import annotations

import mmap
import tempfile
import threading
import weakref
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from specsource.errors import ImageError, OptionError
from specsource.spectra._base import check_range, check_wavelengths
from specsource.spectra._colorimetry import K_M_LM_PER_W, cmfs_at, colorimetry, illuminant_spd
from specsource.spectra.image_model import ImageModel

__all__ = [
    "CUBE_BUDGET_BYTES",
    "MeasuredReport",
    "MeasuredSpectra",
    "hat_matrix",
    "hat_product_integrals",
    "hat_weights",
    "measured_image",
    "measured_scene_window",
]

#: Most bytes of float32 values the model keeps in memory; above, a temporary file holds them.
CUBE_BUDGET_BYTES = 1 << 30
#: Pixels per block of the streamed integrals and of the gathers from the file.
_BLOCK = 1 << 15
#: The white reflector's luminance of a reflectance cube when none is given, cd/m² (DESIGN §5).
DEFAULT_WHITE_CD_M2 = 100.0


def hat_weights(
    knots_nm: npt.ArrayLike, wavelengths_nm: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two non-zero hats at each wavelength: ``h_lo(λ) = a`` and ``h_{lo+1}(λ) = b``.

    Parameters
    ----------
    knots_nm : (K,) array_like
        Strictly increasing sample wavelengths.
    wavelengths_nm : (m,) array_like
        Where to evaluate.

    Returns
    -------
    lo : (m,) ndarray of int64
        The lower knot (``lo + 1 < K`` wherever ``b`` is non-zero).
    a, b : (m,) ndarray of float64
        Linear interpolation's weights, both zero outside the knots (a single knot:
        ``a = 1`` at it).
    """
    x = np.asarray(knots_nm, np.float64)
    wl = np.asarray(wavelengths_nm, np.float64).reshape(-1)
    lo = np.zeros(wl.size, np.int64)
    a = np.zeros(wl.size)
    b = np.zeros(wl.size)
    if x.size == 1:
        a[wl == x[0]] = 1.0
        return lo, a, b
    j = np.clip(np.searchsorted(x, wl, side="right") - 1, 0, x.size - 2)
    t = (wl - x[j]) / (x[j + 1] - x[j])
    inside = (wl >= x[0]) & (wl <= x[-1])
    lo[:] = j
    a[inside] = 1.0 - t[inside]
    b[inside] = t[inside]
    return lo, a, b


def hat_matrix(knots_nm: npt.ArrayLike, wavelengths_nm: npt.ArrayLike) -> np.ndarray:
    """``H[i, k] = h_k(λ_i)``: linear interpolation from the knots, zero outside them.

    Parameters
    ----------
    knots_nm : (K,) array_like
        Strictly increasing sample wavelengths.
    wavelengths_nm : (m,) array_like
        Where to evaluate.

    Returns
    -------
    (m, K) ndarray of float64
    """
    k = np.asarray(knots_nm).size
    lo, a, b = hat_weights(knots_nm, wavelengths_nm)
    out = np.zeros((lo.size, k))
    rows = np.arange(lo.size)
    out[rows, lo] = a
    if k > 1:
        out[rows, lo + 1] += b
    return out


def hat_product_integrals(
    knots_nm: npt.ArrayLike,
    grid_nm: npt.ArrayLike,
    values: npt.ArrayLike,
    range_nm: tuple[float, float],
) -> np.ndarray:
    """``∫_range h_k(λ) · g(λ) dλ`` for every knot, ``g`` piecewise linear on ``grid_nm``.

    Exact: on every interval of the union of the knots, the grid and the range ends both
    factors are linear, and ``∫₀ʰ a(t) b(t) dt = h (2a₀b₀ + a₀b₁ + a₁b₀ + 2a₁b₁) / 6``.

    Parameters
    ----------
    knots_nm : (K,) array_like
        The hat functions' knots (the file's wavelengths).
    grid_nm : (G,) array_like
        Increasing nodes of ``g`` (``g`` is zero outside them).
    values : (G,) or (G, J) array_like
        ``g`` at the nodes.
    range_nm : (lo, hi)
        Integration range.

    Returns
    -------
    (K,) or (K, J) ndarray of float64
    """
    x = np.asarray(knots_nm, np.float64)
    g = np.asarray(grid_nm, np.float64)
    v = np.asarray(values, np.float64)
    flat = v.ndim == 1
    v2 = v.reshape(g.size, -1)
    lo, hi = float(range_nm[0]), float(range_nm[1])
    nodes = np.union1d(np.union1d(x, g), [lo, hi])
    nodes = nodes[(nodes >= max(lo, x[0], g[0])) & (nodes <= min(hi, x[-1], g[-1]))]
    out = np.zeros((x.size, v2.shape[1]))
    if nodes.size < 2:
        return out[:, 0] if flat else out
    a = hat_matrix(x, nodes)  # (n, K)
    b = np.stack([np.interp(nodes, g, v2[:, j]) for j in range(v2.shape[1])], axis=1)  # (n, J)
    h = np.diff(nodes)[:, None, None]
    a0, a1 = a[:-1, :, None], a[1:, :, None]
    b0, b1 = b[:-1, None, :], b[1:, None, :]
    out = (h * (2 * a0 * b0 + a0 * b1 + a1 * b0 + 2 * a1 * b1) / 6.0).sum(axis=0)
    return out[:, 0] if flat else out


def _close_handles(handles: list[Any]) -> None:
    """Close a store's map and file (its arrays are gone with it)."""
    for handle in handles:
        try:
            handle.close()
        except (BufferError, OSError, ValueError):  # pragma: no cover - a view outlived it
            pass
    handles.clear()


class _Store:
    """The region's values, ``(n, K)`` float32, in memory or in a temporary file.

    Written once in order (:meth:`append`), then read by row ranges (:meth:`rows`) and
    by gathers (:meth:`gather`).  The file is mapped read-only and its pages are released
    after every block (``MADV_DONTNEED``), so the resident memory stays at a block's size
    whatever the cube's; the operating system's page cache keeps what was read.
    """

    def __init__(self, n: int, k: int, budget_bytes: int) -> None:
        self.n, self.k = int(n), int(k)
        self.in_memory = self.n * self.k * 4 <= budget_bytes
        self._filled = 0
        self._file: IO[bytes] | None = None
        self._map: mmap.mmap | None = None
        self._lock = threading.Lock()
        if self.in_memory:
            self._values = np.zeros((self.n, self.k), np.float32)
        else:
            self._file = tempfile.TemporaryFile(prefix="specsource-cube-")
            self._values = np.zeros((0, self.k), np.float32)
        # The file (and its map) close when the store goes, not at interpreter exit.
        self._handles: list[Any] = [] if self._file is None else [self._file]
        weakref.finalize(self, _close_handles, self._handles)

    @property
    def nbytes(self) -> int:
        """Bytes of the values (in memory or on disk)."""
        return self.n * self.k * 4

    def append(self, block: np.ndarray) -> None:
        """The next ``(m, K)`` rows."""
        block = np.ascontiguousarray(block, np.float32).reshape(-1, self.k)
        if self.in_memory:
            self._values[self._filled : self._filled + len(block)] = block
        else:
            assert self._file is not None
            self._file.write(block.tobytes())
        self._filled += len(block)

    def close_writing(self) -> None:
        """After the last :meth:`append`: map the file for reading."""
        if self._file is not None and self._map is None:
            self._file.flush()
            if self.nbytes:
                self._map = mmap.mmap(self._file.fileno(), 0, access=mmap.ACCESS_READ)
                self._handles.insert(0, self._map)
                self._values = np.frombuffer(self._map, np.float32).reshape(self.n, self.k)

    def _release(self) -> None:
        if self._map is not None and hasattr(mmap, "MADV_DONTNEED"):
            self._map.madvise(mmap.MADV_DONTNEED)

    def rows(self, a: int, b: int) -> np.ndarray:
        """Rows ``a:b`` (a copy when read from the file)."""
        if self.in_memory:
            return self._values[a:b]
        out = np.array(self._values[a:b])
        self._release()
        return out

    def gather(self, idx: np.ndarray) -> np.ndarray:
        """Rows ``idx`` (any order), ``(len(idx), K)`` float32."""
        idx = np.asarray(idx, np.int64).reshape(-1)
        if self.in_memory:
            return self._values[idx]
        out = np.empty((idx.size, self.k), np.float32)
        order = np.argsort(idx, kind="stable")
        for a in range(0, idx.size, _BLOCK):
            sel = order[a : a + _BLOCK]
            out[sel] = self._values[idx[sel]]
            self._release()
        return out

    def blocks(self, idx: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
        """``(offset, rows of idx[offset:offset + block])`` over the index, in blocks."""
        for a in range(0, idx.size, _BLOCK):
            yield a, self.gather(idx[a : a + _BLOCK])


@dataclass(frozen=True)
class MeasuredReport:
    """What the measured model is, for the sidecar (``spectral.upsample``)."""

    record: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        """The record (JSON-friendly)."""
        return dict(self.record)


@dataclass(frozen=True, eq=False)
class MeasuredSpectra:
    """The piecewise-linear spectra of a spectral image's pixels (the model API).

    Parameters
    ----------
    wavelengths_nm : (K,) ndarray
        The file's sample wavelengths (the model's knots, :attr:`native_wavelengths_nm`).
    pixel_shape
        ``(H, W)`` of the region.
    store
        The ``(H·W, K)`` values (file units × the file's scale: W·m⁻²·sr⁻¹·nm⁻¹, or
        reflectance).
    radiance_scale
        ``2^EV`` (radiance) or ``2^EV · Y_w / 683`` (reflectance).
    illuminant
        Reflectance: the illuminant name (``E`` with ``Y = 1``); radiance: None.
    colourspace
        Working space of the job (its colorimetry's 1 nm grid is the XYZ quadrature's).
    report
        What the sidecar records about the measured spectra.
    """

    wavelengths_nm: np.ndarray
    pixel_shape: tuple[int, int]
    store: _Store = field(repr=False)
    radiance_scale: float = 1.0
    illuminant: str | None = None
    colourspace: str = "sRGB"
    report: MeasuredReport = field(default_factory=lambda: MeasuredReport({}), repr=False)
    method: str = "measured"
    dtype: np.dtype = field(default_factory=lambda: np.dtype(np.float32))

    def __len__(self) -> int:
        return int(self.pixel_shape[0] * self.pixel_shape[1])

    @property
    def native_wavelengths_nm(self) -> np.ndarray:
        """The knots: the generator's tables add them to their 1 nm grid (no line is lost)."""
        return self.wavelengths_nm

    @property
    def range_nm(self) -> tuple[float, float]:
        """The file's wavelength range (the spectra are zero outside it)."""
        return float(self.wavelengths_nm[0]), float(self.wavelengths_nm[-1])

    @property
    def nbytes(self) -> int:
        """Bytes of the values held (in memory, or in the temporary file)."""
        return self.store.nbytes

    def factor(self, wavelengths_nm: npt.ArrayLike) -> np.ndarray:
        """``f(λ)``: radiance scale × illuminant (reflectance)."""
        wl = np.asarray(wavelengths_nm, np.float64)
        if self.illuminant is None:
            return np.full(wl.shape, self.radiance_scale)
        return illuminant_spd(self.illuminant, wl) * self.radiance_scale

    def _index(self, index: npt.ArrayLike | slice | None) -> tuple[np.ndarray, tuple[int, ...]]:
        n = len(self)
        if index is None:
            return np.arange(n, dtype=np.int64), self.pixel_shape
        if isinstance(index, slice):
            idx = np.arange(n, dtype=np.int64)[index]
            return idx, idx.shape
        idx = np.asarray(index)
        if idx.dtype.kind not in "iu":
            raise OptionError("index", f"dtype {idx.dtype}; expected integer flat pixel indices")
        flat = idx.astype(np.int64).reshape(-1)
        if flat.size and (flat.min() < -n or flat.max() >= n):
            raise OptionError("index", f"indices outside 0..{n - 1}")
        return np.where(flat < 0, flat + n, flat), idx.shape

    def evaluate(
        self,
        wavelengths_nm: npt.ArrayLike | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """Spectra of pixels on a wavelength grid, W·m⁻²·sr⁻¹·nm⁻¹, float32.

        Parameters
        ----------
        wavelengths_nm : (m,) array_like, optional
            Wavelengths within 360–830 nm; default 380–780 nm every 5 nm.
        index : int array_like or slice, optional
            Flat pixel indices; default all pixels.

        Returns
        -------
        ndarray of float32
            ``(*index.shape, m)`` (``(H, W, m)`` for all pixels).
        """
        wl = check_wavelengths(wavelengths_nm).reshape(-1)
        idx, shape = self._index(index)
        # The two hats at each wavelength (a compiled sum, not a BLAS product with the
        # hat matrix: its rounding of a row would depend on the number of rows).
        from specsource.spectra._kernels import hat_fill

        lo, a, b = hat_weights(self.wavelengths_nm, wl)
        f = np.asarray(self.factor(wl), np.float64)
        a *= f
        b *= f
        out = np.empty((idx.size, wl.size), np.float32)
        for start, rows in self.store.blocks(idx):
            hat_fill(np.ascontiguousarray(rows), lo, a, b, out[start : start + len(rows)])
        return out.reshape(*shape, wl.size)

    def evaluate_at(self, wavelengths_nm: npt.ArrayLike, index: npt.ArrayLike) -> np.ndarray:
        """One value per (pixel, wavelength) pair, e.g. per ray (float32).

        Parameters
        ----------
        wavelengths_nm : (n,) array_like
            Wavelength of each ray, nm.
        index : (n,) int array_like
            Flat pixel index of each ray.

        Returns
        -------
        (n,) ndarray of float32
        """
        wl = check_wavelengths(wavelengths_nm)
        idx, _ = self._index(index)
        wl_b, idx_b = np.broadcast_arrays(wl.reshape(-1) if wl.ndim else wl, idx)
        shape = wl_b.shape
        lam, pix = wl_b.reshape(-1), idx_b.reshape(-1)
        x = self.wavelengths_nm
        out = np.zeros(lam.size, np.float64)
        if x.size > 1:
            j = np.clip(np.searchsorted(x, lam, side="right") - 1, 0, x.size - 2)
            t = (lam - x[j]) / (x[j + 1] - x[j])
            inside = (lam >= x[0]) & (lam <= x[-1])
            for a, rows in self.store.blocks(pix):
                s = slice(a, a + len(rows))
                r = np.arange(len(rows))
                jj = j[s]
                v = (1.0 - t[s]) * rows[r, jj] + t[s] * rows[r, jj + 1]
                out[s] = np.where(inside[s], v, 0.0)
        out *= self.factor(lam)
        return out.astype(np.float32).reshape(shape)

    def _weighted(
        self, weights: np.ndarray, index: npt.ArrayLike | slice | None
    ) -> tuple[np.ndarray, tuple[int, ...]]:
        idx, shape = self._index(index)
        out = np.empty((idx.size, *weights.shape[1:]))
        for a, rows in self.store.blocks(idx):
            out[a : a + len(rows)] = np.asarray(rows, np.float64) @ weights
        return out, shape

    def radiance_weights(self, range_nm: tuple[float, float] | None = None) -> np.ndarray:
        """``∫_range h_k · f dλ`` per knot: ``∫ L_p dλ = v_p · weights`` (exact)."""
        lo, hi = check_range(range_nm)
        grid = np.union1d(np.arange(np.floor(lo), np.ceil(hi) + 1.0), self.wavelengths_nm)
        grid = grid[(grid >= 360.0) & (grid <= 830.0)]
        return hat_product_integrals(self.wavelengths_nm, grid, self.factor(grid), (lo, hi))

    def xyz_weights(self) -> np.ndarray:
        """``∫ h_k · f · (x̄, ȳ, z̄) dλ`` over the colorimetry's range (360–780 nm), ``(K, 3)``."""
        cm = colorimetry(self.colourspace)
        ref = np.asarray(cm.wavelengths_nm, np.float64)
        grid = np.union1d(ref, self.wavelengths_nm)
        grid = grid[(grid >= ref[0]) & (grid <= ref[-1])]
        g = cmfs_at(grid) * self.factor(grid)[:, None]
        return hat_product_integrals(self.wavelengths_nm, grid, g, (float(ref[0]), float(ref[-1])))

    def integrated_radiance(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """``∫ L_p dλ`` over a range per pixel (W·m⁻²·sr⁻¹), exact for the interpolant.

        The values are non-negative (the job's NaN/negative policy has run), so this is
        also ``∫ max(L_p, 0) dλ``.
        """
        out, shape = self._weighted(self.radiance_weights(range_nm), index)
        return np.maximum(out, 0.0).reshape(shape)

    def xyz(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """``∫ L_p (x̄, ȳ, z̄) dλ`` per pixel, exact for the interpolant, ``(*shape, 3)``."""
        out, shape = self._weighted(self.xyz_weights(), index)
        return out.reshape(*shape, 3)


# -- the job's stage -------------------------------------------------------------------------


def measured_scene_window(
    width: int, height: int, crop: tuple[int, int, int, int] | None, factor: int
) -> tuple[tuple[int, int, int, int], int, int]:
    """The pixel window a crop keeps and the region's size after downsampling.

    Returns
    -------
    window : (x, y, w, h)
        Pixels of the file read (the crop, whole blocks only).
    rows, cols
        The region's size.

    Raises
    ------
    OptionError
        ``--downsample`` larger than the (cropped) image.
    """
    x, y, w, h = crop if crop is not None else (0, 0, width, height)
    f = max(1, int(factor))
    hh, ww = h // f, w // f
    if hh == 0 or ww == 0:
        raise OptionError("--downsample", f"{f} is larger than the {w} x {h} image")
    return (x, y, ww * f, hh * f), hh, ww


def measured_image(
    cube: Any,
    *,
    crop: tuple[int, int, int, int] | None = None,
    downsample: int = 1,
    nan: str = "error",
    gamut: str = "clip",
    exposure_ev: float = 0.0,
    white_luminance_cd_m2: float | None = None,
    interpretation: str = "emission",
    illuminant: str | None = None,
    colourspace: str = "sRGB",
    budget_bytes: int = CUBE_BUDGET_BYTES,
) -> ImageModel:
    """The job's model stage for a spectral image: read the cube's region, strip by strip.

    Parameters
    ----------
    cube
        The :class:`~specsource.imaging.spectral.SpectralCube`.
    crop, downsample
        ``--crop`` (in file pixels) and ``--downsample`` (block means, in linear light).
    nan
        ``"error"`` (default: refuse NaN/Inf values, saying how many and where) or
        ``"zero"``.
    gamut
        Negative values: ``"clip"`` (default: set to 0, noted), ``"error"`` (refuse);
        ``"keep"`` is refused when there are any (a negative radiance cannot be a ray).
    exposure_ev
        Multiplies the spectra by ``2^EV``.
    white_luminance_cd_m2
        Reflectance cubes: luminance of the white reflector (default 100 cd/m²); refused
        for radiance cubes, whose absolute scale is the file's.
    interpretation, illuminant
        ``--interpretation`` and ``--illuminant``: a reflectance cube is converted with the
        reflectance interpretation (default illuminant D65); a radiance cube is emission.
    colourspace
        The working space (its colorimetry gives the XYZ quadrature's grid).
    budget_bytes
        Values kept in memory up to this size, else in a temporary file.

    Returns
    -------
    ImageModel
        ``model`` a :class:`MeasuredSpectra`; ``mask`` the pixels with power in the file's
        range; ``measured`` the sidecar's record; ``notes`` what was decided.

    Raises
    ------
    ImageError
        NaN/Inf or negative values refused by the policy.
    OptionError
        Inconsistent options (``--white-luminance`` or ``--interpretation reflectance`` for
        a radiance cube, a one-wavelength cube).
    """
    notes: list[str] = []
    wl = np.asarray(cube.wavelengths_nm, np.float64)
    if wl.size < 2:
        raise OptionError(
            "--layer",
            f"{cube.path}: one wavelength ({wl[0]:g} nm) is no spectrum to sample; "
            "spectral input needs at least two wavelengths",
        )
    reflectance = cube.quantity == "reflectance"
    if reflectance:
        if interpretation != "reflectance":
            notes.append(
                "the spectral image holds reflectance: converted with --interpretation "
                f"reflectance under {illuminant or 'D65'}"
            )
        illuminant = illuminant or "D65"
        illuminant_spd(illuminant, np.array([560.0]))  # validates the name
        white = (
            DEFAULT_WHITE_CD_M2 if white_luminance_cd_m2 is None else float(white_luminance_cd_m2)
        )
        if white_luminance_cd_m2 is None:
            notes.append(
                f"reflectance spectra: the white reflector is {white:g} cd/m2 under {illuminant} "
                "(--white-luminance)"
            )
        scale = 2.0**exposure_ev * white / K_M_LM_PER_W
    else:
        if white_luminance_cd_m2 is not None:
            raise OptionError(
                "--white-luminance",
                f"{cube.path} states its spectral radiance ({cube.units}); the absolute scale is "
                "the file's (use --exposure to scale it)",
            )
        if interpretation == "reflectance":
            raise OptionError(
                "--interpretation",
                f"{cube.path} holds spectral radiance ({cube.component or 'cube'}), not "
                "reflectance; choose the T layer (--layer T) or --interpretation emission",
            )
        illuminant = None
        scale = 2.0**exposure_ev
    window, rows, cols = measured_scene_window(cube.width, cube.height, crop, downsample)
    x0, y0, w, h = window
    f = max(1, int(downsample))
    k = wl.size
    store = _Store(rows * cols, k, budget_bytes)
    mask = np.zeros((rows, cols), bool)
    nan_px = neg_px = 0
    first_nan: tuple[int, int] | None = None
    first_neg: tuple[int, int] | None = None
    step = max(f, int(cube.strip_rows) // f * f)
    for a in range(y0, y0 + h, step):
        b = min(y0 + h, a + step)
        block = cube.read_rows(a, b)[:, x0 : x0 + w]
        finite = np.isfinite(block)
        if not finite.all():
            bad = ~finite.all(axis=2)
            n_bad = int(np.count_nonzero(bad))
            if first_nan is None:
                r, c = (int(v[0]) for v in np.nonzero(bad))
                first_nan = (a + r, x0 + c)
            nan_px += n_bad
            if nan == "error":
                continue  # count them all, then refuse
            block = np.where(finite, block, np.float32(0.0))
        negative = block < 0
        if negative.any():
            neg = negative.any(axis=2)
            if first_neg is None:
                r, c = (int(v[0]) for v in np.nonzero(neg))
                first_neg = (a + r, x0 + c)
            neg_px += int(np.count_nonzero(neg))
            block = np.maximum(block, np.float32(0.0))
        if f > 1:
            n_r = (b - a) // f
            block = block.reshape(n_r, f, cols, f, k).mean(axis=(1, 3), dtype=np.float64)
        r0 = (a - y0) // f
        mask[r0 : r0 + block.shape[0]] = (block > 0).any(axis=2)
        store.append(block.astype(np.float32, copy=False))
    store.close_writing()
    where = cube.path
    if nan_px:
        assert first_nan is not None
        if nan == "error":
            raise ImageError(
                where,
                f"{nan_px} {'pixels hold' if nan_px != 1 else 'pixel holds'} NaN or Inf spectral "
                f"values (first at row {first_nan[0]}, column {first_nan[1]}); pass --nan zero to "
                "set them to 0",
            )
        notes.append(f"{nan_px} pixels held NaN or Inf spectral values; set to 0 (--nan zero)")
    if neg_px:
        assert first_neg is not None
        what = "radiance" if not reflectance else "reflectance"
        if gamut in ("error", "keep"):
            hint = "pass --gamut clip to set them to 0"
            why = (
                ""
                if gamut == "error"
                else " (--gamut keep cannot apply: a ray has no negative flux)"
            )
            raise ImageError(
                where,
                f"{neg_px} {'pixels hold' if neg_px != 1 else 'pixel holds'} negative spectral "
                f"{what} (first at row {first_neg[0]}, column {first_neg[1]}){why}; {hint}",
            )
        notes.append(f"{neg_px} pixels held negative spectral {what}; clipped to 0 (--gamut clip)")
    if not store.in_memory:
        notes.append(
            f"the spectra ({store.nbytes / 1e9:.1f} GB in float32) are held in a temporary file, "
            f"above the {budget_bytes / 2**30:.3g} GiB kept in memory"
        )
    if exposure_ev:
        notes.append(f"measured spectra scaled by 2^{exposure_ev:g} (--exposure)")
    step_nm = cube.step_nm
    record = {
        "measured": True,
        "layout": cube.layout,
        "component": cube.component,
        "quantity": cube.quantity,
        "count": int(k),
        "range_nm": [float(wl[0]), float(wl[-1])],
        "step_nm": step_nm,
        "uneven": step_nm is None,
        "units": cube.units,
        "units_source": cube.units_source,
        "scale_to_W_m2_sr_nm": cube.scale,
        "exposure_ev": float(exposure_ev),
        "illuminant": illuminant,
        "white_luminance_cd_m2": (white if reflectance else None),
        "nan_pixels": nan_px,
        "negative_pixels": neg_px,
        "in_memory": store.in_memory,
    }
    model = MeasuredSpectra(
        wavelengths_nm=wl,
        pixel_shape=(rows, cols),
        store=store,
        radiance_scale=float(scale),
        illuminant=illuminant,
        colourspace=colourspace,
        report=MeasuredReport(record),
    )
    return ImageModel(
        model=model,
        rgb=np.zeros((0, 3), np.float32),
        mask=mask,
        colourspace=colourspace,
        interpretation="reflectance" if reflectance else "emission",
        measured=record,
        notes=tuple(notes),
    )
