"""``specsource info IMAGE``: what an image holds, and the linear RGB it becomes.

Prints the file's size, depth, channels and frames, the detected colour space
with the rule that fired, and the range of the linearised working-space RGB with
the policy counts.  ``--json`` prints one object with at least the keys
``format width height channels bit_depth frames colourspace rule transfer
working_space linear_min linear_max linear_mean nan_pixels negative_pixels
clipped_pixels`` (see :func:`image_info`).

Unlike ``convert``, ``info`` reports NaN/Inf rather than refusing the image:
``--nan`` defaults to ``zero`` here (the count is in ``nan_pixels``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["INFO_KEYS", "image_info", "info_command"]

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

    Returns
    -------
    dict
        :data:`INFO_KEYS` first — ``linear_min``/``linear_max``/``linear_mean`` are
        per-channel (R, G, B) statistics of the emitted working-space RGB — then
        ``path``, ``frame``, ``channel_names``, ``is_float``, ``assumed``,
        ``primaries``, ``white``, ``colourspace_details``, ``white_luminance_cd_m2``,
        ``exposure_ev``, ``alpha``, ``transparent_pixels``, ``emitting_pixels``,
        ``layer``, ``layers``, ``warnings``, and ``video`` (codec, frame rate,
        time, duration, YUV matrix and range) for video files.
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
    return out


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
    )
    if json_output:
        print_json(info)
        return
    width = max(len(k) for k in info)
    for key, value in info.items():
        if value is None or value == []:
            continue
        if isinstance(value, list) and value and isinstance(value[0], float):
            value = ", ".join(f"{v:.6g}" for v in value)
        elif isinstance(value, list) and key == "warnings":
            for line in value:
                print(f"{'warning':<{width}}  {line}")
            continue
        print(f"{key:<{width}}  {value}")
