"""Render a ray file through a verification system into an irradiance image.

:func:`render` reads rays in chunks (bounded memory), traces each chunk through an
:class:`~specsource.preview.base.OpticalSystem`, carries the rays to the image plane and bins
them into a grid of pixels:

* ``grid="source"`` — the geometric image of the source's pixel grid: pixel centres and
  pitch are found by tracing small bundles from the scene centre and from points a quarter
  of the scene width and height away (the magnification "from the geometry"; exact for the
  ideal lens and a scene parallel to the target), so that a round trip compares pixel by
  pixel with the input image;
* ``grid="auto"`` — square pixels over where the rays land (the 0.05–99.95 % range of the
  hits, plus 2 %), the long side ``size_px`` pixels; the hits are spooled to a temporary
  file between the two passes, so memory stays bounded;
* an :class:`ImageGrid` — any fixed grid.

Per pixel it accumulates the tristimulus irradiance ``Σ Φ·T·(x̄, ȳ, z̄)(λ) / A`` (CIE 1931 2°,
:mod:`specsource.preview.colour`; ``T`` the system's transmission, ``A`` the pixel area in m²),
the ray count, and — with ``spectral=True`` — the irradiance of every wavelength band.
Bands are the distinct ray wavelengths (up to 64 of them), else 5 nm bins over 360–830 nm.

Energy is accounted for: ``flux_in = flux_out + missed + vignetted + absorbed`` and
``flux_out = flux_imaged + flux_outside``.
"""

from __future__ import annotations

import math
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from os import PathLike, fspath
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np

from specsource.errors import OptionError, SpecsourceError
from specsource.preview.base import OK, VIGNETTED, OpticalSystem, TraceOutput, propagate_to_plane
from specsource.preview.colour import cmfs_at, xyz_to_srgb8
from specsource.preview.geometry import RenderGeometry
from specsource.preview.ideal import IdealLens
from specsource.rays import RayBatch

__all__ = ["ImageGrid", "RenderResult", "RenderStats", "render", "render_ideal", "source_grid"]

#: At most this many distinct wavelengths are kept as separate bands.
MAX_DISCRETE_BANDS = 64
#: Band edges once there are more distinct wavelengths, nm.
BIN_EDGES_NM = np.arange(360.0, 830.0 + 1e-9, 5.0)

_AUTO_QUANTILE = 5e-4
_AUTO_MARGIN = 0.02
_AUTO_SAMPLE = 1_000_000
_DEFAULT_AUTO_PX = 512
_SPOOL_DTYPE = np.dtype([("x", "<f8"), ("y", "<f8"), ("w", "<f8"), ("wl", "<f4")])


# --------------------------------------------------------------------------- grid


@dataclass(frozen=True)
class ImageGrid:
    """Pixels on the image plane, in picture coordinates (right, up), mm.

    Parameters
    ----------
    x_min_mm, y_max_mm
        Left and top edges.
    pixel_width_mm, pixel_height_mm
        Pixel pitch.
    nx, ny
        Pixels across and down.
    kind
        ``"source"``, ``"auto"`` or ``"fixed"`` (for reports).
    """

    x_min_mm: float
    y_max_mm: float
    pixel_width_mm: float
    pixel_height_mm: float
    nx: int
    ny: int
    kind: str = "fixed"

    def __post_init__(self) -> None:
        if not (
            self.pixel_width_mm > 0 and self.pixel_height_mm > 0 and self.nx > 0 and self.ny > 0
        ):
            raise OptionError("--grid", f"expected positive pixel sizes and counts, got {self}")

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return (self.ny, self.nx)

    @property
    def size_mm(self) -> tuple[float, float]:
        """Width and height, mm."""
        return (self.nx * self.pixel_width_mm, self.ny * self.pixel_height_mm)

    @property
    def pixel_area_m2(self) -> float:
        """Area of one pixel, m²."""
        return self.pixel_width_mm * self.pixel_height_mm * 1e-6

    def flat_index(self, x_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
        """Row-major pixel index of picture points, −1 outside (or NaN)."""
        with np.errstate(invalid="ignore"):
            col = np.floor((np.asarray(x_mm) - self.x_min_mm) / self.pixel_width_mm)
            row = np.floor((self.y_max_mm - np.asarray(y_mm)) / self.pixel_height_mm)
            inside = (col >= 0) & (col < self.nx) & (row >= 0) & (row < self.ny)
        return np.where(inside, row * self.nx + col, -1).astype(np.int64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        w, h = self.size_mm
        return {
            "grid": self.kind,
            "pixels": [self.nx, self.ny],
            "pixel_size_mm": [self.pixel_width_mm, self.pixel_height_mm],
            "size_mm": [w, h],
            "extent_mm": {
                "x": [self.x_min_mm, self.x_min_mm + w],
                "y": [self.y_max_mm - h, self.y_max_mm],
            },
        }


def _bundle_image_point(
    system: OpticalSystem, geometry: RenderGeometry, point: np.ndarray
) -> np.ndarray:
    out = system.trace_bundle(geometry, point)
    x, y, reaches = propagate_to_plane(out, system.image_z_mm)
    if int(reaches.sum()) < 3:
        raise SpecsourceError(
            f"--grid source: rays from the scene point {np.round(point, 3).tolist()} (lens frame) "
            f"do not reach the image plane of {system.name}"
        )
    return np.array([-float(np.mean(x[reaches])), float(np.mean(y[reaches]))])


def source_grid(system: OpticalSystem, geometry: RenderGeometry) -> ImageGrid:
    """The geometric image of the source's pixel grid through a prepared system.

    Parameters
    ----------
    system
        A system whose image plane is set (:meth:`~OpticalSystem.prepare` called).
    geometry
        With the source's scene and image size (from its sidecar).

    Returns
    -------
    ImageGrid
        ``width × height`` pixels (or ``height × width`` when the system turns the picture
        by about 90°), centred on the image of the scene centre.

    Raises
    ------
    OptionError
        Without the scene geometry or the image size.
    """
    if geometry.scene is None or geometry.image_size_px is None:
        raise OptionError(
            "--grid", "source needs the ray file's JSON sidecar (its scene geometry and image size)"
        )
    nx, ny = geometry.image_size_px
    w, h = geometry.scene.width_mm, geometry.scene.height_mm
    pts = geometry.scene_points_lens(
        np.array([[0, 0], [w / 4, 0], [-w / 4, 0], [0, h / 4], [0, -h / 4]], np.float64)
    )
    c, ph, mh, pu, mu = (_bundle_image_point(system, geometry, p) for p in pts)
    e_col = (ph - mh) / (nx / 2)  # picture displacement per source column
    e_row = (mu - pu) / (ny / 2)  # per source row (rows run down the scene)
    if abs(e_col[0]) >= abs(e_col[1]):
        px, py, gnx, gny = abs(e_col[0]), abs(e_row[1]), nx, ny
    else:
        px, py, gnx, gny = abs(e_row[0]), abs(e_col[1]), ny, nx
    if not (px > 0 and py > 0):
        raise SpecsourceError(
            f"--grid source: {system.name} does not image the scene (zero magnification)"
        )
    return ImageGrid(
        x_min_mm=float(c[0] - gnx * px / 2),
        y_max_mm=float(c[1] + gny * py / 2),
        pixel_width_mm=float(px),
        pixel_height_mm=float(py),
        nx=int(gnx),
        ny=int(gny),
        kind="source",
    )


def _auto_grid(xs: np.ndarray, ys: np.ndarray, size_px: int) -> ImageGrid:
    if xs.size == 0:
        raise SpecsourceError("no ray reached the image plane: nothing to render")
    if xs.size > 2000:
        x0, x1 = np.quantile(xs, [_AUTO_QUANTILE, 1 - _AUTO_QUANTILE])
        y0, y1 = np.quantile(ys, [_AUTO_QUANTILE, 1 - _AUTO_QUANTILE])
    else:
        x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    wx, wy = float(x1 - x0), float(y1 - y0)
    span = max(wx, wy, 1e-6)
    wx, wy = max(wx, 1e-3 * span), max(wy, 1e-3 * span)
    wx, wy = wx * (1 + 2 * _AUTO_MARGIN), wy * (1 + 2 * _AUTO_MARGIN)
    pitch = max(wx, wy) / size_px
    nx, ny = max(1, math.ceil(wx / pitch - 1e-9)), max(1, math.ceil(wy / pitch - 1e-9))
    cx, cy = 0.5 * float(x0 + x1), 0.5 * float(y0 + y1)
    return ImageGrid(cx - nx * pitch / 2, cy + ny * pitch / 2, pitch, pitch, nx, ny, kind="auto")


# --------------------------------------------------------------------------- bands


class _Bands:
    """Band index of each wavelength: the distinct values, or fixed bins once there are many."""

    def __init__(self, max_discrete: int = MAX_DISCRETE_BANDS) -> None:
        self.max_discrete = max_discrete
        self.values = np.empty(0, np.float32)
        self.binned = False

    @property
    def n(self) -> int:
        return len(BIN_EDGES_NM) - 1 if self.binned else int(self.values.size)

    @property
    def wavelengths_nm(self) -> np.ndarray:
        if self.binned:
            return 0.5 * (BIN_EDGES_NM[:-1] + BIN_EDGES_NM[1:])
        return self.values.astype(np.float64)

    @property
    def edges_nm(self) -> np.ndarray | None:
        return BIN_EDGES_NM.copy() if self.binned else None

    @staticmethod
    def _bin(wl: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(BIN_EDGES_NM, np.asarray(wl, np.float64), side="right") - 1
        return np.clip(idx, 0, len(BIN_EDGES_NM) - 2)

    def update(self, wl: np.ndarray) -> np.ndarray | None:
        """Register wavelengths; returns old-index → new-index when the bands changed."""
        if self.binned:
            return None
        merged = np.union1d(self.values, np.unique(np.asarray(wl, np.float32)))
        if merged.size == self.values.size:
            return None
        old = self.values
        if merged.size > self.max_discrete:
            self.binned = True
            self.values = np.empty(0, np.float32)
            return self._bin(old)
        self.values = merged
        return np.searchsorted(merged, old)

    def index(self, wl: np.ndarray) -> np.ndarray:
        if self.binned:
            return self._bin(wl)
        return np.searchsorted(self.values, np.asarray(wl, np.float32))


def _remap(array: np.ndarray, mapping: np.ndarray, n_new: int) -> np.ndarray:
    new = np.zeros((n_new, *array.shape[1:]), array.dtype)
    if array.shape[0]:
        np.add.at(new, mapping, array)
    return new


# --------------------------------------------------------------------------- results


@dataclass
class RenderStats:
    """Ray and flux accounting of a render (fluxes in the ray file's unit, W or lm).

    ``flux_in = flux_out + flux_missed + flux_vignetted + flux_absorbed`` and
    ``flux_out = flux_imaged + flux_outside``.
    """

    n_rays: int = 0
    n_missed: int = 0
    n_vignetted: int = 0
    n_reached: int = 0
    n_outside: int = 0
    flux_in: float = 0.0
    flux_missed: float = 0.0
    flux_vignetted: float = 0.0
    flux_absorbed: float = 0.0
    flux_out: float = 0.0
    flux_outside: float = 0.0

    @property
    def n_lost(self) -> int:
        """Rays that missed or were vignetted."""
        return self.n_missed + self.n_vignetted

    @property
    def flux_imaged(self) -> float:
        """Flux that landed on the image grid."""
        return self.flux_out - self.flux_outside


@dataclass
class RenderResult:
    """A rendered image and its accounting.

    Attributes
    ----------
    system
        The system's description.
    geometry
        The lens frame and object distance used.
    grid
        The image grid.
    xyz : (ny, nx, 3) ndarray
        Tristimulus irradiance per pixel, W·m⁻² (CMF-weighted; lm·m⁻² units when the rays
        carry lm).
    ray_count : (ny, nx) ndarray of int64
        Rays per pixel.
    band_wavelengths_nm : (B,) ndarray
        Wavelength of each band (distinct ray wavelengths, or bin centres).
    band_edges_nm : (B + 1,) ndarray or None
        Bin edges when the bands are bins.
    band_irradiance : (B, ny, nx) ndarray or None
        Irradiance per band, W·m⁻² (``spectral=True`` only).
    band_rays, band_flux_in, band_flux_out : (B,) ndarray
        Rays and flux per band, in and reaching the image plane.
    band_deviation_deg : (B,) ndarray or None
        Angle between the mean direction of a band's rays before the system and after its
        dispersing element (prisms only), degrees.
    stats
        Ray and flux accounting.
    flux_units
        ``"W"`` or ``"lm"`` (``"W"`` when the file does not say).
    seconds
        Wall time.
    """

    system: dict[str, Any]
    geometry: RenderGeometry
    grid: ImageGrid
    xyz: np.ndarray
    ray_count: np.ndarray
    band_wavelengths_nm: np.ndarray
    band_edges_nm: np.ndarray | None
    band_irradiance: np.ndarray | None
    band_rays: np.ndarray
    band_flux_in: np.ndarray
    band_flux_out: np.ndarray
    band_deviation_deg: np.ndarray | None
    stats: RenderStats = field(default_factory=RenderStats)
    flux_units: str = "W"
    seconds: float = 0.0

    def band_flux_image(self) -> np.ndarray:
        """Flux per band and pixel, ``(B, ny, nx)`` (needs ``spectral=True``)."""
        if self.band_irradiance is None:
            raise ValueError("render with spectral=True to keep the per-band images")
        return self.band_irradiance * self.grid.pixel_area_m2

    def srgb8(self, exposure_ev: float | None = None) -> tuple[np.ndarray, float]:
        """The picture as 8-bit sRGB and the exposure used (None: auto)."""
        return xyz_to_srgb8(self.xyz, exposure_ev)

    def deviation_by_band(self) -> dict[str, float]:
        """Deviation per band, keyed by the wavelength in nm (empty without a prism)."""
        if self.band_deviation_deg is None:
            return {}
        return {
            f"{wl:g}": float(dev)
            for wl, dev, n in zip(
                self.band_wavelengths_nm, self.band_deviation_deg, self.band_rays, strict=True
            )
            if n > 0 and math.isfinite(dev)
        }

    def to_dict(self) -> dict[str, Any]:
        """The JSON report (see ``specsource render --json``)."""
        s = self.stats
        bands = []
        for k, wl in enumerate(self.band_wavelengths_nm):
            if self.band_rays[k] == 0:
                continue
            entry: dict[str, Any] = {
                "wavelength_nm": float(wl),
                "rays": int(self.band_rays[k]),
                "flux_in": float(self.band_flux_in[k]),
                "flux_out": float(self.band_flux_out[k]),
            }
            if self.band_edges_nm is not None:
                entry["range_nm"] = [float(self.band_edges_nm[k]), float(self.band_edges_nm[k + 1])]
            if self.band_deviation_deg is not None:
                entry["deviation_deg"] = float(self.band_deviation_deg[k])
            bands.append(entry)
        out: dict[str, Any] = {
            "system": self.system,
            "rays_traced": s.n_rays,
            "rays_lost": s.n_lost,
            "rays_missed": s.n_missed,
            "rays_vignetted": s.n_vignetted,
            "rays_reached_image": s.n_reached,
            "rays_outside_image": s.n_outside,
            "flux_units": self.flux_units,
            "flux_in": s.flux_in,
            "flux_out": s.flux_out,
            "flux_imaged": s.flux_imaged,
            "flux_lost": {
                "missed": s.flux_missed,
                "vignetted": s.flux_vignetted,
                "absorbed": s.flux_absorbed,
            },
            "flux_outside_image": s.flux_outside,
            "image_plane": {"z_mm": self.system.get("image_z_mm"), **self.grid.to_dict()},
            "bands": bands,
            "geometry": self.geometry.to_dict(),
            "seconds": self.seconds,
        }
        if self.band_deviation_deg is not None:
            out["deviation_deg"] = self.deviation_by_band()
        return out


# --------------------------------------------------------------------------- engine


class _Accumulator:
    def __init__(self, spectral: bool) -> None:
        self.spectral = spectral
        self.bands = _Bands()
        self.stats = RenderStats()
        self.band_rays = np.zeros(0, np.int64)
        self.band_flux_in = np.zeros(0)
        self.band_flux_out = np.zeros(0)
        self.band_dir_in = np.zeros((0, 3))
        self.band_dir_exit = np.zeros((0, 3))
        self.has_exit = False
        self.grid: ImageGrid | None = None
        self.xyz: np.ndarray | None = None
        self.count: np.ndarray | None = None
        self.band_images: np.ndarray | None = None

    def set_grid(self, grid: ImageGrid) -> None:
        self.grid = grid
        n = grid.nx * grid.ny
        self.xyz = np.zeros((n, 3))
        self.count = np.zeros(n, np.int64)
        if self.spectral:
            self.band_images = np.zeros((self.bands.n, n))

    def _update_bands(self, wl: np.ndarray) -> None:
        mapping = self.bands.update(wl)
        n = self.bands.n
        if mapping is None and self.band_rays.shape[0] == n:
            return
        if mapping is None:  # first bands
            mapping = np.arange(self.band_rays.shape[0])
        self.band_rays = _remap(self.band_rays, mapping, n)
        self.band_flux_in = _remap(self.band_flux_in, mapping, n)
        self.band_flux_out = _remap(self.band_flux_out, mapping, n)
        self.band_dir_in = _remap(self.band_dir_in, mapping, n)
        self.band_dir_exit = _remap(self.band_dir_exit, mapping, n)
        if self.band_images is not None:
            self.band_images = _remap(self.band_images, mapping, n)

    def add_traced(
        self,
        out: TraceOutput,
        direction_in: np.ndarray,
        flux: np.ndarray,
        wl: np.ndarray,
        image_z_mm: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Account for a traced chunk; returns picture x, y, weight and wavelength of the hits."""
        x, y, reaches = propagate_to_plane(out, image_z_mm)
        finite = reaches & np.isfinite(x) & np.isfinite(y) & np.isfinite(out.transmission)
        vign = out.status == VIGNETTED
        missed = ~finite & ~vign
        t = np.where(finite, np.clip(out.transmission, 0.0, 1.0), 0.0)
        w = flux * t
        s = self.stats
        s.n_rays += int(flux.size)
        s.n_missed += int(missed.sum())
        s.n_vignetted += int(vign.sum())
        s.n_reached += int(finite.sum())
        s.flux_in += float(flux.sum())
        s.flux_missed += float(flux[missed].sum())
        s.flux_vignetted += float(flux[vign].sum())
        s.flux_absorbed += float((flux[finite] * (1.0 - t[finite])).sum())
        s.flux_out += float(w[finite].sum())

        self._update_bands(wl)
        band = self.bands.index(wl)
        nb = self.bands.n
        self.band_rays += np.bincount(band, minlength=nb)
        self.band_flux_in += np.bincount(band, weights=flux, minlength=nb)
        self.band_flux_out += np.bincount(band[finite], weights=w[finite], minlength=nb)
        if out.exit_direction is not None:
            self.has_exit = True
            ok = (out.status == OK) & np.all(np.isfinite(out.exit_direction), axis=1)
            for k in range(3):
                self.band_dir_in[:, k] += np.bincount(
                    band[ok], weights=flux[ok] * direction_in[ok, k], minlength=nb
                )
                self.band_dir_exit[:, k] += np.bincount(
                    band[ok], weights=flux[ok] * out.exit_direction[ok, k], minlength=nb
                )
        return -x[finite], y[finite], w[finite], wl[finite]

    def bin(self, xd: np.ndarray, yd: np.ndarray, w: np.ndarray, wl: np.ndarray) -> None:
        grid = self.grid
        assert grid is not None and self.xyz is not None and self.count is not None
        flat = grid.flat_index(xd, yd)
        inside = flat >= 0
        self.stats.n_outside += int((~inside).sum())
        self.stats.flux_outside += float(w[~inside].sum())
        flat, w, wl = flat[inside], w[inside], wl[inside]
        n = grid.nx * grid.ny
        cmf = cmfs_at(wl)
        for k in range(3):
            self.xyz[:, k] += np.bincount(flat, weights=w * cmf[:, k], minlength=n)
        self.count += np.bincount(flat, minlength=n)
        if self.band_images is not None and flat.size:
            band = self.bands.index(wl)
            order = np.argsort(band, kind="stable")
            band, flat, w = band[order], flat[order], w[order]
            cuts = np.flatnonzero(np.diff(band)) + 1
            for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, band.size], strict=True):
                self.band_images[band[lo]] += np.bincount(
                    flat[lo:hi], weights=w[lo:hi], minlength=n
                )

    def deviation_deg(self) -> np.ndarray | None:
        if not self.has_exit:
            return None
        a, b = self.band_dir_in, self.band_dir_exit
        na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cross = np.linalg.norm(np.cross(a, b), axis=1)
            dot = np.einsum("ij,ij->i", a, b)
            dev = np.degrees(np.arctan2(cross, dot))
        return np.where((na > 0) & (nb > 0), dev, np.nan)


def _batches(
    rays: str | PathLike[str] | RayBatch | Iterable[RayBatch], chunk_rays: int
) -> tuple[Iterator[RayBatch], dict[str, Any] | None, int | None]:
    if isinstance(rays, str | PathLike):
        from specsource.formats import SidecarWarning, iter_rays, probe_rays

        path = Path(fspath(rays))
        chunks = iter(iter_rays(path, chunk_rays))
        info = probe_rays(path)  # its sidecar, checked against the file
        if info.metadata is None and info.sidecar_note is not None:
            warnings.warn(info.sidecar_note, SidecarWarning, stacklevel=3)
        return chunks, info.metadata, info.n_rays
    if isinstance(rays, RayBatch):
        n = len(rays)
        return iter(rays.take(slice(i, i + chunk_rays)) for i in range(0, n, chunk_rays)), None, n
    return iter(rays), None, None


def render(
    rays: str | PathLike[str] | RayBatch | Iterable[RayBatch],
    system: OpticalSystem | str | PathLike[str] = "ideal",
    *,
    geometry: RenderGeometry | None = None,
    object_distance_mm: float | None = None,
    grid: Literal["source", "auto"] | ImageGrid = "auto",
    size_px: int | None = None,
    spectral: bool = False,
    chunk_rays: int = 1 << 20,
    progress: Callable[[int, int | None], None] | None = None,
    **system_options: Any,
) -> RenderResult:
    """Trace rays through a verification system and bin them on its image plane.

    Parameters
    ----------
    rays
        A ray file (any format :func:`specsource.formats.read_rays` reads; its JSON sidecar
        gives the geometry when it matches the file — one that does not is ignored with a
        :class:`~specsource.formats.SidecarWarning`), a :class:`~specsource.rays.RayBatch`,
        or an iterable of batches.
    system
        An :class:`~specsource.preview.base.OpticalSystem`, or a name for
        :func:`specsource.preview.systems.make_system` (``"ideal"``, ``"singlet"``,
        ``"prism"``, ``"triplet"`` or a ``.zmx`` path) built with ``system_options``.
    geometry
        Lens frame, object distance and source grid; default: from the ray file's sidecar,
        else the lens at ``(0, 0, z)`` of the first ray, axis +z, object at infinity.
    object_distance_mm
        Overrides the geometry's object distance, mm.
    grid
        ``"source"``, ``"auto"`` or an :class:`ImageGrid` (see the module docstring).
    size_px
        Long side of an ``"auto"`` grid, pixels (default 512).
    spectral
        Keep one irradiance image per wavelength band (for a spectral EXR).
    chunk_rays
        Rays read and traced at a time (memory bound).
    progress
        Called with ``(rays_done, rays_total)`` after each chunk (total None when unknown).
    **system_options
        ``focal_length_mm``, ``glass``, ``focus_wavelength_nm``... when ``system`` is a name.

    Returns
    -------
    RenderResult

    Raises
    ------
    OptionError
        Bad option (unknown system, ``grid="source"`` without a sidecar...).
    SpecsourceError
        Unreadable ray file, or no ray reaches the image plane.
    """
    start = time.perf_counter()
    if isinstance(chunk_rays, bool) or not isinstance(chunk_rays, int) or chunk_rays < 1:
        raise OptionError("--chunk-rays", f"expected a positive integer, got {chunk_rays!r}")
    if size_px is not None and (
        isinstance(size_px, bool) or not isinstance(size_px, int) or size_px < 1
    ):
        raise OptionError("--size", f"expected a positive number of pixels, got {size_px!r}")
    if isinstance(grid, str) and grid not in ("source", "auto"):
        raise OptionError("--grid", f"expected source or auto, got {grid!r}")
    if isinstance(system, str | PathLike):
        from specsource.preview.systems import make_system

        system = make_system(system, **system_options)
    elif system_options:
        key = next(iter(system_options)).removesuffix("_mm").removesuffix("_nm")
        raise OptionError(
            f"--{key.replace('_', '-')}", "applies only when the system is given by name"
        )

    batches, sidecar, total = _batches(rays, chunk_rays)
    first: RayBatch | None = None
    if geometry is None:
        if sidecar is not None:
            geometry = RenderGeometry.from_sidecar(sidecar, path=fspath(rays))  # type: ignore[arg-type]
        else:
            first = next(batches, None)
            geometry = RenderGeometry.for_rays(first if first is not None else RayBatch.empty())
    if object_distance_mm is not None:
        geometry = geometry.with_object_distance(object_distance_mm)
    flux_units = "lm" if (sidecar or {}).get("units") == "photometric" else "W"

    system.prepare(geometry)
    acc = _Accumulator(spectral)
    if isinstance(grid, ImageGrid):
        acc.set_grid(grid)
    elif grid == "source":
        acc.set_grid(source_grid(system, geometry))

    spool: BinaryIO | None = None
    n_spooled = 0
    done = 0
    try:
        if acc.grid is None:
            spool = tempfile.TemporaryFile(prefix="specsource-render-")
        chain: list[RayBatch | Iterator[RayBatch]] = [first] if first is not None else []
        chain.append(batches)
        for batch in _chain(chain):
            if len(batch) == 0:
                continue
            q, e = geometry.batch_to_lens(batch)
            wl = np.asarray(batch.wavelength_nm, np.float32)
            if not (np.all(np.isfinite(wl)) and float(wl.min()) > 0):
                raise SpecsourceError(
                    f"{fspath(rays) if isinstance(rays, str | PathLike) else 'rays'}: rays without "
                    "a wavelength (a flux-only file?); rendering needs one wavelength per ray"
                )
            flux = np.asarray(batch.flux, np.float64)
            out = system.trace(q, e, wl.astype(np.float64))
            xd, yd, w, wl_hit = acc.add_traced(out, e, flux, wl, system.image_z_mm)
            if spool is None:
                acc.bin(xd, yd, w, wl_hit)
            else:
                rec = np.empty(xd.size, _SPOOL_DTYPE)
                rec["x"], rec["y"], rec["w"], rec["wl"] = xd, yd, w, wl_hit
                rec.tofile(spool)
                n_spooled += xd.size
            done += len(batch)
            if progress is not None:
                progress(done, total)
        if spool is not None:
            acc.set_grid(_auto_grid(*_spool_sample(spool, n_spooled), size_px or _DEFAULT_AUTO_PX))
            for rec in _spool_chunks(spool, n_spooled, chunk_rays):
                acc.bin(rec["x"], rec["y"], rec["w"], rec["wl"])
    finally:
        if spool is not None:
            spool.close()

    g = acc.grid
    assert g is not None and acc.xyz is not None and acc.count is not None
    area = g.pixel_area_m2
    band_irr = None
    if acc.band_images is not None:
        band_irr = (acc.band_images / area).reshape(acc.bands.n, g.ny, g.nx)
    return RenderResult(
        system=system.describe(),
        geometry=geometry,
        grid=g,
        xyz=(acc.xyz / area).reshape(g.ny, g.nx, 3),
        ray_count=acc.count.reshape(g.ny, g.nx),
        band_wavelengths_nm=acc.bands.wavelengths_nm,
        band_edges_nm=acc.bands.edges_nm,
        band_irradiance=band_irr,
        band_rays=acc.band_rays,
        band_flux_in=acc.band_flux_in,
        band_flux_out=acc.band_flux_out,
        band_deviation_deg=acc.deviation_deg(),
        stats=acc.stats,
        flux_units=flux_units,
        seconds=time.perf_counter() - start,
    )


def render_ideal(
    rays: str | PathLike[str] | RayBatch | Iterable[RayBatch],
    focal_length_mm: float = 50.0,
    *,
    glass: str | None = None,
    focus_wavelength_nm: float | None = None,
    **options: Any,
) -> RenderResult:
    """Render rays through an :class:`~specsource.preview.ideal.IdealLens` (see :func:`render`).

    Parameters
    ----------
    rays
        A ray file, a :class:`~specsource.rays.RayBatch` or an iterable of batches.
    focal_length_mm, glass, focus_wavelength_nm
        As :class:`~specsource.preview.ideal.IdealLens`.
    **options
        Passed to :func:`render` (``geometry``, ``object_distance_mm``, ``grid``,
        ``size_px``, ``spectral``, ``chunk_rays``).

    Returns
    -------
    RenderResult
    """
    lens = IdealLens(focal_length_mm, glass=glass, focus_wavelength_nm=focus_wavelength_nm)
    return render(rays, lens, **options)


def _chain(parts: list[RayBatch | Iterator[RayBatch]]) -> Iterator[RayBatch]:
    for part in parts:
        if isinstance(part, RayBatch):
            yield part
        else:
            yield from part


def _spool_chunks(spool: BinaryIO, n: int, chunk: int) -> Iterator[np.ndarray]:
    spool.seek(0)
    done = 0
    while done < n:
        count = min(chunk, n - done)
        rec = np.fromfile(spool, _SPOOL_DTYPE, count)
        if rec.size != count:  # pragma: no cover - the spool is our own file
            raise SpecsourceError("render: the temporary hit file is truncated")
        done += count
        yield rec


def _spool_sample(spool: BinaryIO, n: int) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, n // _AUTO_SAMPLE)
    xs, ys = [], []
    for rec in _spool_chunks(spool, n, 1 << 20):
        xs.append(rec["x"][::step])
        ys.append(rec["y"][::step])
    if not xs:
        return np.empty(0), np.empty(0)
    return np.concatenate(xs), np.concatenate(ys)
