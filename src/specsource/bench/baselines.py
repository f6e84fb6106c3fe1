"""Baselines measured in the same run as the settings, each in its own process.

* ``import`` — a process that only imports what a case imports (specsource's pipeline,
  colour-science, OpenImageIO, NumPy): the memory floor of every ``peak_mb``;
* ``colour-api`` — colour-science's per-colour recovery functions against specsource's
  vectorised upsampling on the same random colours
  (:func:`specsource.bench.upsample_speed.benchmark_upsampling`);
* ``manual`` — the manual's own job (its 150 × 100 example at 150 rays per pixel, about
  2.7 million rays, TracePro text), which the manual says "will take several minutes" and
  makes a file of about 170 MB.

Run as ``python -m specsource.bench.baselines KIND [ARGS]``; prints one JSON object.
"""

from __future__ import annotations

import json
import resource
import sys
import time
from pathlib import Path
from typing import Any, TypedDict

__all__ = ["MANUAL_STATED", "ManualStated", "colour_api", "import_floor", "manual_example"]


class ManualStated(TypedDict):
    """What the manual states for its 150-rays-per-pixel example."""

    rays: int
    time: str
    seconds_at_least: float
    text_file_mb: float


#: What the manual states for its 150-rays-per-pixel example.
MANUAL_STATED: ManualStated = {
    "rays": 2_700_000,
    "time": "several minutes",
    "seconds_at_least": 120.0,  # "several minutes": taken as two minutes at the very least
    "text_file_mb": 170.0,
}


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def import_floor() -> dict[str, Any]:
    """Peak memory of a process that imports what a bench case imports."""
    import numpy  # noqa: F401
    import OpenImageIO  # noqa: F401

    import specsource.formats
    import specsource.preview.renderer
    import specsource.source
    import specsource.spectra  # noqa: F401
    from specsource.colourspace._colour import import_colour

    import_colour()
    return {"peak_mb": _peak_mb()}


def colour_api(n_colours: int, api_colours: int) -> dict[str, Any]:
    """specsource's upsampling rate against colour-science's per-colour API, same colours."""
    from specsource.bench.upsample_speed import benchmark_upsampling

    result = benchmark_upsampling(n_colours, repeats=1, colour_api_colours=api_colours)
    ours: dict[str, float] = {}
    for r in result["rows"]:
        if r["dtype"] == "float64" and "GN" not in r["path"]:
            ours[r["method"]] = max(ours.get(r["method"], 0.0), r["colours_per_s"])
    return {
        "n_colours": result["n_colours"],
        "api_colours": api_colours,
        "wavelengths": result["wavelengths"],
        "methods": [
            {
                "method": a["method"],
                "colours_per_s": ours[a["method"]],
                "colour_api_colours_per_s": a["colours_per_s"],
                "speedup": a["speedup"],
            }
            for a in result["colour_api"]
        ],
    }


def manual_example(work_dir: str, rays_per_pixel: int = 150) -> dict[str, Any]:
    """The manual's 150-rays-per-pixel job, TracePro text (the manual's format)."""
    from specsource import convert
    from specsource.config import build_config, load_toml
    from specsource.examples import EXAMPLE_IMAGE, MANUAL_SETTINGS, examples_dir

    examples = examples_dir()
    settings = load_toml(examples / MANUAL_SETTINGS)
    cfg = build_config(settings | {"rays-per-pixel": rays_per_pixel})
    out = Path(work_dir) / "manual-example.txt"
    warm = Path(work_dir) / "manual-warm.txt"
    convert(examples / EXAMPLE_IMAGE, warm, build_config(settings))
    t = time.perf_counter()
    result = convert(examples / EXAMPLE_IMAGE, out, cfg)
    seconds = time.perf_counter() - t
    row = {
        "rays_per_pixel": rays_per_pixel,
        "n_rays": result.n_rays,
        "seconds": seconds,
        "rays_per_s": result.n_rays / seconds,
        "file_mb": out.stat().st_size / 1e6,
        "peak_mb": _peak_mb(),
        "format": result.format,
    }
    for p in (out, warm):
        p.unlink(missing_ok=True)
        p.with_name(p.name + ".json").unlink(missing_ok=True)  # its sidecar
    return row


def main(argv: list[str] | None = None) -> None:
    """``python -m specsource.bench.baselines import|colour-api N M|manual DIR``."""
    args = sys.argv[1:] if argv is None else argv
    kind = args[0]
    if kind == "import":
        out = import_floor()
    elif kind == "colour-api":
        out = colour_api(int(args[1]), int(args[2]))
    elif kind == "manual":
        out = manual_example(args[1])
    else:
        raise SystemExit(f"unknown baseline {kind!r}")
    sys.stdout.write(json.dumps(out) + "\n")


if __name__ == "__main__":
    main()
