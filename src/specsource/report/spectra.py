"""The spectra that chosen pixels of an image become, and the image as a spectral OpenEXR.

Two uses (issue 4, item 5; the ``specsource spectra`` command):

- :func:`pixel_spectra` — the spectra of chosen pixels, one per pixel and method;
- :func:`write_spectra` — the same, and a PNG plot of them (one curve per pixel and method)
  or the whole image as a spectral OpenEXR in the Fichet et al. 2021 layout.

The image goes through the same colour management as the spectral mode of ``convert``
(:attr:`specsource.job.Job.linear`: decode, then linearise with the working space, the
white luminance, the exposure...), then :func:`~specsource.spectra.upsample_coefficients`
with the interpretation and the illuminant, so the spectra are those the rays would be drawn
from: spectral radiance in W·m⁻²·sr⁻¹·nm⁻¹ (:data:`UNITS`), RGB (1, 1, 1) having the white
luminance (``white_luminance``, else the file's, else 100 cd/m²).  Every option is checked
before the image is read (a pixel's place in it before anything is written), and the files
appear atomically.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from specsource.errors import OptionError
from specsource.report._options import given_options, group_options
from specsource.spectra._colorimetry import K_M_LM_PER_W

if TYPE_CHECKING:
    from specsource.config import ConvertConfig
    from specsource.imaging.image import Image

__all__ = [
    "MAX_WAVELENGTHS",
    "SPECTRA_OPTIONS",
    "UNITS",
    "Pixel",
    "parse_pixel",
    "pixel_spectra",
    "wavelength_grid",
    "write_spectra",
]

#: Units of every spectrum :func:`pixel_spectra` gives, plots or writes.
UNITS = "W·m⁻²·sr⁻¹·nm⁻¹"

#: The most wavelengths a grid may have (:func:`wavelength_grid`).
MAX_WAVELENGTHS = 5000

#: The options :func:`pixel_spectra` and :func:`write_spectra` take by name: those of
#: ``convert``'s decode, linearise and upsample stages, and its wavelength range.
SPECTRA_OPTIONS = (
    *group_options("upsampling", exclude=("method",)),
    "wavelength-range",
    *group_options("colour"),
    "layer",
)

#: A pixel: ``(x, y)`` (column from the left, row from the top, 0-based) or ``"X,Y"``.
Pixel = tuple[int, int] | str


def parse_pixel(text: str) -> tuple[int, int]:
    """``"X,Y"`` → ``(x, y)``: column from the left, row from the top, 0-based.

    Parameters
    ----------
    text
        Two comma-separated whole numbers.

    Returns
    -------
    tuple of int
        ``(x, y)``.

    Raises
    ------
    OptionError
        Unless the text is two comma-separated whole numbers.

    Examples
    --------
    >>> parse_pixel("3, 2")
    (3, 2)
    """
    parts = [p.strip() for p in str(text).split(",")]
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = (int(p) for p in parts)
    except ValueError:
        raise OptionError(
            "--pixel", f"expected X,Y (column, row: whole numbers from 0), got {text!r}"
        ) from None
    return x, y


def wavelength_grid(range_nm: tuple[float, float], step_nm: float) -> NDArray[np.float64]:
    """Wavelengths ``MIN, MIN + STEP, ...`` up to ``MAX`` (included when on the grid).

    Parameters
    ----------
    range_nm
        ``(MIN, MAX)`` nm, already checked (360 ≤ MIN < MAX ≤ 830).
    step_nm
        Spacing, nm.

    Returns
    -------
    ndarray of float64
        The wavelengths (nm), rounded to 1e-9 nm.

    Raises
    ------
    OptionError
        For a step that is not positive, larger than the range, or so small that the grid
        would exceed :data:`MAX_WAVELENGTHS` wavelengths.

    Examples
    --------
    >>> wavelength_grid((400.0, 700.0), 100.0).tolist()
    [400.0, 500.0, 600.0, 700.0]
    """
    lo, hi = range_nm
    span = hi - lo
    if isinstance(step_nm, bool) or not (math.isfinite(step_nm) and 0 < step_nm <= span):
        raise OptionError(
            "--step",
            f"expected a positive step of at most {span:g} nm (the range), got {step_nm!r}",
        )
    n = math.floor(span / step_nm + 1e-9) + 1
    if n > MAX_WAVELENGTHS:
        raise OptionError(
            "--step",
            f"{step_nm:g} nm gives {n} wavelengths over {lo:g}-{hi:g} nm; expected at most "
            f"{MAX_WAVELENGTHS}",
        )
    grid: NDArray[np.float64] = np.round(lo + step_nm * np.arange(n, dtype=np.float64), 9)
    return grid


def pixel_spectra(
    image: str | Path | Image,
    pixels: Sequence[Pixel],
    *,
    methods: str | Sequence[str] | None = None,
    step_nm: float | None = None,
    frame: int = 0,
    time_s: float | None = None,
    **options: Any,
) -> dict[str, Any]:
    """The spectra chosen pixels of an image become, per upsampling method.

    Parameters
    ----------
    image
        Image file (or a decoded :class:`~specsource.imaging.image.Image`).
    pixels
        ``(x, y)`` pairs or ``"X,Y"`` strings: column from the left, row from the top,
        0-based.
    methods
        Upsampling methods (keys of :data:`specsource.spectra.UPSAMPLE_METHODS`; default
        ``"jakob2019"``); repeated names count once.
    step_nm
        Wavelength spacing, nm (default 5), over the ``wavelength_range`` (default 380-780).
    frame, time_s
        Which frame, or the frame shown ``time_s`` seconds into a video.
    **options
        By name as for :func:`specsource.plan` (:data:`SPECTRA_OPTIONS`): ``refine``
        (applies to the methods that take it), ``interpretation``, ``illuminant`` (default
        D65 for reflectance), ``wavelength_range``, ``colourspace``, ``working_space``,
        ``nan``, ``gamut``, ``white_luminance``, ``exposure``, ``layer``.  ``None`` means
        the default.

    Returns
    -------
    dict
        ``image``, ``width``, ``height``, ``frame``, ``colourspace`` and ``rule`` (detected),
        ``working_space``, ``white_luminance_cd_m2``, ``exposure_ev``, ``interpretation``,
        ``illuminant``, ``methods``, ``refine``, ``units`` (:data:`UNITS`),
        ``wavelengths_nm``, ``pixels`` (per pixel ``x``, ``y``, ``rgb`` — the linear
        working-space RGB that was upsampled — and ``spectra``: method → values on
        ``wavelengths_nm``), ``upsampling`` (method → the report of the pixels'
        upsampling; empty without pixels), ``plot`` and ``exr`` (None) and ``warnings``.

    Raises
    ------
    OptionError
        For a bad option, before the image is read; for a pixel outside the image.
    SpecsourceError
        For an unreadable image.

    Examples
    --------
    >>> s = pixel_spectra("colorchecker.png", [(10, 20)], methods=["jakob2019", "smits1999"])  # doctest: +SKIP
    >>> s["wavelengths_nm"][:2], s["pixels"][0]["spectra"]["smits1999"][:2]  # doctest: +SKIP
    """
    request = _check(pixels, None, None, methods, step_nm, options, need_file=False)
    return _spectra(image, request, frame=frame, time_s=time_s)


def write_spectra(
    image: str | Path | Image,
    pixels: Sequence[Pixel] = (),
    *,
    plot: str | Path | None = None,
    exr: str | Path | None = None,
    methods: str | Sequence[str] | None = None,
    step_nm: float | None = None,
    frame: int = 0,
    time_s: float | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Plot the spectra chosen pixels become, or write the image as a spectral OpenEXR.

    What ``specsource spectra`` does: :func:`pixel_spectra`, then one file, written
    atomically (nothing is left behind on failure).

    Parameters
    ----------
    image, pixels, methods, step_nm, frame, time_s, **options
        As :func:`pixel_spectra`.
    plot
        A PNG plot of the pixels' spectra, one curve per pixel and method
        (:func:`~specsource.spectra.plot_pixel_spectra`); needs one pixel or more.
    exr
        Or the whole image as a spectral OpenEXR (one method;
        :func:`~specsource.spectra.write_spectral_exr`): ``S0.<λ>nm`` channels on the
        wavelength grid plus R, G, B (the linear working-space RGB).

    Returns
    -------
    dict
        As :func:`pixel_spectra`, with ``plot`` (its path) or ``exr`` (``path``,
        ``width``, ``height``, ``channels``, ``spectral_channels``, ``bytes``).

    Raises
    ------
    OptionError
        For a bad option (neither or both of ``plot`` and ``exr``, a plot name without
        ``.png``, a missing directory, no pixels for the plot, several methods for the
        EXR...): before the image is read, or (a pixel outside it) before anything is
        written.
    SpecsourceError
        For an unreadable image or a failed write.

    Examples
    --------
    >>> write_spectra("photo.exr", exr="photo-spectral.exr", step_nm=10)  # doctest: +SKIP
    >>> write_spectra("photo.png", ["3,4", (10, 2)], plot="spectra.png", methods=["jakob2019", "mallett2019"])  # doctest: +SKIP
    """
    plot_path = None if plot is None else Path(plot)
    exr_path = None if exr is None else Path(exr)
    request = _check(pixels, plot_path, exr_path, methods, step_nm, options, need_file=True)
    return _spectra(image, request, frame=frame, time_s=time_s)


@dataclass(frozen=True, eq=False)
class _Request:
    """The checked options: what to compute and where to write it."""

    names: list[str]
    config: ConvertConfig
    picked: list[tuple[int, int]]
    wavelengths_nm: NDArray[np.float64]
    colourspace: str
    refining: list[str]
    plot: Path | None
    exr: Path | None


def _check(
    pixels: Sequence[Pixel],
    plot: Path | None,
    exr: Path | None,
    methods: str | Sequence[str] | None,
    step_nm: float | None,
    options: dict[str, Any],
    *,
    need_file: bool,
) -> _Request:
    """Every option, before any work (in the order the command has always checked them)."""
    from specsource.colourspace.spaces import resolve_colourspace
    from specsource.colourspace.spaces import working_space as working_space_named
    from specsource.config import build_config
    from specsource.spectra import UPSAMPLE_METHODS, upsample_coefficients

    given = given_options(options, SPECTRA_OPTIONS, "spectra")
    names: list[str] = []
    for name in [methods] if isinstance(methods, str) else (methods or ["jakob2019"]):
        key = str(name).lower()
        if key not in UPSAMPLE_METHODS:
            upsample_coefficients(np.zeros((1, 3)), name)  # the dispatcher's message
        if key not in names:
            names.append(key)
    cfg = build_config({"method": names[0], **given})  # convert's checks and messages
    up = cfg.upsampling
    if need_file and (plot is None) == (exr is None):
        raise OptionError(
            "--output",
            "give -o PLOT.png (with --pixel) or --exr OUT.exr"
            + (", not both" if plot is not None else ""),
        )
    if plot is not None and plot.suffix.lower() != ".png":
        raise OptionError(
            "--output", f"{plot}: the plot is a PNG; expected a .png name (--exr writes an EXR)"
        )
    for option, path in (("--output", plot), ("--exr", exr)):
        if path is not None and not path.parent.is_dir():
            raise OptionError(option, f"{path}: directory {path.parent} does not exist")
    picked = [parse_pixel(p) if isinstance(p, str) else (int(p[0]), int(p[1])) for p in pixels]
    if plot is not None and not picked:
        raise OptionError("--pixel", "no pixels given; expected at least one X,Y for the plot")
    if exr is not None and len(names) > 1:
        raise OptionError(
            "--method", f"--exr takes one method, got {len(names)} ({', '.join(names)})"
        )
    wl = wavelength_grid(cfg.wavelengths.range_nm, 5.0 if step_nm is None else float(step_nm))
    refining = [n for n in names if "refine" in UPSAMPLE_METHODS[n].options]
    if up.refine and not refining:
        raise OptionError("--refine", f"applies to jakob2019 only, not {', '.join(names)}")

    working = working_space_named(cfg.colour.working_space).name
    try:
        space = resolve_colourspace(working)
    except OptionError:
        raise OptionError(
            "--working-space",
            f"{working!r} has no spectral model; use sRGB, Rec.2020, ACEScg or Display P3",
        ) from None
    for n in names:
        spec = UPSAMPLE_METHODS[n]
        if up.interpretation not in spec.modes:
            raise OptionError(
                "--method",
                f"{n} takes --interpretation {' or '.join(spec.modes)} only, not "
                f"{up.interpretation}",
            )
        if space not in spec.colourspaces:
            raise OptionError(
                "--working-space",
                f"{n} is defined for {', '.join(spec.colourspaces)} only, not {space}",
            )
    return _Request(
        names=names,
        config=cfg,
        picked=picked,
        wavelengths_nm=wl,
        colourspace=space,
        refining=refining,
        plot=plot,
        exr=exr,
    )


def _spectra(
    image: str | Path | Image, request: _Request, *, frame: int, time_s: float | None
) -> dict[str, Any]:
    """The image as convert's spectral mode sees it, the pixels' spectra, the file, the report."""
    from specsource.job import Job
    from specsource.spectra import upsample_coefficients

    names, picked, space = request.names, request.picked, request.colourspace
    wl = request.wavelengths_nm
    up = request.config.upsampling
    job = Job(image, request.config, frame=frame, time_s=time_s)
    if job.measured and request.exr is None:
        return _measured_spectra(job, image, request)
    img, lin = job.image, job.linear
    if lin is None:  # a spectral image: --exr re-writes the RGB the methods see
        from specsource.imaging.image import spectral_only_error

        if img.channels < 3:
            raise spectral_only_error(img)
        job = Job(
            img, replace(request.config, image=replace(request.config.image, ignore_spectra=True))
        )
        img, lin = job.image, job.linear
        assert lin is not None
    label = str(img.path) if image is img else str(image)
    rgb = np.where(np.asarray(lin.mask)[..., None], np.asarray(lin.rgb, np.float64), 0.0)
    notes = list(lin.warnings)
    ill = None
    if up.interpretation == "reflectance":
        over = int(np.count_nonzero((rgb > 1.0).any(axis=-1)))
        if over:
            notes.append(f"{over} pixels above 1 were clipped for --interpretation reflectance")
        rgb = np.minimum(rgb, 1.0)
        ill = up.illuminant or "D65"
    h, w = rgb.shape[:2]
    for x, y in picked:
        if not (0 <= x < w and 0 <= y < h):
            raise OptionError(
                "--pixel",
                f"{x},{y} is outside the {w}×{h} image of {label} (x 0..{w - 1}, y 0..{h - 1})",
            )
    per_method: dict[str, dict[str, Any]] = {
        n: {
            "illuminant": ill,
            "white_luminance_cd_m2": lin.white_luminance_cd_m2,
            **({"refine": up.refine} if up.refine and n in request.refining else {}),
        }
        for n in names
    }

    # the pixels' spectra (these also check every method against the options)
    pixel_rgb = np.array([rgb[y, x] for x, y in picked]).reshape(-1, 3)
    values: dict[str, NDArray[np.float64]] = {}
    reports: dict[str, Any] = {}
    for n in names:
        model = upsample_coefficients(
            pixel_rgb if picked else np.zeros((1, 3)),
            n,
            colourspace=space,
            mode=up.interpretation,
            **per_method[n],
        )
        if picked:
            values[n] = model.evaluate(wl)
            reports[n] = model.report.as_dict()

    exr_info = None
    if request.plot is not None:
        from specsource.spectra import plot_pixel_spectra

        plot_pixel_spectra(
            rgb,
            picked,
            request.plot,
            methods=names,
            colourspace=space,
            mode=up.interpretation,
            wavelengths_nm=wl,
            method_options=per_method,
            ylabel="spectral radiance, W/(m²·sr·nm)",  # the plot's font has no ⁻¹
            title=f"{', '.join(names)} - {up.interpretation}"
            + ("" if ill is None else f" under {ill}")
            + f", {space}",
        )
    elif request.exr is not None:
        from specsource.spectra import write_spectral_exr
        from specsource.spectra.exr import channel_name

        exr = request.exr
        write_spectral_exr(
            rgb,
            exr,
            method=names[0],
            colourspace=space,
            mode=up.interpretation,
            wavelengths_nm=wl,
            **per_method[names[0]],
        )
        exr_info = {
            "path": str(exr),
            "width": w,
            "height": h,
            "channels": [channel_name(float(v), "S0") for v in wl] + ["R", "G", "B"],
            "spectral_channels": len(wl),
            "bytes": exr.stat().st_size,
        }

    return {
        "image": label,
        "width": w,
        "height": h,
        "frame": img.frame,
        "colourspace": lin.detection.name,
        "rule": lin.detection.rule,
        "working_space": space,
        "white_luminance_cd_m2": lin.white_luminance_cd_m2,
        "exposure_ev": lin.exposure_ev,
        "interpretation": up.interpretation,
        "illuminant": ill,
        "methods": names,
        "refine": up.refine,
        "units": UNITS,
        "wavelengths_nm": wl.tolist(),
        "pixels": [
            {
                "x": x,
                "y": y,
                "rgb": pixel_rgb[i].tolist(),
                "spectra": {n: values[n][i].tolist() for n in names},
            }
            for i, (x, y) in enumerate(picked)
        ],
        "upsampling": reports,
        "plot": None if request.plot is None else str(request.plot),
        "exr": exr_info,
        "warnings": notes,
    }


def _measured_spectra(job: Any, image: str | Path | Image, request: _Request) -> dict[str, Any]:
    """A spectral image: each pixel's measured spectrum beside what every method makes of
    its RGB (the working-space RGB of the measured spectrum's XYZ, gamut clipped)."""
    from specsource.spectra import upsample_coefficients
    from specsource.spectra._colorimetry import colorimetry
    from specsource.spectra.measured import MeasuredSpectra, _Store

    img, cfg = job.image, request.config
    cube = img.spectral
    names, picked, space, wl = (
        request.names,
        request.picked,
        request.colourspace,
        request.wavelengths_nm,
    )
    label = str(image) if isinstance(image, (str, Path)) else str(img.path)
    h, w = cube.height, cube.width
    for x, y in picked:
        if not (0 <= x < w and 0 <= y < h):
            raise OptionError(
                "--pixel",
                f"{x},{y} is outside the {w}×{h} image of {label} (x 0..{w - 1}, y 0..{h - 1})",
            )
    reflectance = cube.quantity == "reflectance"
    ill = (cfg.upsampling.illuminant or "D65") if reflectance else None
    mode = "reflectance" if reflectance else "emission"
    raw = np.array([cube.read_rows(y, y + 1)[0, x] for x, y in picked], np.float32).reshape(
        -1, cube.n_wavelengths
    )
    notes = list(cube.notes)
    bad = ~np.isfinite(raw) | (raw < 0)
    if bad.any():
        notes.append(
            f"{int(bad.any(axis=1).sum())} pixels hold NaN/Inf or negative values; set to 0 here"
        )
        raw = np.where(bad, np.float32(0.0), raw)
    gain = 1.0 if reflectance else 2.0**cfg.colour.exposure
    store = _Store(len(raw), cube.n_wavelengths, 1 << 30)
    store.append(raw)
    store.close_writing()
    model = MeasuredSpectra(
        wavelengths_nm=cube.wavelengths_nm, pixel_shape=(1, len(raw)), store=store,
        radiance_scale=gain, illuminant=ill, colourspace=space,
    )  # fmt: skip
    cm = colorimetry(space)
    xyz = model.xyz(index=np.arange(len(raw))) if len(raw) else np.zeros((0, 3))
    rgb = xyz @ np.linalg.inv(np.asarray(cm.rgb_to_xyz, np.float64)).T
    out_of_gamut = int(np.count_nonzero((rgb < 0).any(axis=1)))
    if out_of_gamut:
        notes.append(
            f"{out_of_gamut} pixels' measured colour lies outside {space}: negative RGB clipped to 0 "
            "before upsampling (what an RGB file of the scene holds)"
        )
    rgb = np.maximum(rgb, 0.0)
    if reflectance:
        rgb = np.minimum(rgb, 1.0)
    measured = (
        MeasuredSpectra(
            wavelengths_nm=cube.wavelengths_nm, pixel_shape=(1, len(raw)), store=store,
            radiance_scale=gain, illuminant=None, colourspace=space,
        ).evaluate(wl, index=np.arange(len(raw))).astype(np.float64)
        if len(raw) else np.zeros((0, wl.size))
    )  # fmt: skip
    # emission: RGB 1.0 = 683 cd/m² makes the methods' radiance scale 1, so their XYZ is the file's
    opts: dict[str, Any] = {} if reflectance else {"white_luminance_cd_m2": K_M_LM_PER_W}
    values: dict[str, NDArray[np.float64]] = {}
    reports: dict[str, Any] = {}
    for n in names:
        m = upsample_coefficients(
            rgb if len(rgb) else np.zeros((1, 3)), n, colourspace=space, mode=mode, **opts
        )
        if picked:
            values[n] = np.asarray(m.evaluate(wl), np.float64)
            reports[n] = m.report.as_dict()
    if request.plot is not None:
        from specsource.spectra import plot_pixel_spectra

        reference: dict[str, tuple[Any, ...]] = {
            f"measured {x},{y}": (wl, measured[i]) for i, (x, y) in enumerate(picked)
        }
        plot_pixel_spectra(
            rgb.reshape(1, -1, 3),
            [(i, 0) for i in range(len(picked))],
            request.plot,
            methods=names,
            colourspace=space,
            mode=mode,
            wavelengths_nm=wl,
            method_options={n: dict(opts) for n in names},
            reference=reference,
            ylabel="reflectance" if reflectance else "spectral radiance, W/(m²·sr·nm)",
            title=f"measured vs {', '.join(names)} of its RGB ({space})",
        )
    return {
        "image": label,
        "width": w,
        "height": h,
        "frame": img.frame,
        "colourspace": None,
        "rule": "measured spectra",
        "working_space": space,
        "white_luminance_cd_m2": None if reflectance else K_M_LM_PER_W,
        "exposure_ev": cfg.colour.exposure,
        "interpretation": mode,
        "illuminant": ill,
        "methods": names,
        "refine": cfg.upsampling.refine,
        "units": UNITS,
        "wavelengths_nm": wl.tolist(),
        "measured": {"quantity": cube.quantity, "grid": cube.describe(), "units": cube.units},
        "pixels": [
            {
                "x": x,
                "y": y,
                "rgb": rgb[i].tolist(),
                "xyz": xyz[i].tolist(),
                "measured": measured[i].tolist(),
                "spectra": {n: values[n][i].tolist() for n in names},
            }
            for i, (x, y) in enumerate(picked)
        ],
        "upsampling": reports,
        "plot": None if request.plot is None else str(request.plot),
        "exr": None,
        "warnings": notes,
    }
