"""Speed of the upsampling methods, with colour-science's API as the baseline.

:func:`benchmark_upsampling` times every method on the same random colours
(coefficients and evaluation to 81 wavelengths, in chunks as the ray generator
runs them), float32 and float64, the refined jakob2019 path, optionally the
table builds, and colour-science's per-colour functions on a subset of the same
colours in the same run, so that the ratio is measured, not quoted.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from specsource.bench.timing import best_time

__all__ = ["benchmark_upsampling"]


def benchmark_upsampling(
    n_colours: int = 1 << 20,
    *,
    chunk: int = 1 << 17,
    repeats: int = 2,
    colour_api_colours: int = 500,
    build_tables: bool = False,
    rng: Any = 0,
) -> dict[str, Any]:
    """Measure colours per second of each method (81 wavelengths out).

    Parameters
    ----------
    n_colours
        Random colours per vectorised measurement (uniform in the unit cube).
    chunk
        Colours upsampled and evaluated per step.
    repeats
        Best of this many runs.
    colour_api_colours
        Colours given one by one to colour-science's functions (its 0.4.7 API
        is per colour); 0 skips the baseline.
    build_tables
        Also time building the sRGB 64³ reflectance and 256² emission tables.
    rng
        Seed or ``numpy.random.Generator`` for the colours.

    Returns
    -------
    dict
        ``{"n_colours", "wavelengths", "rows": [{"method", "path", "dtype",
        "colours_per_s"}...], "colour_api": [{"method", "colours_per_s",
        "speedup"}...], "build_s": {...}}``.
    """
    from specsource.spectra import upsample_coefficients
    from specsource.spectra._colorimetry import DEFAULT_WAVELENGTHS_NM, colorimetry
    from specsource.spectra.jakob2019 import build_jakob2019_table, jakob2019_table

    gen = np.random.default_rng(rng)
    rgb = gen.random((int(n_colours), 3))
    wl = np.array(DEFAULT_WAVELENGTHS_NM)
    jakob2019_table("sRGB", "reflectance")  # build or load outside the timings
    jakob2019_table("sRGB", "emission")

    cases: list[tuple[str, str, dict[str, Any], str]] = [
        ("jakob2019", "emission", {}, "2-D slice, plain"),
        ("jakob2019", "reflectance", {}, "3-D table + slice, plain"),
        ("jakob2019", "emission", {"refine": 1}, "2-D slice + 1 GN step (3 nm)"),
        ("jakob2019", "reflectance", {"refine": 1}, "3-D + 1 GN step (3 nm)"),
        ("mallett2019", "emission", {}, "linear basis"),
        ("otsu2018", "reflectance", {"near_black_Y": 0.0}, "tree + 3×3"),
        ("smits1999", "emission", {}, "decomposition"),
    ]
    rows: list[dict[str, Any]] = []
    for method, mode, opts, what in cases:
        for dtype in (np.float32, np.float64):
            n = len(rgb) if not opts.get("refine") else max(1, len(rgb) // 8)
            data = rgb[:n]

            def run(data=data, method=method, mode=mode, opts=opts, dtype=dtype) -> None:
                for a in range(0, len(data), chunk):
                    model = upsample_coefficients(
                        data[a : a + chunk], method, mode=mode, dtype=dtype, **opts
                    )
                    model.evaluate(wl)

            dt = best_time(run, repeats)
            rows.append(
                {
                    "method": method,
                    "mode": mode,
                    "path": what,
                    "dtype": np.dtype(dtype).name,
                    "colours_per_s": n / dt,
                }
            )
    result: dict[str, Any] = {"n_colours": int(n_colours), "wavelengths": len(wl), "rows": rows}

    api: list[dict[str, Any]] = []
    if colour_api_colours:
        from specsource.colourspace._colour import import_colour
        from specsource.spectra._colorimetry import quiet_colour

        colour = import_colour()
        rec = colour.recovery
        sub = rgb[: int(colour_api_colours)]
        xyz = sub @ colorimetry("sRGB").rgb_to_xyz.T
        lut = jakob2019_table("sRGB", "reflectance").to_colour()
        shape = colour.SpectralShape(380, 780, 5)
        loops = {
            "jakob2019": lambda: [lut.RGB_to_sd(c, shape) for c in sub],
            "mallett2019": lambda: [rec.RGB_to_sd_Mallett2019(c) for c in sub],
            "otsu2018": lambda: [rec.XYZ_to_sd_Otsu2018(x, clip=False) for x in xyz],
            "smits1999": lambda: [rec.RGB_to_sd_Smits1999(c) for c in sub],
        }
        for method, fn in loops.items():
            with quiet_colour():
                dt = best_time(fn, 1)
            ours = max(
                r["colours_per_s"]
                for r in rows
                if r["method"] == method and r["dtype"] == "float64" and "GN" not in r["path"]
            )
            api.append(
                {"method": method, "colours_per_s": len(sub) / dt, "speedup": ours * dt / len(sub)}
            )
    result["colour_api"] = api

    if build_tables:
        t = time.perf_counter()
        build_jakob2019_table("sRGB", "reflectance", 64)
        b3 = time.perf_counter() - t
        t = time.perf_counter()
        build_jakob2019_table("sRGB", "emission", 256)
        result["build_s"] = {"reflectance_64": b3, "emission_256": time.perf_counter() - t}
    return result
