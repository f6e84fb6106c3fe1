"""``specsource spectra IMAGE``: the spectra that chosen pixels become, or the whole image.

Two uses (issue 4, item 5):

- ``specsource spectra IMAGE --pixel X,Y [--pixel ...] -o plot.png`` plots the
  recovered spectra, one curve per pixel and method (``--method`` repeatable);
- ``specsource spectra IMAGE --exr OUT.exr`` writes the whole image as a
  spectral OpenEXR in the Fichet et al. 2021 layout.

The image goes through the same colour management and upsampling as the
spectral mode of ``convert`` (:func:`~specsource.colourspace.linearise`, then
:func:`~specsource.spectra.upsample_coefficients` with the working space, the
interpretation, the illuminant and the white luminance), so the spectra are
those the rays would be drawn from: spectral radiance in W·m⁻²·sr⁻¹·nm⁻¹, RGB
(1, 1, 1) having the white luminance (``--white-luminance``, else the file's,
else 100 cd/m²).  Every option is checked before the image is read (a pixel's
place in it before anything is written), and the files appear atomically.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from specsource.cli._options import (
    SPECTRUM_PANEL,
    ColourspaceOption,
    ExposureOption,
    GamutOption,
    IlluminantOption,
    InterpretationOption,
    LayerOption,
    NanOption,
    RefineOption,
    TimeOption,
    WavelengthRangeOption,
    WhiteLuminanceOption,
    WorkingSpaceOption,
)

__all__ = ["UNITS", "parse_pixel", "run_spectra", "spectra_command", "wavelength_grid"]

_SPECTRUM = SPECTRUM_PANEL

#: Units of every spectrum this command prints, plots or writes.
UNITS = "W·m⁻²·sr⁻¹·nm⁻¹"

_MAX_WAVELENGTHS = 5000


def parse_pixel(text: str) -> tuple[int, int]:
    """``"X,Y"`` → ``(x, y)``: column from the left, row from the top, 0-based.

    Raises
    ------
    OptionError
        Unless the text is two comma-separated whole numbers.
    """
    from specsource.errors import OptionError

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


def wavelength_grid(range_nm: tuple[float, float], step_nm: float) -> Any:
    """Wavelengths ``MIN, MIN + STEP, ...`` up to ``MAX`` (included when on the grid).

    Parameters
    ----------
    range_nm
        ``(MIN, MAX)`` nm, already checked (360 ≤ MIN < MAX ≤ 830).
    step_nm
        Spacing, nm.

    Returns
    -------
    ndarray
        float64 wavelengths (nm).

    Raises
    ------
    OptionError
        For a step that is not positive, larger than the range, or so small
        that the grid would exceed 5000 wavelengths.
    """
    import math

    import numpy as np

    from specsource.errors import OptionError

    lo, hi = range_nm
    span = hi - lo
    if isinstance(step_nm, bool) or not (math.isfinite(step_nm) and 0 < step_nm <= span):
        raise OptionError(
            "--step",
            f"expected a positive step of at most {span:g} nm (the range), got {step_nm!r}",
        )
    n = math.floor(span / step_nm + 1e-9) + 1
    if n > _MAX_WAVELENGTHS:
        raise OptionError(
            "--step",
            f"{step_nm:g} nm gives {n} wavelengths over {lo:g}-{hi:g} nm; expected at most "
            f"{_MAX_WAVELENGTHS}",
        )
    return np.round(lo + step_nm * np.arange(n), 9)


def spectra_command(
    image: Annotated[Path, typer.Argument(help="Image file (PNG, JPEG, TIFF, HDR, EXR...).")],
    pixel: Annotated[
        list[str] | None,
        typer.Option(
            "--pixel",
            "-p",
            metavar="X,Y",
            help="A pixel to plot: column,row from the top left, 0-based (repeatable).",
        ),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="PNG plot of the pixels' spectra to write."),
    ] = None,
    exr: Annotated[
        Path | None,
        typer.Option("--exr", help="Instead of -o: the whole image as a spectral OpenEXR."),
    ] = None,
    method: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            "-m",
            metavar="NAME",
            help="Upsampling: jakob2019 (default), mallett2019, otsu2018, smits1999; "
            "repeat to compare (the plot only).",
            rich_help_panel=_SPECTRUM,
        ),
    ] = None,
    refine: RefineOption = None,
    interpretation: InterpretationOption = None,
    illuminant: IlluminantOption = None,
    wavelength_range: WavelengthRangeOption = None,
    step: Annotated[
        float | None,
        typer.Option(
            metavar="NM", help="Wavelength spacing, nm (default 5).", rich_help_panel=_SPECTRUM
        ),
    ] = None,
    colourspace: ColourspaceOption = None,
    working_space: WorkingSpaceOption = None,
    nan: NanOption = None,
    gamut: GamutOption = None,
    white_luminance: WhiteLuminanceOption = None,
    exposure: ExposureOption = None,
    layer: LayerOption = None,
    frame: Annotated[int, typer.Option(help="Frame of a video or animation (0-based).")] = 0,
    time_s: TimeOption = None,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object: the pixels' spectra, the files.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors.")] = False,
) -> None:
    """Plot the spectra chosen pixels become, or write the image as a spectral EXR."""
    run_spectra(
        image,
        pixels=pixel or [],
        output=output,
        exr=exr,
        methods=method or [],
        refine=refine,
        interpretation=interpretation,
        illuminant=illuminant,
        wavelength_range=wavelength_range,
        step_nm=step,
        colourspace=colourspace,
        working_space=working_space,
        nan=nan,
        gamut=gamut,
        white_luminance=white_luminance,
        exposure=exposure,
        layer=layer,
        frame=frame,
        time_s=time_s,
        json_output=json_output,
        quiet=quiet,
    )


def run_spectra(
    image: Path,
    *,
    pixels: list[str],
    output: Path | None = None,
    exr: Path | None = None,
    methods: list[str] | None = None,
    refine: int | None = None,
    interpretation: str | None = None,
    illuminant: str | None = None,
    wavelength_range: str | None = None,
    step_nm: float | None = None,
    colourspace: str | None = None,
    working_space: str | None = None,
    nan: str | None = None,
    gamut: str | None = None,
    white_luminance: float | None = None,
    exposure: float | None = None,
    layer: str | None = None,
    frame: int = 0,
    time_s: float | None = None,
    json_output: bool = False,
    quiet: bool = False,
) -> dict[str, Any]:
    """Check the options, upsample, write the plot or the EXR, and report.

    Parameters
    ----------
    image
        The image file.
    pixels
        ``"X,Y"`` strings (``--pixel``).
    output, exr
        Exactly one: the PNG plot or the spectral EXR to write.
    methods
        Upsampling methods (default ``["jakob2019"]``; one only with ``exr``).
    refine, interpretation, illuminant, wavelength_range, colourspace, working_space, nan, \
gamut, white_luminance, exposure, layer
        As for ``convert`` (:class:`~specsource.config.SpectralOptions`); ``None``
        means the default.
    step_nm
        Wavelength spacing (default 5 nm).
    frame, time_s
        Which frame of a video or animation.
    json_output, quiet
        Print one JSON object / nothing but errors.

    Returns
    -------
    dict
        The JSON report (see ``docs/spectra.md``).

    Raises
    ------
    OptionError
        For a bad option: before the image is read, or (a pixel outside it) before
        anything is written.
    SpecsourceError
        For an unreadable image or a failed write (nothing is left behind).
    """
    import numpy as np

    from specsource.cli._common import print_json
    from specsource.colourspace import linearise
    from specsource.colourspace.spaces import resolve_colourspace
    from specsource.colourspace.spaces import working_space as working_space_named
    from specsource.config import SpectralOptions
    from specsource.errors import OptionError
    from specsource.imaging.decode import read_image
    from specsource.spectra import UPSAMPLE_METHODS, upsample_coefficients

    # -- the options, before any work ------------------------------------------------------
    names: list[str] = []
    for name in methods or ["jakob2019"]:
        key = str(name).lower()
        if key not in UPSAMPLE_METHODS:
            upsample_coefficients(np.zeros((1, 3)), name)  # the dispatcher's message
        if key not in names:
            names.append(key)
    options: dict[str, Any] = {
        "method": names[0],
        "refine": 0 if refine is None else refine,
        "interpretation": "emission" if interpretation is None else interpretation,
        "illuminant": illuminant,
        "colourspace": colourspace,
        "working_space": "sRGB" if working_space is None else working_space,
        "nan": "error" if nan is None else nan,
        "gamut": "clip" if gamut is None else gamut,
        "white_luminance": white_luminance,
        "exposure": 0.0 if exposure is None else exposure,
        "layer": layer,
    }
    if wavelength_range is not None:
        options["wavelength_range_nm"] = wavelength_range
    sp = SpectralOptions(**options)  # convert's checks and messages
    if (output is None) == (exr is None):
        raise OptionError(
            "--output",
            "give -o PLOT.png (with --pixel) or --exr OUT.exr"
            + (", not both" if output is not None else ""),
        )
    if output is not None and output.suffix.lower() != ".png":
        raise OptionError(
            "--output", f"{output}: the plot is a PNG; expected a .png name (--exr writes an EXR)"
        )
    for option, path in (("--output", output), ("--exr", exr)):
        if path is not None and not path.parent.is_dir():
            raise OptionError(option, f"{path}: directory {path.parent} does not exist")
    picked = [parse_pixel(p) for p in pixels]
    if output is not None and not picked:
        raise OptionError("--pixel", "no pixels given; expected at least one X,Y for the plot")
    if exr is not None and len(names) > 1:
        raise OptionError(
            "--method", f"--exr takes one method, got {len(names)} ({', '.join(names)})"
        )
    wl = wavelength_grid(sp.wavelength_range_nm, 5.0 if step_nm is None else float(step_nm))
    refining = [n for n in names if "refine" in UPSAMPLE_METHODS[n].options]
    if sp.refine and not refining:
        raise OptionError("--refine", f"applies to jakob2019 only, not {', '.join(names)}")

    working = working_space_named(sp.working_space).name
    try:
        space = resolve_colourspace(working)
    except OptionError:
        raise OptionError(
            "--working-space",
            f"{working!r} has no spectral model; use sRGB, Rec.2020, ACEScg or Display P3",
        ) from None
    for n in names:
        spec = UPSAMPLE_METHODS[n]
        if sp.interpretation not in spec.modes:
            raise OptionError(
                "--method",
                f"{n} takes --interpretation {' or '.join(spec.modes)} only, not "
                f"{sp.interpretation}",
            )
        if space not in spec.colourspaces:
            raise OptionError(
                "--working-space",
                f"{n} is defined for {', '.join(spec.colourspaces)} only, not {space}",
            )

    # -- the image, as convert's spectral mode sees it ------------------------------------
    img = read_image(image, frame=frame, time_s=time_s)
    lin = linearise(
        img,
        colourspace=sp.colourspace,
        working_space=sp.working_space,
        nan=sp.nan,
        gamut=sp.gamut,
        white_luminance=sp.white_luminance,
        exposure_ev=sp.exposure,
        layer=sp.layer,
    )
    rgb = np.where(np.asarray(lin.mask)[..., None], np.asarray(lin.rgb, np.float64), 0.0)
    notes = list(lin.warnings)
    ill = None
    if sp.interpretation == "reflectance":
        over = int(np.count_nonzero((rgb > 1.0).any(axis=-1)))
        if over:
            notes.append(f"{over} pixels above 1 were clipped for --interpretation reflectance")
        rgb = np.minimum(rgb, 1.0)
        ill = sp.illuminant or "D65"
    h, w = rgb.shape[:2]
    for x, y in picked:
        if not (0 <= x < w and 0 <= y < h):
            raise OptionError(
                "--pixel",
                f"{x},{y} is outside the {w}×{h} image of {image} (x 0..{w - 1}, y 0..{h - 1})",
            )
    common = {"illuminant": ill, "white_luminance_cd_m2": lin.white_luminance_cd_m2}
    per_method = {
        n: {**common, **({"refine": sp.refine} if sp.refine and n in refining else {})}
        for n in names
    }

    # -- the pixels' spectra (these also check every method against the options) ----------
    pixel_rgb = np.array([rgb[y, x] for x, y in picked]).reshape(-1, 3)
    values: dict[str, Any] = {}
    reports: dict[str, Any] = {}
    for n in names:
        model = upsample_coefficients(
            pixel_rgb if picked else np.zeros((1, 3)),
            n,
            colourspace=space,
            mode=sp.interpretation,
            **per_method[n],
        )
        if picked:
            values[n] = model.evaluate(wl)
            reports[n] = model.report.as_dict()

    # -- the file ----------------------------------------------------------------------------
    exr_info = None
    if output is not None:
        from specsource.spectra import plot_pixel_spectra

        plot_pixel_spectra(
            rgb,
            picked,
            output,
            methods=names,
            colourspace=space,
            mode=sp.interpretation,
            wavelengths_nm=wl,
            method_options=per_method,
            ylabel="spectral radiance, W/(m²·sr·nm)",  # the plot's font has no ⁻¹
            title=f"{', '.join(names)} - {sp.interpretation}"
            + ("" if ill is None else f" under {ill}")
            + f", {space}",
        )
    else:
        from specsource.spectra import write_spectral_exr
        from specsource.spectra.exr import channel_name

        assert exr is not None
        write_spectral_exr(
            rgb,
            exr,
            method=names[0],
            colourspace=space,
            mode=sp.interpretation,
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

    report: dict[str, Any] = {
        "image": str(image),
        "width": w,
        "height": h,
        "frame": img.frame,
        "colourspace": lin.detection.name,
        "rule": lin.detection.rule,
        "working_space": space,
        "white_luminance_cd_m2": lin.white_luminance_cd_m2,
        "exposure_ev": lin.exposure_ev,
        "interpretation": sp.interpretation,
        "illuminant": ill,
        "methods": names,
        "refine": sp.refine,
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
        "plot": None if output is None else str(output),
        "exr": exr_info,
        "warnings": notes,
    }
    if json_output:
        print_json(report)
    elif not quiet:
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        grid = (
            f"{wl[0]:g}-{wl[-1]:g} nm every {wl[1] - wl[0]:g} nm"
            if len(wl) > 1
            else f"{wl[0]:g} nm"
        )
        what = f"{', '.join(names)} ({sp.interpretation}, {space})"
        if output is not None:
            print(f"wrote {output}: {len(picked)} pixel(s), {what}, {grid}")
        else:
            print(
                f"wrote {exr}: {w}×{h} pixels, {len(wl)} spectral channels ({grid}) + RGB, {what}"
            )
    return report
