"""The compact per-pixel spectral representation and what every method shares.

An upsampling method turns linear RGB into a :class:`SpectralCoefficients`
object: a few numbers per pixel (3 sigmoid coefficients and a scale, 3 basis
weights...) that :meth:`SpectralCoefficients.evaluate` turns into spectra for
any chunk of pixels and any wavelengths, so dense spectra of a whole image
never need to exist.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Self

import numpy as np
import numpy.typing as npt

from specsource.colourspace.spaces import resolve_colourspace
from specsource.errors import OptionError
from specsource.spectra._colorimetry import (
    DEFAULT_WAVELENGTHS_NM,
    K_M_LM_PER_W,
    WAVELENGTH_DOMAIN_NM,
    Colorimetry,
    colorimetry,
    illuminant_spd,
)

__all__ = [
    "MODES",
    "Request",
    "SpectralCoefficients",
    "UpsampleMethod",
    "UpsampleReport",
    "begin_request",
    "check_range",
    "check_wavelengths",
    "prepare_rgb",
    "trapezoid_grid",
]

#: The two interpretations of RGB (``DESIGN.md`` §5).
MODES = ("emission", "reflectance")

_BLOCK_ELEMENTS = 1 << 18  # spectral samples evaluated per block


@dataclass(frozen=True)
class UpsampleReport:
    """What an upsampling run could not do exactly, never hidden.

    Parameters
    ----------
    method, colourspace, mode
        What was run.
    n_pixels
        Pixels upsampled.
    n_unreachable
        Pixels whose spectrum misses the input colour by more than
        ``delta_E_threshold`` (CIEDE2000), or ``None`` where not checked.
    worst_delta_E
        The largest such miss over all checked pixels (ΔE00), or ``None``.
    delta_E_threshold
        The ΔE00 above which a pixel counts as unreachable.
    n_out_of_range
        Pixels whose (reflectance-like) spectrum leaves [0, 1] somewhere.
    min_value, max_value
        Extremes of those spectra (on the method's native samples).
    n_near_black
        Pixels flagged as too dark for the method (otsu2018).
    notes
        One-line remarks (how the check was made, why it was skipped).
    """

    method: str
    colourspace: str
    mode: str
    n_pixels: int
    n_unreachable: int | None = None
    worst_delta_E: float | None = None
    delta_E_threshold: float = 1.0
    n_out_of_range: int = 0
    min_value: float | None = None
    max_value: float | None = None
    n_near_black: int = 0
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary.

        Returns
        -------
        dict
            The fields by name, ``notes`` as a list.
        """
        d = asdict(self)
        d["notes"] = list(self.notes)
        return d


def check_wavelengths(wavelengths_nm: npt.ArrayLike | None) -> np.ndarray:
    """Validate wavelengths: finite, within 360–830 nm.

    Parameters
    ----------
    wavelengths_nm : array_like or None
        Wavelengths (nm), any shape; ``None`` gives
        :data:`~specsource.spectra._colorimetry.DEFAULT_WAVELENGTHS_NM`.

    Returns
    -------
    ndarray
        float64 wavelengths.

    Raises
    ------
    OptionError
        If any is NaN or outside the domain.
    """
    if wavelengths_nm is None:
        return np.array(DEFAULT_WAVELENGTHS_NM)
    wl = np.asarray(wavelengths_nm, float)
    lo, hi = WAVELENGTH_DOMAIN_NM
    if wl.size and not (np.all(np.isfinite(wl)) and wl.min() >= lo and wl.max() <= hi):
        raise OptionError(
            "wavelengths_nm",
            f"values from {np.nanmin(wl):g} to {np.nanmax(wl):g} nm; expected finite "
            f"wavelengths within {lo:g}–{hi:g} nm",
        )
    return wl


def check_range(range_nm: tuple[float, float] | None) -> tuple[float, float]:
    """Validate a wavelength range for the per-pixel integrals.

    Parameters
    ----------
    range_nm : (lo, hi) or None
        Within 360–830 nm, ``lo < hi``; ``None`` gives 380–780 nm.

    Returns
    -------
    (float, float)

    Raises
    ------
    OptionError
        For a range outside the domain, reversed or empty.
    """
    if range_nm is None:
        return 380.0, 780.0
    lo, hi = (float(v) for v in range_nm)
    dlo, dhi = WAVELENGTH_DOMAIN_NM
    if not (np.isfinite(lo) and np.isfinite(hi) and dlo <= lo < hi <= dhi):
        raise OptionError("range_nm", f"{range_nm!r}; expected lo < hi within {dlo:g}–{dhi:g} nm")
    return lo, hi


def trapezoid_grid(range_nm: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The reference quadrature of the per-pixel integrals: 1 nm trapezoid.

    Parameters
    ----------
    range_nm : (lo, hi)
        Validated range (:func:`check_range`).

    Returns
    -------
    grid : (m,) ndarray
        ``linspace(lo, hi, round(hi − lo) + 1)`` (steps of about 1 nm).
    weights : (m,) ndarray
        Trapezoid weights: ``Σ f(grid) · weights = np.trapezoid(f(grid), grid)``.
    """
    lo, hi = range_nm
    grid = np.linspace(lo, hi, max(2, round(hi - lo) + 1))
    dx = np.diff(grid)
    w = np.zeros(len(grid))
    w[:-1] += 0.5 * dx
    w[1:] += 0.5 * dx
    return grid, w


def prepare_rgb(
    rgb: npt.ArrayLike, mode: str, dtype: npt.DTypeLike | None = None
) -> tuple[np.ndarray, tuple[int, ...], np.dtype]:
    """Validate linear RGB and flatten it.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear RGB of the working space; ≥ 0, and ≤ 1 in reflectance mode.
    mode
        ``"emission"`` or ``"reflectance"``.
    dtype
        Output precision (``float32``/``float64``); default float32 for float32
        (or float16) input, float64 otherwise.

    Returns
    -------
    flat : (n, 3) ndarray
        The pixels, C order: float32 for float32 input (a view where the input
        is contiguous), float64 otherwise.
    pixel_shape
        ``rgb.shape[:-1]``.
    dtype
        The resolved output dtype.

    Raises
    ------
    OptionError
        For a bad mode or shape, NaN/Inf, negative values, or values above 1 in
        reflectance mode; the message says how many and what is expected.
    """
    if mode not in MODES:
        raise OptionError("mode", f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    a = np.asarray(rgb)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise OptionError("rgb", f"shape {a.shape}; expected (..., 3) linear RGB")
    if dtype is None:
        dtype = np.float32 if a.dtype in (np.float32, np.float16) else np.float64
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise OptionError("dtype", f"{dtype}; expected float32 or float64")
    from specsource.spectra._kernels import rgb_summary

    # float32 input stays float32 (no float64 copy of an image); the rest is float64
    flat = np.ascontiguousarray(
        a.reshape(-1, 3), np.float32 if a.dtype == np.float32 else np.float64
    )
    nonfinite, lo, hi = rgb_summary(flat) if flat.size else (False, 0.0, 0.0)
    if nonfinite or lo < 0 or (mode == "reflectance" and hi > 1.0):
        _refuse_rgb(flat, mode)
    return flat, a.shape[:-1], dtype


def _refuse_rgb(flat: np.ndarray, mode: str) -> None:
    """Raise the message for RGB that :func:`prepare_rgb` found invalid."""
    bad = ~np.isfinite(flat)
    if bad.any():
        raise OptionError(
            "rgb",
            f"{int(bad.any(-1).sum())} pixels have NaN or infinite components; expected "
            "finite values (decide a NaN policy before upsampling)",
        )
    neg = flat < 0
    if neg.any():
        raise OptionError(
            "rgb",
            f"{int(neg.any(-1).sum())} pixels have negative components (min "
            f"{flat.min():.3g}); expected ≥ 0 (apply a gamut policy first)",
        )
    if mode == "reflectance" and flat.size and flat.max() > 1.0:
        n = int((flat > 1.0).any(-1).sum())
        raise OptionError(
            "rgb",
            f"{n} pixels have components above 1 (max {flat.max():.6g}) in reflectance "
            "mode; expected [0, 1] (use mode='emission' for HDR values)",
        )


def _flat_index(index: npt.ArrayLike | slice, n: int) -> np.ndarray:
    if isinstance(index, slice):
        return np.arange(n)[index]
    idx = np.asarray(index)
    if idx.dtype.kind not in "iu":
        raise OptionError("index", f"dtype {idx.dtype}; expected integer flat pixel indices")
    if idx.size and (idx.min() < -n or idx.max() >= n):
        raise OptionError("index", f"indices outside 0..{n - 1}")
    return idx


@dataclass(frozen=True, eq=False)
class SpectralCoefficients(ABC):
    """Per-pixel spectral model of an image, evaluated on demand.

    The spectrum of pixel ``p`` at wavelength λ is
    ``radiance_scale · base_p(λ) · E(λ)``, where ``base_p`` is the method's
    reflectance-like spectrum (for emission already multiplied by the
    pixel's scale ``s = 2·max(rgb)`` where the method uses one), ``E`` the
    normalised illuminant (``Y = 1``; the working space's white for emission,
    the scene illuminant for reflectance under an illuminant, 1 for plain
    reflectance).

    Parameters
    ----------
    method
        Registry name of the method.
    colourspace
        Canonical working colour space.
    mode
        ``"emission"`` or ``"reflectance"``.
    pixel_shape
        Shape of the RGB input without its last axis.
    dtype
        float32 or float64: precision of :meth:`evaluate`.
    illuminant
        Name of ``E`` or ``None``.
    radiance_scale
        Overall factor: 1 (relative units, white has ``Y = 1``) or
        ``Y_w / 683`` for W·m⁻²·sr⁻¹·nm⁻¹.
    report
        What could not be done exactly.
    """

    method: str
    colourspace: str
    mode: str
    pixel_shape: tuple[int, ...]
    dtype: np.dtype
    illuminant: str | None
    radiance_scale: float
    report: UpsampleReport = field(repr=False)

    @classmethod
    def from_request(cls, request: Request, report: UpsampleReport, **arrays: Any) -> Self:
        """The model of a request: its method, space, mode, shape, dtype, illuminant, scale.

        Parameters
        ----------
        request
            What :func:`begin_request` validated.
        report
            What could not be done exactly.
        **arrays
            The per-pixel data of the subclass (``weights=...``, ``coefficients=...``).

        Returns
        -------
        SpectralCoefficients
            Of the subclass it is called on.
        """
        return cls(
            method=request.method,
            colourspace=request.colorimetry.name,
            mode=request.mode,
            pixel_shape=request.pixel_shape,
            dtype=request.dtype,
            illuminant=request.illuminant,
            radiance_scale=request.radiance_scale,
            report=report,
            **arrays,
        )

    def __len__(self) -> int:
        return int(np.prod(self.pixel_shape, dtype=np.int64))

    @property
    @abstractmethod
    def nbytes(self) -> int:
        """Memory held per image (bytes)."""

    @abstractmethod
    def _prepare(self, wavelengths_nm: np.ndarray, factor: np.ndarray | None) -> Any:
        """Per-call data for :meth:`_fill` (wavelength-dependent terms)."""

    @abstractmethod
    def _fill(self, ctx: Any, rows: slice | np.ndarray, out: np.ndarray) -> None:
        """Write the spectra (times the factor) of pixels ``rows`` into ``out``."""

    @abstractmethod
    def _base_pairs(self, wavelengths_nm: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Base spectrum of pixel idx[i] at wavelength[i], (n,)."""

    def _fill_all(self, ctx: Any, sel: slice | np.ndarray, out: np.ndarray) -> bool:
        """Fill all of ``out`` at once (a compiled kernel); ``False``: use :meth:`_fill` blocks."""
        return False

    def _factor(self, wavelengths_nm: np.ndarray) -> np.ndarray | None:
        if self.illuminant is None:
            return (
                None
                if self.radiance_scale == 1.0
                else np.full(wavelengths_nm.shape, self.radiance_scale)
            )
        return illuminant_spd(self.illuminant, wavelengths_nm) * self.radiance_scale

    def evaluate(
        self,
        wavelengths_nm: npt.ArrayLike | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """Spectra of all pixels or of a chunk, on a wavelength grid.

        Parameters
        ----------
        wavelengths_nm : (m,) array_like, optional
            Wavelengths in nm within 360–830; default 380–780 nm every 5 nm.
        index : int array_like or slice, optional
            Flat (C-order) pixel indices; default all pixels.

        Returns
        -------
        ndarray
            ``(*pixel_shape, m)`` for all pixels, ``(*index.shape, m)`` for a
            chunk.  Relative units (white: ``Y = Σ L ȳ · 1 nm = 1``), or
            W·m⁻²·sr⁻¹·nm⁻¹ when a white luminance was given; dimensionless
            reflectance in plain reflectance mode.
        """
        wl = check_wavelengths(wavelengths_nm).reshape(-1)
        n = len(self)
        if index is None:
            sel: slice | np.ndarray = slice(0, n)
            count, out_shape = n, self.pixel_shape
        elif isinstance(index, slice):
            start, stop, step = index.indices(n)
            sel = slice(start, stop, step) if step != 1 else slice(start, stop)
            count = len(range(start, stop, step))
            out_shape = (count,)
        else:
            idx = _flat_index(index, n)
            out_shape = idx.shape
            sel = idx.reshape(-1)
            count = sel.size
        f = self._factor(wl)
        ctx = self._prepare(wl, None if f is None else f.astype(self.dtype))
        out = np.empty((count, len(wl)), self.dtype)
        if self._fill_all(ctx, sel, out):
            return out.reshape(*out_shape, len(wl))
        # blocks small enough for the cache: every pass of the evaluation stays in it
        block = max(256, _BLOCK_ELEMENTS // max(1, len(wl)))
        for a in range(0, count, block):
            b = min(count, a + block)
            if isinstance(sel, slice):
                step = sel.step or 1
                rows: slice | np.ndarray = slice(sel.start + a * step, sel.start + b * step, step)
            else:
                rows = sel[a:b]
            self._fill(ctx, rows, out[a:b])
        return out.reshape(*out_shape, len(wl))

    def evaluate_at(self, wavelengths_nm: npt.ArrayLike, index: npt.ArrayLike) -> np.ndarray:
        """One value per (pixel, wavelength) pair, e.g. per ray.

        Parameters
        ----------
        wavelengths_nm : (n,) array_like
            Wavelength of each ray (nm, 360–830).
        index : (n,) int array_like
            Flat pixel index of each ray.

        Returns
        -------
        (n,) ndarray
            Spectral value of ray i's pixel at ray i's wavelength (units as in
            :meth:`evaluate`).
        """
        wl = check_wavelengths(wavelengths_nm)
        idx = _flat_index(index, len(self))
        wl, idx = np.broadcast_arrays(wl, idx)
        shape = wl.shape
        wl, idx = wl.reshape(-1), idx.reshape(-1)
        out = self._base_pairs(wl, idx)
        f = self._factor(wl)
        if f is not None:
            out *= f.astype(self.dtype)
        return out.reshape(shape)

    # ------------------------------------------------------------------
    # Per-pixel integrals
    # ------------------------------------------------------------------
    def _pixels(self, index: npt.ArrayLike | slice | None) -> tuple[np.ndarray, tuple[int, ...]]:
        """Flat non-negative pixel indices (int32 as given, else int64) and the output shape."""
        n = len(self)
        if index is None:
            return np.arange(n, dtype=np.int64), self.pixel_shape
        idx = _flat_index(index, n)
        shape = idx.shape
        flat = idx.reshape(-1)
        if flat.dtype != np.int32:  # an int32 index (a 4K frame's lit pixels) is kept as is
            flat = flat.astype(np.int64, copy=False)
        if flat.size and flat.min() < 0:
            flat = flat.astype(np.int64)
            flat = np.where(flat < 0, flat + n, flat)
        return flat, shape

    def radiance_weights(
        self, range_nm: tuple[float, float] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The reference quadrature of :meth:`integrated_radiance`, factor included.

        Parameters
        ----------
        range_nm : (lo, hi), optional
            Wavelength range (nm); default 380–780.

        Returns
        -------
        grid : (m,) ndarray
            The 1 nm grid (:func:`trapezoid_grid`).
        weights : (m,) ndarray
            Trapezoid weights × illuminant × radiance scale: for the base spectrum
            ``b`` on the grid, ``∫ L dλ = b @ weights``.
        """
        grid, w = trapezoid_grid(check_range(range_nm))
        f = self._factor(grid)
        return grid, (w if f is None else w * f)

    def xyz_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference quadrature of :meth:`xyz`, factor included.

        Returns
        -------
        grid : (N,) ndarray
            The working space's 1 nm reference grid (360–780 nm).
        weights : (N, 3) ndarray
            ``x̄ȳz̄ · 1 nm`` × illuminant × radiance scale: ``XYZ = b @ weights``.
        """
        cm = colorimetry(self.colourspace)
        grid = np.asarray(cm.wavelengths_nm, np.float64)
        f = self._factor(grid)
        W = np.asarray(cm.cmfs, np.float64)
        return grid, (W if f is None else W * f[:, None])

    def integrated_radiance_dense(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """The reference of :meth:`integrated_radiance`: dense 1 nm spectra, trapezoid.

        Parameters
        ----------
        range_nm, index
            As :meth:`integrated_radiance`.

        Returns
        -------
        ndarray of float64
            ``np.trapezoid(max(L, 0), grid)`` per pixel.
        """
        lo, hi = check_range(range_nm)
        idx, shape = self._pixels(index)
        grid = np.linspace(lo, hi, max(2, round(hi - lo) + 1))
        out = np.empty(idx.size)
        step = 8192
        for a in range(0, idx.size, step):
            s = np.asarray(self.evaluate(grid, index=idx[a : a + step]), np.float64)
            out[a : a + step] = np.trapezoid(np.maximum(s, 0.0), grid, axis=1)
        return out.reshape(shape)

    def xyz_dense(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """The reference of :meth:`xyz`: dense spectra on the 1 nm grid times the CMFs.

        Parameters
        ----------
        index
            As :meth:`xyz`.

        Returns
        -------
        ndarray of float64
            ``(*shape, 3)``.
        """
        idx, shape = self._pixels(index)
        cm = colorimetry(self.colourspace)
        grid = np.asarray(cm.wavelengths_nm, np.float64)
        cmfs = np.asarray(cm.cmfs, np.float64)
        out = np.empty((idx.size, 3))
        step = 8192
        for a in range(0, idx.size, step):
            s = np.asarray(self.evaluate(grid, index=idx[a : a + step]), np.float64)
            out[a : a + step] = s @ cmfs
        return out.reshape(*shape, 3)

    def integrated_radiance(
        self,
        range_nm: tuple[float, float] | None = None,
        index: npt.ArrayLike | slice | None = None,
    ) -> np.ndarray:
        """``∫ max(L_p(λ), 0) dλ`` over a range, per pixel, without dense spectra.

        The reference is :meth:`integrated_radiance_dense` (the 1 nm trapezoid
        of the clipped spectrum); methods compute it from tables or closed forms
        in O(1) per pixel (see ``docs/spectral.md`` for the error of each).

        Parameters
        ----------
        range_nm : (lo, hi), optional
            Wavelength range in nm within 360–830; default 380–780.
        index : int array_like or slice, optional
            Flat pixel indices; default all pixels.

        Returns
        -------
        ndarray of float64
            ``pixel_shape`` or ``index.shape``: W·m⁻²·sr⁻¹ with a white
            luminance, else relative (white: ``Y = 1``) or, for plain
            reflectance, nm.
        """
        return self.integrated_radiance_dense(range_nm, index)

    def xyz(self, index: npt.ArrayLike | slice | None = None) -> np.ndarray:
        """``∫ L_p(λ) (x̄, ȳ, z̄)(λ) dλ`` per pixel (1 nm sums over 360–780 nm), unclipped.

        For a reflectance under an illuminant this is the reflected colour
        (the white reflector has ``Y = 1`` in relative units).

        Parameters
        ----------
        index : int array_like or slice, optional
            Flat pixel indices; default all pixels.

        Returns
        -------
        ndarray of float64
            ``(*shape, 3)``, on the scale of :meth:`evaluate`.
        """
        return self.xyz_dense(index)


@dataclass(frozen=True, eq=False)
class Request:
    """The validated common arguments of one upsampling call.

    Parameters
    ----------
    method
        Registry name.
    rgb : (n, 3) float64 ndarray
        Flattened pixels.
    pixel_shape
        Shape of the input without its last axis.
    dtype
        Output precision.
    colorimetry
        Of the working colour space.
    mode
        ``"emission"`` or ``"reflectance"``.
    illuminant
        Illuminant multiplied into the spectra (the space's white for
        emission, the scene illuminant or ``None`` for reflectance).
    radiance_scale
        1, or ``Y_w / 683`` when a white luminance was given.
    """

    method: str
    rgb: np.ndarray
    pixel_shape: tuple[int, ...]
    dtype: np.dtype
    colorimetry: Colorimetry
    mode: str
    illuminant: str | None
    radiance_scale: float

    def report(self, **fields: Any) -> UpsampleReport:
        """The report of this request.

        Parameters
        ----------
        **fields
            The other fields of :class:`UpsampleReport` (``notes``, ``n_out_of_range``...).

        Returns
        -------
        UpsampleReport
            With this request's method, colour space, mode and pixel count.
        """
        return UpsampleReport(
            method=self.method,
            colourspace=self.colorimetry.name,
            mode=self.mode,
            n_pixels=len(self.rgb),
            **fields,
        )


def begin_request(
    method: UpsampleMethod,
    rgb: npt.ArrayLike,
    colourspace: str,
    mode: str,
    illuminant: str | None,
    white_luminance_cd_m2: float | None,
    dtype: npt.DTypeLike | None,
) -> Request:
    """Validate the arguments every method takes (see :func:`prepare_rgb`).

    Parameters
    ----------
    method
        The method's registry entry (its name for messages, the colour spaces it
        supports).
    rgb, mode, dtype
        As :func:`prepare_rgb`.
    colourspace
        Working colour space name.
    illuminant
        Reflectance mode only: scene illuminant name, or ``None``.
    white_luminance_cd_m2
        Positive luminance of the white (cd/m²), or ``None`` for relative units.

    Returns
    -------
    Request

    Raises
    ------
    OptionError
        For any invalid argument.
    """
    flat, shape, dt = prepare_rgb(rgb, mode, dtype)
    cs = resolve_colourspace(colourspace)
    if cs not in method.colourspaces:
        raise OptionError(
            "colourspace",
            f"{method.name} is defined for {', '.join(method.colourspaces)} only, not {cs}",
        )
    cm = colorimetry(cs)
    if mode == "emission":
        if illuminant is not None:
            raise OptionError(
                "illuminant",
                f"{illuminant!r} in emission mode; emission uses the working space's white "
                f"({cm.illuminant_name}); a scene illuminant needs mode='reflectance'",
            )
        ill: str | None = cm.illuminant_name
    else:
        ill = illuminant
        if ill is not None:
            if not isinstance(ill, str):
                raise OptionError("illuminant", f"{ill!r}; expected an illuminant name")
            illuminant_spd(ill, np.array([560.0]))  # validates the name
    scale = 1.0
    if white_luminance_cd_m2 is not None:
        y = white_luminance_cd_m2
        if (
            isinstance(y, bool)
            or not isinstance(y, (int, float, np.floating, np.integer))
            or not (np.isfinite(y) and y > 0)
        ):
            raise OptionError(
                "white_luminance_cd_m2", f"{y!r}; expected a positive luminance in cd/m²"
            )
        if ill is None:
            raise OptionError(
                "white_luminance_cd_m2",
                "plain reflectance is dimensionless; give an illuminant or use emission mode",
            )
        scale = float(y) / K_M_LM_PER_W
    return Request(
        method=method.name,
        rgb=flat,
        pixel_shape=tuple(shape),
        dtype=dt,
        colorimetry=cm,
        mode=mode,
        illuminant=ill,
        radiance_scale=scale,
    )


@dataclass(frozen=True)
class UpsampleMethod:
    """A registry entry of :data:`specsource.spectra.UPSAMPLE_METHODS`.

    Parameters
    ----------
    name
        Registry name (author and year).
    function
        ``function(rgb, *, colourspace, mode, illuminant,
        white_luminance_cd_m2, dtype, **options) -> SpectralCoefficients``.
    options
        The method-specific keyword options it accepts.
    modes
        The modes it supports.
    colourspaces
        The working spaces it supports.
    summary
        One line for ``--help`` and docs.
    """

    name: str
    function: Callable[..., SpectralCoefficients]
    options: tuple[str, ...]
    modes: tuple[str, ...]
    colourspaces: tuple[str, ...]
    summary: str
