"""``specsource info IMAGE``: what an image holds, and the linear RGB it becomes.

Prints the file's size, depth, channels and frames, the detected colour space
with the rule that fired, and the range of the linearised working-space RGB with
the policy counts.  ``--json`` prints one object with at least the keys
``format width height channels bit_depth frames colourspace rule transfer
working_space linear_min linear_max linear_mean nan_pixels negative_pixels
clipped_pixels`` (see :func:`image_info`).

Unlike ``convert``, ``info`` reports NaN/Inf rather than refusing the image:
``--nan`` defaults to ``zero`` here (the count is in ``nan_pixels``).

``--upsampling`` adds the key ``upsampling``: for the spectral model the default
``convert`` uses (jakob2019, emission, in the working space), how many pixels it
cannot reach (ΔE00 above 1) and the worst ΔE00 (issue 4, item 4; see
:func:`upsampling_report`).  It is opt-in: about 27 s for a 4K image on 2 cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["INFO_KEYS", "image_info", "info_command", "upsampling_report"]

#: The keys ``info --json`` always prints (issue 3, item 6), in order.
INFO_KEYS = (
    "format",
    "width",
    "height",
    "channels",
    "bit_depth",
    "frames",
    "colourspace",
    "rule",
    "transfer",
    "working_space",
    "linear_min",
    "linear_max",
    "linear_mean",
    "nan_pixels",
    "negative_pixels",
    "clipped_pixels",
)


def image_info(
    path: Path | str,
    *,
    frame: int = 0,
    time_s: float | None = None,
    layer: str | None = None,
    colourspace: str | None = None,
    working_space: str = "sRGB",
    nan: str = "zero",
    gamut: str = "clip",
    white_luminance: float | None = None,
    exposure_ev: float = 0.0,
    upsampling: bool = False,
) -> dict[str, Any]:
    """The facts ``info`` prints, as a JSON-friendly mapping.

    Parameters
    ----------
    path
        Image or video file.
    frame, time_s, layer
        Which frame (or the frame at ``time_s`` seconds) and which OpenEXR layer/part.
    colourspace, working_space, nan, gamut, white_luminance, exposure_ev
        As for :func:`~specsource.colourspace.linearisation.linearise` (``nan``
        defaults to ``"zero"`` here, so that NaNs are counted, not refused).
    upsampling
        Also check every pixel against the default spectral model and add
        ``upsampling`` (see :func:`upsampling_report`; costs seconds per megapixel).

    Returns
    -------
    dict
        :data:`INFO_KEYS` first — ``linear_min``/``linear_max``/``linear_mean`` are
        per-channel (R, G, B) statistics of the emitted working-space RGB — then
        ``path``, ``frame``, ``channel_names``, ``is_float``, ``assumed``,
        ``primaries``, ``white``, ``colourspace_details``, ``white_luminance_cd_m2``,
        ``exposure_ev``, ``alpha``, ``transparent_pixels``, ``emitting_pixels``,
        ``layer``, ``layers``, ``warnings``, and ``video`` (codec, frame rate,
        time, duration, YUV matrix and range) for video files; ``upsampling`` when asked.
    """
    import numpy as np

    from specsource.colourspace.linearisation import linearise
    from specsource.imaging.decode import read_image
    from specsource.imaging.layers import list_layers

    img = read_image(path, frame=frame, time_s=time_s)
    layers = list_layers(img)
    lin = linearise(
        img,
        colourspace=colourspace,
        working_space=working_space,
        nan=nan,
        gamut=gamut,
        white_luminance=white_luminance,
        exposure_ev=exposure_ev,
        layer=layer,
    )
    rgb = lin.rgb.reshape(-1, 3).astype(np.float64)
    det = lin.detection
    out: dict[str, Any] = {
        "format": img.format,
        "width": img.width,
        "height": img.height,
        "channels": img.channels,
        "bit_depth": img.bit_depth,
        "frames": img.frames,
        "colourspace": det.name,
        "rule": det.rule,
        "transfer": det.transfer,
        "working_space": lin.working_space,
        "linear_min": rgb.min(axis=0).tolist(),
        "linear_max": rgb.max(axis=0).tolist(),
        "linear_mean": rgb.mean(axis=0).tolist(),
        "nan_pixels": lin.nan_pixels,
        "negative_pixels": lin.negative_pixels,
        "clipped_pixels": lin.clipped_pixels,
        "path": str(path),
        "frame": img.frame,
        "channel_names": list(img.channel_names),
        "is_float": img.is_float,
        "assumed": det.assumed,
        "primaries": None if det.primaries is None else [list(p) for p in det.primaries],
        "white": None if det.white is None else list(det.white),
        "colourspace_details": det.details,
        "white_luminance_cd_m2": lin.white_luminance_cd_m2,
        "exposure_ev": lin.exposure_ev,
        "alpha": lin.alpha_mode,
        "transparent_pixels": lin.transparent_pixels,
        "emitting_pixels": int(np.count_nonzero(lin.mask)),
        "layer": lin.layer,
        "layers": [name for name in layers if name] or None,
        "warnings": list(lin.warnings),
    }
    md = img.metadata
    if "video:codec" in md:
        out["video"] = {
            "codec": md.get("video:codec"),
            "pix_fmt": md.get("video:pix_fmt"),
            "fps": md.get("video:fps"),
            "time_s": md.get("video:time_s"),
            "duration_s": md.get("video:duration_s"),
            "yuv_matrix": md.get("video:yuv_matrix"),
            "yuv_range": md.get("video:yuv_range"),
            "tags": [
                md.get("video:color_primaries"),
                md.get("video:color_trc"),
                md.get("video:colorspace"),
                md.get("video:color_range"),
            ],
        }
    if upsampling:
        out["upsampling"] = upsampling_report(lin)
    return out


def upsampling_report(lin: Any, method: str = "jakob2019") -> dict[str, Any]:
    """How well the default spectral model reaches a linearised image's colours.

    The model is the one ``convert`` uses by default: ``method`` in emission mode
    in the working space, with the gamut check on (also for sRGB, where
    ``convert`` skips it): the report of
    :func:`~specsource.spectra.upsample_coefficients` (``.report.as_dict()``).

    Parameters
    ----------
    lin : LinearImage
        From :func:`~specsource.colourspace.linearise`.
    method
        The upsampling method.

    Returns
    -------
    dict
        ``method``, ``colourspace``, ``mode``, ``pixels`` (checked, all pixels),
        ``unreachable_pixels`` (ΔE00 above ``delta_E_threshold``), ``worst_delta_E``
        (ΔE00, colour at ``Y = 1``), ``delta_E_threshold``, ``notes``, ``seconds``.

    Raises
    ------
    OptionError
        If the working space has no spectral model (ACES2065-1).
    """
    import time

    import numpy as np

    from specsource.colourspace.spaces import resolve_colourspace
    from specsource.errors import OptionError
    from specsource.spectra import upsample_coefficients

    try:
        space = resolve_colourspace(lin.working_space)
    except OptionError:
        raise OptionError(
            "--working-space",
            f"{lin.working_space!r} has no spectral model; use sRGB, Rec.2020, ACEScg or "
            "Display P3 with --upsampling",
        ) from None
    rgb = np.where(np.asarray(lin.mask)[..., None], np.asarray(lin.rgb), 0)
    t0 = time.perf_counter()
    model = upsample_coefficients(rgb, method, colourspace=space, mode="emission", check_gamut=True)
    d = model.report.as_dict()
    return {
        "method": d["method"],
        "colourspace": d["colourspace"],
        "mode": d["mode"],
        "pixels": d["n_pixels"],
        "unreachable_pixels": d["n_unreachable"],
        "worst_delta_E": d["worst_delta_E"],
        "delta_E_threshold": d["delta_E_threshold"],
        "notes": d["notes"],
        "seconds": round(time.perf_counter() - t0, 3),
    }


def info_command(
    image: Annotated[Path, typer.Argument(help="Image or video file.")],
    frame: Annotated[
        int, typer.Option(help="Frame of a video or multi-frame image (0-based).")
    ] = 0,
    time: Annotated[
        float | None,
        typer.Option("--time", help="Instead of --frame: the frame at this time, seconds."),
    ] = None,
    layer: Annotated[str | None, typer.Option(help="OpenEXR layer or part (e.g. diffuse).")] = None,
    colourspace: Annotated[
        str | None,
        typer.Option(help="Input colour space (overrides detection), e.g. 'Adobe RGB (1998)'."),
    ] = None,
    working_space: Annotated[
        str, typer.Option(help="sRGB | Rec.2020 | ACEScg | Display P3 | ACES2065-1.")
    ] = "sRGB",
    nan: Annotated[
        str, typer.Option(help="NaN/Inf samples: zero (count them; default here) | error.")
    ] = "zero",
    gamut: Annotated[
        str, typer.Option(help="Negative components after conversion: clip | error | keep.")
    ] = "clip",
    white_luminance: Annotated[
        float | None,
        typer.Option(help="Luminance of RGB 1.0, cd/m² (default: file's, 203 for PQ/HLG, 100)."),
    ] = None,
    exposure: Annotated[float, typer.Option(help="Exposure adjustment, EV.")] = 0.0,
    upsampling: Annotated[
        bool,
        typer.Option(
            "--upsampling",
            help="Also count the pixels the default spectral model (jakob2019 emission) "
            "cannot reach, and the worst ΔE00 (seconds per megapixel).",
        ),
    ] = False,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Describe an image: format, size, depth, frames, colour space and linear RGB range."""
    from specsource.cli._common import print_json

    info = image_info(
        image,
        frame=frame,
        time_s=time,
        layer=layer,
        colourspace=colourspace,
        working_space=working_space,
        nan=nan,
        gamut=gamut,
        white_luminance=white_luminance,
        exposure_ev=exposure,
        upsampling=upsampling,
    )
    if json_output:
        print_json(info)
        return
    width = max(len(k) for k in info)
    for key, value in info.items():
        if value is None or value == []:
            continue
        if key == "upsampling":
            value = _upsampling_line(value)
        if isinstance(value, list) and value and isinstance(value[0], float):
            value = ", ".join(f"{v:.6g}" for v in value)
        elif isinstance(value, list) and key == "warnings":
            for line in value:
                print(f"{'warning':<{width}}  {line}")
            continue
        print(f"{key:<{width}}  {value}")


def _upsampling_line(u: dict[str, Any]) -> str:
    head = f"{u['method']} {u['mode']} in {u['colourspace']}: "
    if u["unreachable_pixels"] is None:
        return head + "not checked"
    return head + (
        f"{u['unreachable_pixels']} of {u['pixels']} pixels unreachable "
        f"(ΔE00 > {u['delta_E_threshold']:g}), worst ΔE00 {u['worst_delta_E']:.3g}"
    )
