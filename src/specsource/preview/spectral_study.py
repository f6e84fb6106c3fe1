"""A spectral slit scene: its measured spectra against its RGB preview upsampled.

Two slit scenes whose spectra no RGB upsampling can make, each written as a spectral OpenEXR
(Fichet 2021 ``S0.<λ>nm`` channels plus an exact R, G, B preview):

* ``line``: a narrow emission line (Gaussian, :data:`LINE_FWHM_NM` FWHM at :data:`LINE_NM`,
  :data:`LINE_FRACTION` of the radiance) on a dim D65-shaped continuum — a sodium lamp;
* ``notch``: D65 with a deep box-shaped notch (:data:`NOTCH_FWHM_NM` wide at
  :data:`NOTCH_NM`, down to :data:`NOTCH_FLOOR` of the continuum) — daylight through a notch
  filter, or the Fraunhofer D line exaggerated.

Both slits have a luminance of :data:`SLIT_LUMINANCE_CD_M2`; their colours lie inside sRGB, so
the preview holds the spectra's XYZ exactly (computed with the package's colorimetry, the
same quadrature the measured-spectra model uses): whatever differs between the two sources is
the spectrum, not the colour.

:func:`spectral_slit_sources` converts each scene (a) with its measured spectra and (b) with
``ignore_spectra`` (the preview upsampled, one source per method);
:func:`spectral_slit_study` runs :func:`~specsource.preview.studies.dispersion_study` on each
scene's sources with the measured one as the reference of the filter's ΔE2000 and of the
misplaced flux.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from specsource.errors import OptionError, SpecsourceError

__all__ = [
    "LINE_FRACTION",
    "LINE_FWHM_NM",
    "LINE_NM",
    "NOTCH_FLOOR",
    "NOTCH_FWHM_NM",
    "NOTCH_NM",
    "SLIT_LUMINANCE_CD_M2",
    "SPECTRAL_SCENES",
    "feature_band_nm",
    "format_spectral_study",
    "preview_rgb",
    "scene_spectrum",
    "scene_wavelengths_nm",
    "spectral_slit_sources",
    "spectral_slit_study",
    "upsampling_methods",
    "write_spectral_slit",
]

#: The spectral slit scenes.
SPECTRAL_SCENES = ("line", "notch")

#: The emission line: centre (nm), full width at half maximum (nm), fraction of the radiance.
LINE_NM = 589.0
LINE_FWHM_NM = 3.0
LINE_FRACTION = 0.6

#: The notch: centre (nm), full width at half depth (nm), the floor (fraction of the
#: continuum left at its bottom: 0.01 is 99 % deep), and the width of its linear edges (nm).
NOTCH_NM = 589.0
NOTCH_FWHM_NM = 10.0
NOTCH_FLOOR = 0.01
NOTCH_EDGE_NM = 1.0

#: Luminance of both slits (cd/m²); the preview's white luminance is the conversion's default.
SLIT_LUMINANCE_CD_M2 = 100.0
_PREVIEW_WHITE_CD_M2 = 100.0

_MISPLACED = (
    "half the L1 distance between the normalised row-flux profiles of the source's and the "
    "measured source's pictures on one grid: ½ Σ_rows |p/Σp − r/Σr|, the least fraction of "
    "the flux that must move to other rows to turn one into the other (0 same, 1 disjoint)"
)


def scene_wavelengths_nm() -> np.ndarray:
    """The files' channels: 380–780 nm every 5 nm, and every 0.5 nm within 15 nm of 589 nm."""
    fine = np.arange(LINE_NM - 15.0, LINE_NM + 15.0 + 1e-9, 0.5)
    return np.union1d(np.arange(380.0, 781.0, 5.0), fine)


def _continuum(wavelength_nm: np.ndarray) -> np.ndarray:
    from specsource.spectra._colorimetry import illuminant_spd

    return np.asarray(illuminant_spd("D65", wavelength_nm), np.float64)


def _interpolant_integral(values: np.ndarray, wavelength_nm: np.ndarray) -> float:
    """``∫ L dλ`` of the piecewise-linear interpolant (what the measured model integrates)."""
    return float(np.trapezoid(values, wavelength_nm))


def scene_spectrum(scene: str, wavelength_nm: np.ndarray | None = None) -> np.ndarray:
    """Spectral radiance of a slit, W·m⁻²·sr⁻¹·nm⁻¹, sampled at ``wavelength_nm``.

    Parameters
    ----------
    scene
        ``"line"`` or ``"notch"``.
    wavelength_nm : (K,) ndarray, optional
        Sample wavelengths (default :func:`scene_wavelengths_nm`, the files' grid).  The
        normalisations (line fraction, luminance) are those of the samples' piecewise-linear
        interpolant.

    Returns
    -------
    (K,) ndarray of float64
    """
    wl = scene_wavelengths_nm() if wavelength_nm is None else np.asarray(wavelength_nm, float)
    cont = _continuum(wl)
    if scene == "line":
        sigma = LINE_FWHM_NM / (2.0 * math.sqrt(2.0 * math.log(2.0)))
        line = np.exp(-0.5 * ((wl - LINE_NM) / sigma) ** 2)
        values = LINE_FRACTION * line / _interpolant_integral(line, wl) + (
            1.0 - LINE_FRACTION
        ) * cont / _interpolant_integral(cont, wl)
    elif scene == "notch":
        inside = (NOTCH_FWHM_NM / 2.0 + NOTCH_EDGE_NM / 2.0 - np.abs(wl - NOTCH_NM)) / NOTCH_EDGE_NM
        values = cont * (1.0 - (1.0 - NOTCH_FLOOR) * np.clip(inside, 0.0, 1.0))
    else:
        raise OptionError("scene", f"expected one of {', '.join(SPECTRAL_SCENES)}, got {scene!r}")
    from specsource.spectra._colorimetry import K_M_LM_PER_W

    y = _xyz(wl, values)[1]
    return values * (SLIT_LUMINANCE_CD_M2 / K_M_LM_PER_W / y)


def _xyz(wavelength_nm: np.ndarray, radiance: np.ndarray) -> np.ndarray:
    """``∫ L (x̄, ȳ, z̄) dλ`` of the interpolant, exactly as the measured-spectra model does."""
    from specsource.spectra._colorimetry import cmfs_at, colorimetry
    from specsource.spectra.measured import hat_product_integrals

    ref = np.asarray(colorimetry("sRGB").wavelengths_nm, np.float64)
    grid = np.union1d(ref, wavelength_nm)
    grid = grid[(grid >= ref[0]) & (grid <= ref[-1])]
    weights = hat_product_integrals(
        wavelength_nm, grid, cmfs_at(grid), (float(ref[0]), float(ref[-1]))
    )
    return np.asarray(radiance, np.float64) @ weights


def preview_rgb(wavelength_nm: np.ndarray, radiance: np.ndarray) -> np.ndarray:
    """Linear sRGB of a spectral radiance, RGB 1.0 = 100 cd/m² (the conversion's default white).

    Parameters
    ----------
    wavelength_nm : (K,) ndarray
        Sample wavelengths.
    radiance : (K,) ndarray
        Spectral radiance there, W·m⁻²·sr⁻¹·nm⁻¹.

    Returns
    -------
    (3,) ndarray
        ``M⁻¹ · XYZ · 683 / 100`` with ``M`` the package's sRGB matrix (integrated D65 white);
        an out-of-gamut colour would have a negative component.
    """
    from specsource.spectra._colorimetry import K_M_LM_PER_W, colorimetry

    xyz = _xyz(np.asarray(wavelength_nm, np.float64), radiance)
    rgb = np.asarray(colorimetry("sRGB").xyz_to_rgb, np.float64) @ xyz
    return rgb * (K_M_LM_PER_W / _PREVIEW_WHITE_CD_M2)


def feature_band_nm(scene: str) -> tuple[float, float]:
    """The band of the scene's feature: the line ± its FWHM, or the notch's half-depth width."""
    if scene == "line":
        return LINE_NM - LINE_FWHM_NM, LINE_NM + LINE_FWHM_NM
    return NOTCH_NM - NOTCH_FWHM_NM / 2.0, NOTCH_NM + NOTCH_FWHM_NM / 2.0


def write_spectral_slit(path: str | os.PathLike[str], scene: str) -> Path:
    """Write a slit scene as a spectral OpenEXR: ``S0`` channels and the R, G, B preview.

    The picture is that of :func:`~specsource.preview.studies.slit_image` (a slit one pixel
    high across a black 32 × 320 picture); every slit pixel has the scene's spectrum.

    Parameters
    ----------
    path
        Output ``.exr``; its directory must exist.
    scene
        ``"line"`` or ``"notch"``.

    Returns
    -------
    Path
    """
    from specsource.preview.exr import write_spectral_exr
    from specsource.preview.studies import SLIT_IMAGE_PX

    wl = scene_wavelengths_nm()
    radiance = scene_spectrum(scene, wl)
    rgb = preview_rgb(wl, radiance)
    if (rgb < 0).any():  # the scene constants keep it inside sRGB: the preview is exact
        raise SpecsourceError(f"the {scene} slit's colour lies outside sRGB: {rgb}")
    width, height = SLIT_IMAGE_PX
    cube = np.zeros((wl.size, height, width), np.float32)
    cube[:, height // 2, :] = radiance[:, None]
    preview = np.zeros((height, width, 3), np.float32)
    preview[height // 2, :, :] = rgb
    lo, hi = feature_band_nm(scene)
    return write_spectral_exr(
        path,
        cube,
        wl,
        rgb=preview,
        attributes={
            "emissiveUnits": "W.m^-2.sr^-1",  # S0 is spectral radiance here, not irradiance
            "specsourceScene": f"{scene} slit, feature {lo:g}-{hi:g} nm",
        },
    )


def upsampling_methods(methods: Sequence[str]) -> tuple[str, ...]:
    """The emission upsampling methods named (``["all"]``: every one), checked.

    The slits emit, so the preview is upsampled as emission: a reflectance-only method
    (``otsu2018``) is refused, and ``all`` leaves it out.

    Raises
    ------
    OptionError
        An unknown or reflectance-only method, or none.
    """
    from specsource.spectra.upsampling import UPSAMPLE_METHODS

    emission = tuple(k for k, m in UPSAMPLE_METHODS.items() if "emission" in m.modes)
    names = [m.strip().lower() for m in methods if m.strip()]
    if names == ["all"]:
        return emission
    bad = [m for m in names if m not in emission]
    if bad or not names:
        raise OptionError(
            "--method",
            f"expected 'all' or emission methods ({', '.join(emission)}), got {bad or 'none'}",
        )
    return tuple(dict.fromkeys(names))


def spectral_slit_sources(
    output_dir: str | os.PathLike[str],
    *,
    rays_per_pixel: int = 2000,
    methods: Sequence[str] = ("jakob2019",),
    scenes: Sequence[str] = SPECTRAL_SCENES,
    seed: int = 1,
    control: bool = True,
) -> dict[str, dict[str, Path]]:
    """Write the spectral slit scenes and convert each with its spectra and with its preview.

    Parameters
    ----------
    output_dir
        Directory for ``<scene>.exr`` and ``<scene>-<method>.npy``, ``<scene>-measured.npy``.
    rays_per_pixel
        Mean rays per lit pixel (continuous spectral mode).
    methods
        Upsampling methods of the preview (``ignore_spectra``); ``["all"]`` for every one.
    scenes
        Some of :data:`SPECTRAL_SCENES`.
    seed
        Conversion seed (the same for every source).
    control
        Also ``<scene>-measured-seed<seed + 1>``: the measured spectra converted with the
        next seed, whose difference from ``<scene>-measured`` is sampling noise alone (the
        noise floor of the figures).

    Returns
    -------
    dict
        Scene → {label → ray file}: the upsampled sources, the control, and
        ``<scene>-measured`` last (the study's reference).
    """
    from specsource.preview.studies import SLIT_SCENE_WIDTH_MM
    from specsource.source import convert

    names = upsampling_methods(methods)
    for scene in scenes:
        if scene not in SPECTRAL_SCENES:
            raise OptionError("scene", f"expected {', '.join(SPECTRAL_SCENES)}, got {scene!r}")
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    common: dict[str, Any] = {
        "scene_width": SLIT_SCENE_WIDTH_MM,
        "rays_per_pixel": rays_per_pixel,
        "seed": seed,
        "mode": "spectral",
        "continuous": True,
    }
    made: dict[str, dict[str, Path]] = {}
    for scene in scenes:
        exr = write_spectral_slit(out / f"{scene}.exr", scene)
        made[scene] = {}
        for method in names:
            path = out / f"{scene}-{method}.npy"
            convert(exr, path, ignore_spectra=True, method=method, **common)
            made[scene][f"{scene}-{method}"] = path
        if control:
            label = f"{scene}-measured-seed{seed + 1}"
            path = out / f"{label}.npy"
            convert(exr, path, **{**common, "seed": seed + 1})
            made[scene][label] = path
        path = out / f"{scene}-measured.npy"
        convert(exr, path, **common)
        made[scene][f"{scene}-measured"] = path
    return made


def _feature_flux(path: Path, band_nm: tuple[float, float]) -> float:
    """Fraction of a ray file's flux with wavelengths in ``band_nm`` (ends included)."""
    from specsource.formats import iter_rays

    inside = total = 0.0
    for b in iter_rays(path):
        flux = np.asarray(b.flux, np.float64)
        lam = np.asarray(b.wavelength_nm, np.float64)
        total += float(flux.sum())
        inside += float(flux[(lam >= band_nm[0]) & (lam <= band_nm[1])].sum())
    return inside / total if total > 0 else 0.0


def spectral_slit_study(
    output_dir: str | os.PathLike[str],
    *,
    rays_per_pixel: int = 2000,
    methods: Sequence[str] = ("jakob2019",),
    systems: Sequence[str] = ("prism",),
    focus_wavelength_nm: float = 550.0,
    filter_spec: Any = None,
    scenes: Sequence[str] = SPECTRAL_SCENES,
    seed: int = 1,
    control: bool = True,
    exposure_ev: float | None = None,
) -> dict[str, Any]:
    """The spectral slit scenes, measured against their previews upsampled, through the study.

    Parameters
    ----------
    output_dir
        Where the scenes, sources and pictures go.
    rays_per_pixel, methods, scenes, seed, control
        As :func:`spectral_slit_sources`.
    systems, focus_wavelength_nm, filter_spec, exposure_ev
        As :func:`~specsource.preview.studies.dispersion_study`.

    Returns
    -------
    dict
        ``scenes``: per scene, its spectra's parameters, the feature band, the dispersion
        study's report (reference: the measured source) and ``summary``: per source, the
        fraction of its flux in the feature band, the filter's ΔE2000 (mean, 95th
        percentile; and the unfiltered pictures' mean) and each system's misplaced flux;
        ``misplaced_flux_definition``.

    Raises
    ------
    OptionError, MissingDependencyError
        Bad options, or a real system without optiland: checked before anything is written.
    """
    from specsource.preview.studies import check_study_systems, dispersion_study, parse_filter

    check_study_systems(systems)
    spec = parse_filter(filter_spec) if isinstance(filter_spec, str) else filter_spec
    upsampling_methods(methods)
    made = spectral_slit_sources(
        output_dir,
        rays_per_pixel=rays_per_pixel,
        methods=methods,
        scenes=scenes,
        seed=seed,
        control=control,
    )
    report: dict[str, Any] = {
        "seed": seed,
        "rays_per_pixel": rays_per_pixel,
        "methods": list(upsampling_methods(methods)),
        "misplaced_flux_definition": _MISPLACED,
        "scenes": {},
    }
    for scene, sources in made.items():
        band = feature_band_nm(scene)
        study = dispersion_study(
            list(sources.values()),
            output_dir,
            labels=list(sources),
            systems=systems,
            focus_wavelength_nm=focus_wavelength_nm,
            filter_spec=spec,
            exposure_ev=exposure_ev,
        )
        summary = {}
        for label, path in sources.items():
            entry: dict[str, Any] = {"flux_in_feature_band": _feature_flux(path, band)}
            if "filter" in study:
                de = study["filter"]["sources"][label]
                entry["delta_E2000_mean"] = de["delta_E2000_mean"]
                entry["delta_E2000_p95"] = de["delta_E2000_p95"]
                entry["unfiltered_delta_E2000_mean"] = de["unfiltered_delta_E2000_mean"]
            entry["misplaced_flux"] = {
                s: study["sources"][label][s]["misplaced_flux"] for s in systems
            }
            summary[label] = entry
        report["scenes"][scene] = {
            "exr": str(Path(output_dir) / f"{scene}.exr"),
            "spectrum": _describe(scene),
            "feature_band_nm": list(band),
            "reference": f"{scene}-measured",
            "summary": summary,
            "study": study,
        }
    return report


def _describe(scene: str) -> dict[str, Any]:
    base = {"continuum": "D65", "luminance_cd_m2": SLIT_LUMINANCE_CD_M2}
    if scene == "line":
        return {
            **base,
            "line_nm": LINE_NM,
            "line_fwhm_nm": LINE_FWHM_NM,
            "line_fraction_of_radiance": LINE_FRACTION,
        }
    return {
        **base,
        "notch_nm": NOTCH_NM,
        "notch_fwhm_nm": NOTCH_FWHM_NM,
        "notch_floor": NOTCH_FLOOR,
        "notch_edge_nm": NOTCH_EDGE_NM,
    }


def format_spectral_study(report: dict[str, Any]) -> str:
    """A short text summary of :func:`spectral_slit_study`'s report."""
    lines = []
    for scene, entry in report["scenes"].items():
        lo, hi = entry["feature_band_nm"]
        lines.append(f"{scene} slit ({entry['exr']}), reference {entry['reference']}:")
        for label, s in entry["summary"].items():
            parts = [f"{100 * s['flux_in_feature_band']:.1f}% of the flux in {lo:g}-{hi:g} nm"]
            if "delta_E2000_mean" in s:
                parts.append(
                    f"filter ΔE2000 mean {s['delta_E2000_mean']:.2f}, 95% {s['delta_E2000_p95']:.2f} "
                    f"(unfiltered {s['unfiltered_delta_E2000_mean']:.2f})"
                )
            for system, value in s["misplaced_flux"].items():
                if value is not None:
                    parts.append(f"{system} misplaced flux {100 * value:.1f}%")
            lines.append(f"  {label}: " + "; ".join(parts))
    return "\n".join(lines)
