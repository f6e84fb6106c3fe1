"""Dispersive-system studies: where three colours fail and a spectrum succeeds.

The studies take *ray files* of one scene (the three-colour ``rgb3`` source and the spectral
8-band, 31-band and continuous sources) and quantify:

* **prism** (60° F2 at minimum deviation + ideal camera lens): a white slit becomes one
  image of the slit per distinct wavelength.  Reported: the number of separate spots along
  the dispersion direction (runs of picture rows above 1 % of the peak row flux that carry
  at least 1 % of the flux each: sampling noise in a faint tail is not a spot), each band's
  displacement, and the *fraction of the dispersed band covered* — of the rows between the
  images of the shortest and the longest wavelength, the fraction above that threshold
  (a continuous spectrum covers ~1, three lines cover the three slit widths);
* **singlet** (N-BK7, f/5) focused at the green wavelength: the longitudinal chromatic focal
  shift of each band (best focus of an on-axis bundle at that wavelength minus the green
  focus, mm) and the colour fringes (RMS width of each band's image of the slit across the
  slit, and its excess over the green band's);
* **filter** (optional): a narrow-band or dichroic filter applied to the ray spectra
  (flux × T(λ)); the filtered picture of each source is compared pixel by pixel with a
  reference source's (ΔE2000, CIE 1976 L*a*b* relative to each source's unfiltered white;
  the unfiltered pictures' ΔE2000 too, the error the source has without the filter);
* **misplaced flux** (every system): of each source's picture, the fraction of its flux that
  lands in the wrong rows — half the L1 distance between its row-flux profile and the
  reference source's, each normalised to sum 1 (:func:`misplaced_flux`; 0 when the light
  falls where the reference's does, 1 when no row holds both).

:func:`slit_sources` writes the slit scene and converts it into every source variant the
installed specsource supports; variants it cannot make yet are listed in the report.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from specsource.errors import OptionError
from specsource.rays import RayBatch

__all__ = [
    "SOURCE_VARIANTS",
    "STUDY_SYSTEMS",
    "FilterSpec",
    "check_study_systems",
    "chromatic_focal_shift",
    "dispersion_study",
    "filtered",
    "format_study",
    "misplaced_flux",
    "parse_filter",
    "prism_metrics",
    "shared_grid",
    "singlet_metrics",
    "slit_image",
    "slit_sources",
]

#: Source variants of the studies: convert() options (spectral ones need the spectral mode).
SOURCE_VARIANTS: dict[str, dict[str, Any]] = {
    "rgb3": {"mode": "rgb3"},
    "bands8": {"mode": "spectral", "bands": 8},
    "bands31": {"mode": "spectral", "bands": 31},
    "continuous": {"mode": "spectral", "continuous": True},
}

#: Slit scene used by :func:`slit_sources`: image size (px), scene width (mm).
SLIT_IMAGE_PX = (32, 320)
SLIT_SCENE_WIDTH_MM = 300.0

_SPOT_THRESHOLD = 0.01
_SPOT_MIN_FLUX = 0.01


# --------------------------------------------------------------------------- sources


def slit_image(width_px: int = SLIT_IMAGE_PX[0], height_px: int = SLIT_IMAGE_PX[1]) -> np.ndarray:
    """A white horizontal slit one pixel high across the middle of a black picture, uint8."""
    img = np.zeros((height_px, width_px, 3), np.uint8)
    img[height_px // 2, :, :] = 255
    return img


def slit_sources(
    output_dir: str | os.PathLike[str],
    *,
    rays_per_pixel: int = 2000,
    variants: Sequence[str] = tuple(SOURCE_VARIANTS),
    seed: int = 1,
) -> dict[str, Path]:
    """Write the slit scene and convert it into each source variant.

    Parameters
    ----------
    output_dir
        Directory for ``slit.png`` and ``slit-<variant>.npy``.
    rays_per_pixel
        ``rays_per_pixel`` option of the conversion.
    variants
        Keys of :data:`SOURCE_VARIANTS`.
    seed
        Conversion seed.

    Returns
    -------
    dict
        Variant → ray file.
    """
    from specsource.preview.colour import write_png
    from specsource.source import convert

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = write_png(out / "slit.png", slit_image())
    made: dict[str, Path] = {}
    for name in variants:
        path = out / f"slit-{name}.npy"
        convert(
            png,
            path,
            scene_width=SLIT_SCENE_WIDTH_MM,
            rays_per_pixel=rays_per_pixel,
            seed=seed,
            **SOURCE_VARIANTS[name],
        )
        made[name] = path
    return made


# --------------------------------------------------------------------------- filters


@dataclass(frozen=True)
class FilterSpec:
    """A filter transmission ``T(λ)``.

    Attributes
    ----------
    kind
        ``"bandpass"`` (Gaussian of full width ``width_nm`` at half maximum),
        ``"longpass"`` or ``"shortpass"`` (a logistic edge, 10–90 % over ``width_nm``).
    center_nm
        Centre (bandpass) or edge (long/short pass), nm.
    width_nm
        FWHM or edge width, nm.
    """

    kind: str
    center_nm: float
    width_nm: float

    def transmission(self, wavelength_nm: np.ndarray) -> np.ndarray:
        """``T(λ)`` in [0, 1]."""
        lam = np.asarray(wavelength_nm, np.float64)
        if self.kind == "bandpass":
            sigma = self.width_nm / (2.0 * math.sqrt(2.0 * math.log(2.0)))
            return np.exp(-0.5 * ((lam - self.center_nm) / sigma) ** 2)
        k = 2.0 * math.log(9.0) / self.width_nm  # 10 % → 90 % over width_nm
        edge = 1.0 / (1.0 + np.exp(-k * (lam - self.center_nm)))
        return edge if self.kind == "longpass" else 1.0 - edge

    def label(self) -> str:
        """``bandpass 580/10 nm``-style label."""
        return f"{self.kind} {self.center_nm:g}/{self.width_nm:g} nm"


def parse_filter(spec: str) -> FilterSpec:
    """``bandpass:580:10``, ``longpass:560:20`` or ``shortpass:500:20`` → :class:`FilterSpec`."""
    parts = str(spec).split(":")
    kinds = ("bandpass", "longpass", "shortpass")
    try:
        kind, a, b = parts[0].lower(), float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        raise OptionError(
            "--filter", f"expected KIND:NM:NM (e.g. bandpass:580:10), got {spec!r}"
        ) from None
    if kind not in kinds or len(parts) != 3 or not (a > 0 and b > 0):
        raise OptionError(
            "--filter", f"expected {'|'.join(kinds)}:NM:NM with positive numbers, got {spec!r}"
        )
    return FilterSpec(kind, a, b)


def filtered(
    batches: Iterable[RayBatch], transmission: Callable[[np.ndarray], np.ndarray]
) -> Iterator[RayBatch]:
    """The batches with each ray's flux multiplied by ``transmission(λ)``."""
    for b in batches:
        t = transmission(b.wavelength_nm)
        yield RayBatch(
            b.x_mm, b.y_mm, b.z_mm, b.l, b.m, b.n, b.flux * t, b.wavelength_nm, b.row, b.col
        )


# --------------------------------------------------------------------------- metrics


def _row_profile(result: Any) -> np.ndarray:
    """Flux per picture row (the prism disperses along the picture's vertical)."""
    if result.band_irradiance is not None:
        return result.band_flux_image().sum(axis=(0, 2))
    return result.ray_count.sum(axis=1).astype(np.float64)


def misplaced_flux(profile: np.ndarray, reference: np.ndarray) -> float:
    """The fraction of ``profile``'s flux that lands where ``reference``'s does not.

    ``½ Σᵢ |pᵢ − rᵢ|`` with ``p = profile / Σ profile`` and ``r = reference / Σ reference``
    (half the L1, i.e. total-variation, distance between the two normalised profiles): the
    least fraction of the flux that must move to other bins to turn one profile into the
    other.  0 for proportional profiles, 1 for disjoint ones.

    Parameters
    ----------
    profile, reference : (n,) array_like
        Non-negative flux per bin (e.g. per picture row), on the same bins.

    Returns
    -------
    float
        In [0, 1].

    Raises
    ------
    ValueError
        Different shapes, a negative value, or a profile without flux.
    """
    p = np.asarray(profile, np.float64)
    r = np.asarray(reference, np.float64)
    if p.shape != r.shape:
        raise ValueError(f"profiles of shapes {p.shape} and {r.shape}; expected the same bins")
    if (p < 0).any() or (r < 0).any():
        raise ValueError("a flux profile has negative values")
    sp, sr = float(p.sum()), float(r.sum())
    if not (sp > 0 and sr > 0):
        raise ValueError("a flux profile holds no flux")
    return min(1.0, 0.5 * float(np.abs(p / sp - r / sr).sum()))


def _spots(profile: np.ndarray, above: np.ndarray) -> int:
    """Runs of rows above the threshold that carry at least 1 % of the flux each."""
    d = np.diff(np.r_[False, above, False].astype(np.int8))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    total = float(profile.sum())
    return sum(
        1 for a, b in zip(starts, ends, strict=True) if profile[a:b].sum() >= _SPOT_MIN_FLUX * total
    )


def prism_metrics(result: Any) -> dict[str, Any]:
    """Spots, band displacements and band coverage of a prism render (``spectral=True``)."""
    flux = result.band_flux_image()  # (B, ny, nx)
    rows = flux.sum(axis=2)  # (B, ny)
    profile = rows.sum(axis=0)
    if not np.any(profile > 0):
        return {"spots": 0, "band_covered_fraction": 0.0, "bands": []}
    g = result.grid
    y = g.y_max_mm - (np.arange(g.ny) + 0.5) * g.pixel_height_mm
    above = profile > _SPOT_THRESHOLD * profile.max()
    lit = [k for k in range(rows.shape[0]) if rows[k].sum() > 0]
    centroids = {k: float(np.sum(rows[k] * y) / rows[k].sum()) for k in lit}
    wl = result.band_wavelengths_nm
    k_lo, k_hi = min(lit, key=lambda k: wl[k]), max(lit, key=lambda k: wl[k])
    lo_row = round((g.y_max_mm - centroids[k_lo]) / g.pixel_height_mm - 0.5)
    hi_row = round((g.y_max_mm - centroids[k_hi]) / g.pixel_height_mm - 0.5)
    a, b = sorted((lo_row, hi_row))
    covered = float(above[a : b + 1].mean()) if b >= a else 0.0
    deviation = result.band_deviation_deg
    return {
        "spots": _spots(profile, above),
        "band_covered_fraction": covered,
        "dispersion_mm": abs(centroids[k_hi] - centroids[k_lo]),
        "pixel_mm": g.pixel_height_mm,
        "bands": [
            {
                "wavelength_nm": float(wl[k]),
                "centroid_y_mm": centroids[k],
                "deviation_deg": float(deviation[k]) if deviation is not None else None,
            }
            for k in sorted(lit, key=lambda k: wl[k])
        ],
    }


def chromatic_focal_shift(
    system: Any, geometry: Any, wavelengths_nm: Iterable[float]
) -> dict[float, float]:
    """Best focus of an on-axis bundle at each wavelength minus the system's focus, mm."""
    from specsource.preview.base import best_focus_z

    out = {}
    for wl in wavelengths_nm:
        z = best_focus_z(
            system.trace_bundle(geometry, None, float(wl)), what=f"bundle at {wl:g} nm"
        )
        out[float(wl)] = z - system.image_z_mm
    return out


def singlet_metrics(result: Any, system: Any) -> dict[str, Any]:
    """Focal shift and colour-fringe widths of a singlet render (``spectral=True``)."""
    flux = result.band_flux_image()
    rows = flux.sum(axis=2)
    g = result.grid
    y = g.y_max_mm - (np.arange(g.ny) + 0.5) * g.pixel_height_mm
    wl = result.band_wavelengths_nm
    lit = [k for k in range(rows.shape[0]) if rows[k].sum() > 0]
    shifts = chromatic_focal_shift(system, result.geometry, [wl[k] for k in lit])
    width = {}
    for k in lit:
        w = rows[k] / rows[k].sum()
        c = float(np.sum(w * y))
        width[k] = math.sqrt(float(np.sum(w * (y - c) ** 2)))
    k_focus = min(lit, key=lambda k: abs(wl[k] - system.focus_wavelength_nm))
    return {
        "focus_wavelength_nm": system.focus_wavelength_nm,
        "focal_shift_range_mm": float(max(shifts.values()) - min(shifts.values())),
        "fringe_excess_mm": float(max(width.values()) - width[k_focus]),
        "bands": [
            {
                "wavelength_nm": float(wl[k]),
                "focal_shift_mm": shifts[float(wl[k])],
                "slit_rms_width_mm": width[k],
            }
            for k in sorted(lit, key=lambda k: wl[k])
        ],
    }


def _lab(xyz: np.ndarray, white_y: float) -> np.ndarray:
    from specsource.colourspace._colour import import_colour

    colour = import_colour()
    white = colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])
    return colour.XYZ_to_Lab(xyz / white_y, colour.XYZ_to_xy(white))


def _filter_metrics(
    images: dict[str, tuple[np.ndarray, np.ndarray]], reference: str
) -> dict[str, Any]:
    from specsource.colourspace._colour import import_colour

    colour = import_colour()
    ref_f, ref_u = images[reference]
    ref_white = float(ref_u[..., 1].max()) or 1.0
    lab_ref, lab_ref_u = _lab(ref_f, ref_white), _lab(ref_u, ref_white)
    out = {}
    for name, (xyz_f, xyz_u) in images.items():
        white = float(xyz_u[..., 1].max()) or 1.0
        lit = (ref_u[..., 1] > 0) | (xyz_u[..., 1] > 0)
        de = colour.delta_E(_lab(xyz_f, white), lab_ref, method="CIE 2000")
        de_u = colour.delta_E(_lab(xyz_u, white), lab_ref_u, method="CIE 2000")
        de, de_u = (d[lit] if lit.any() else np.zeros(1) for d in (de, de_u))
        out[name] = {
            "delta_E2000_mean": float(np.mean(de)),
            "delta_E2000_p95": float(np.percentile(de, 95)),
            # the same without the filter: how far the source's own colours are
            "unfiltered_delta_E2000_mean": float(np.mean(de_u)),
        }
    return out


# --------------------------------------------------------------------------- the study

#: Systems of the dispersion study; the real ones (prism, singlet) need optiland.
STUDY_SYSTEMS = ("prism", "singlet", "ideal-chromatic")


def check_study_systems(systems: Sequence[str]) -> None:
    """Refuse unknown systems, and real ones without optiland, before anything is written.

    Raises
    ------
    OptionError
        A name not in :data:`STUDY_SYSTEMS`.
    MissingDependencyError
        ``prism`` or ``singlet`` without optiland (the ``verify`` extra).
    """
    from specsource.preview.systems import (
        _INSTALL_HINT,
        OPTILAND_VERSION,
        MissingDependencyError,
        optiland_available,
    )

    unknown = [s for s in systems if s not in STUDY_SYSTEMS]
    if unknown:
        raise OptionError("--systems", f"expected prism, singlet or ideal-chromatic, got {unknown}")
    real = [s for s in systems if s != "ideal-chromatic"]
    if real and not optiland_available():
        raise MissingDependencyError(
            f"--systems {','.join(real)}: needs optiland {OPTILAND_VERSION}, which is not "
            f"installed; install it with: {_INSTALL_HINT} (or use --systems ideal-chromatic)"
        )


def shared_grid(grids: Sequence[Any], size_px: int = 512) -> Any:
    """One square-pixel grid covering every grid of ``grids``, ``size_px`` on its long side.

    The pictures of one system then share one scale: a source whose light spreads over 3 mm
    fills a third of the height that one spreading over 9 mm does.
    """
    from specsource.preview.renderer import ImageGrid

    x0 = min(g.x_min_mm for g in grids)
    x1 = max(g.x_min_mm + g.size_mm[0] for g in grids)
    y1 = max(g.y_max_mm for g in grids)
    y0 = min(g.y_max_mm - g.size_mm[1] for g in grids)
    pitch = max(x1 - x0, y1 - y0) / size_px
    nx = max(1, math.ceil((x1 - x0) / pitch - 1e-9))
    ny = max(1, math.ceil((y1 - y0) / pitch - 1e-9))
    return ImageGrid(x0, y1, pitch, pitch, nx, ny, kind="shared")


def dispersion_study(
    rayfiles: Sequence[str | os.PathLike[str]],
    output_dir: str | os.PathLike[str],
    *,
    labels: Sequence[str] | None = None,
    systems: Sequence[str] = ("prism", "singlet"),
    focus_wavelength_nm: float = 550.0,
    filter_spec: str | FilterSpec | None = None,
    reference: str | os.PathLike[str] | None = None,
    exposure_ev: float | None = None,
) -> dict[str, Any]:
    """Run the dispersion study on ray files of one scene.

    Parameters
    ----------
    rayfiles
        Ray files (with sidecars), e.g. from :func:`slit_sources`.
    output_dir
        Where the pictures go (``<label>-<system>.png``).
    labels
        A name per ray file (default: the file stems).
    systems
        Any of ``"prism"``, ``"singlet"``, ``"ideal-chromatic"`` (an ideal N-BK7 thin lens).
    focus_wavelength_nm
        Minimum-deviation wavelength of the prism and focus of the lenses, nm.
    filter_spec
        A :class:`FilterSpec` or ``KIND:NM:NM`` for the filter study, or None.
    reference
        Ray file the filter study compares against (default: the last of ``rayfiles``,
        which should be the continuous source).  The misplaced flux of every system is
        measured against it too when it is one of ``rayfiles`` (the default is).
    exposure_ev
        Fixed exposure of the pictures (default: auto per picture).

    Returns
    -------
    dict
        JSON-friendly report: per source and system, the metrics above and the pictures;
        ``grids``: per system, the image grid all its pictures share (one scale, so their
        spreads compare); ``misplaced_flux_reference``: the source each system entry's
        ``misplaced_flux`` (:func:`misplaced_flux` of the row-flux profiles, on that grid)
        is measured against, or None.

    Raises
    ------
    OptionError, MissingDependencyError
        Bad options, or a real system without optiland: checked before anything is written.
    """
    from specsource.preview.output import write_render_outputs
    from specsource.preview.renderer import render

    paths = [Path(p) for p in rayfiles]
    if not paths:
        raise OptionError("RAYFILES", "expected at least one ray file")
    names = list(labels) if labels else [p.stem for p in paths]
    if len(names) != len(paths):
        raise OptionError(
            "--label", f"expected {len(paths)} labels (one per ray file), got {len(names)}"
        )
    check_study_systems(systems)
    spec = parse_filter(filter_spec) if isinstance(filter_spec, str) else filter_spec
    out_dir = Path(output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ref_name = _profile_reference(paths, names, reference)
    report: dict[str, Any] = {
        "focus_wavelength_nm": focus_wavelength_nm,
        "sources": {name: {"rayfile": str(path)} for name, path in zip(names, paths, strict=True)},
        "grids": {},
        "misplaced_flux_reference": ref_name,
    }
    for sys_name in systems:
        # Every source through this system, then one grid for all their pictures.
        runs = []
        for path in paths:
            system = _study_system(sys_name, focus_wavelength_nm)
            runs.append((path, system, render(path, system, grid="auto", spectral=True)))
        grid = shared_grid([r.grid for _, _, r in runs])
        report["grids"][sys_name] = grid.to_dict()
        profiles = {}
        for name, (path, system, result) in zip(names, runs, strict=True):
            if result.grid != grid:
                result = render(path, system, grid=grid, spectral=True)
            png = write_render_outputs(
                result, out_dir / f"{name}-{sys_name}.png", exposure_ev=exposure_ev
            )
            metrics = (
                prism_metrics(result) if sys_name == "prism" else singlet_metrics(result, system)
            )
            report["sources"][name][sys_name] = {
                "png": str(png.png),
                "rays_traced": result.stats.n_rays,
                "rays_imaged": result.stats.n_reached,
                **metrics,
            }
            profiles[name] = _row_profile(result)
        for name in names:
            report["sources"][name][sys_name]["misplaced_flux"] = _misplaced_or_none(
                profiles, name, ref_name
            )
    if spec is not None:
        report["filter"] = _filter_study(paths, names, spec, reference, out_dir, exposure_ev)
    return report


def _profile_reference(
    paths: list[Path], names: list[str], reference: str | os.PathLike[str] | None
) -> str | None:
    """The source the misplaced flux is measured against: the filter's reference if rendered."""
    if reference is None:
        return names[-1]
    ref = Path(reference).resolve()
    return next((n for n, p in zip(names, paths, strict=True) if p.resolve() == ref), None)


def _misplaced_or_none(profiles: dict[str, np.ndarray], name: str, ref: str | None) -> float | None:
    if ref is None or not (profiles[name].sum() > 0 and profiles[ref].sum() > 0):
        return None
    return misplaced_flux(profiles[name], profiles[ref])


def _study_system(sys_name: str, focus_wavelength_nm: float) -> Any:
    from specsource.preview.systems import make_system

    if sys_name == "ideal-chromatic":
        return make_system(
            "ideal", glass="N-BK7", focal_length_mm=100.0, focus_wavelength_nm=focus_wavelength_nm
        )
    return make_system(sys_name, focus_wavelength_nm=focus_wavelength_nm)


def _filter_study(
    paths: list[Path],
    names: list[str],
    spec: FilterSpec,
    reference: str | os.PathLike[str] | None,
    out_dir: Path,
    exposure_ev: float | None,
) -> dict[str, Any]:
    from specsource.formats import check_sidecar, iter_rays
    from specsource.preview.geometry import RenderGeometry
    from specsource.preview.output import write_render_outputs
    from specsource.preview.renderer import render

    if reference is not None:
        paths = [*paths, Path(reference)]
        names = [*names, "reference"]
    ref_name = names[-1]
    images = {}
    for name, path in zip(names, paths, strict=True):
        found = check_sidecar(path)
        side = found.payload
        if side is None:
            why = f" ({found.note})" if found.ignored and found.note else ""
            raise OptionError(
                "--filter", f"{path}: the filter study needs the ray file's JSON sidecar{why}"
            )
        geometry = RenderGeometry.from_sidecar(side, path=path)
        plain = render(path, "ideal", grid="source")
        through = render(
            filtered(iter_rays(path), spec.transmission), "ideal", geometry=geometry, grid="source"
        )
        write_render_outputs(through, out_dir / f"{name}-filter.png", exposure_ev=exposure_ev)
        images[name] = (through.xyz, plain.xyz)
    return {
        "filter": spec.label(),
        "reference": ref_name,
        "sources": _filter_metrics(images, ref_name),
    }


def format_study(report: dict[str, Any]) -> str:
    """A short text summary of :func:`dispersion_study`'s report."""
    lines = [f"focus / minimum deviation at {report['focus_wavelength_nm']:g} nm"]
    ref = report.get("misplaced_flux_reference")
    for name, entry in report["sources"].items():
        lines.append(f"{name}:")
        if "prism" in entry:
            p = entry["prism"]
            lines.append(
                f"  prism    {p['spots']} spot(s), {100 * p['band_covered_fraction']:.0f}% of the dispersed band covered"
                + _misplaced_text(p, name, ref)
            )
        for key in ("singlet", "ideal-chromatic"):
            if key in entry:
                s = entry[key]
                lines.append(
                    f"  {key:8s} focal shift range {s['focal_shift_range_mm']:.3f} mm, "
                    f"colour fringe excess {1000 * s['fringe_excess_mm']:.1f} µm"
                    + _misplaced_text(s, name, ref)
                )
    if "filter" in report:
        f = report["filter"]
        lines.append(f"filter {f['filter']} (reference {f['reference']}):")
        for name, m in f["sources"].items():
            lines.append(
                f"  {name}: ΔE2000 mean {m['delta_E2000_mean']:.2f}, 95% {m['delta_E2000_p95']:.2f}"
            )
    return "\n".join(lines)


def _misplaced_text(entry: dict[str, Any], name: str, ref: str | None) -> str:
    value = entry.get("misplaced_flux")
    if value is None or name == ref:
        return ""
    return f", {100 * value:.1f}% of the flux misplaced (against {ref})"
