"""``specsource info IMAGE``: what an image holds (size, depth, channels, value ranges)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["image_info", "info_command"]


def image_info(path: Path, *, frame: int = 0) -> dict[str, Any]:
    """The facts ``info`` prints, as a JSON-friendly mapping."""
    import numpy as np

    from specsource.imaging.decode import read_image

    img = read_image(path, frame=frame)
    rgb = img.colour_channels().astype(np.float64)
    alpha = img.alpha()
    out: dict[str, Any] = {
        "path": str(path),
        "format": img.format,
        "width": img.width,
        "height": img.height,
        "channels": img.channels,
        "channel_names": list(img.channel_names),
        "bit_depth": img.bit_depth,
        "is_float": img.is_float,
        "frames": img.frames,
        "frame": img.frame,
        "has_alpha": alpha is not None,
        "transparent_pixels": int(np.count_nonzero(alpha == 0)) if alpha is not None else 0,
        "value_min": rgb.reshape(-1, 3).min(axis=0).tolist(),
        "value_max": rgb.reshape(-1, 3).max(axis=0).tolist(),
        "value_mean": rgb.reshape(-1, 3).mean(axis=0).tolist(),
    }
    if not img.is_float:
        out["zero_channel_values"] = int(np.count_nonzero(img.colour_channels() == 0))
    return out


def info_command(
    image: Annotated[Path, typer.Argument(help="Image file.")],
    frame: Annotated[int, typer.Option(help="Frame of a multi-frame image (0-based).")] = 0,
    json_output: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Describe an image: format, size, depth, channels, frames and value ranges."""
    from specsource.cli._common import print_json

    info = image_info(image, frame=frame)
    if json_output:
        print_json(info)
        return
    width = max(len(k) for k in info)
    for key, value in info.items():
        if isinstance(value, list) and value and isinstance(value[0], float):
            value = ", ".join(f"{v:.6g}" for v in value)
        print(f"{key:<{width}}  {value}")
