"""Benchmark ``render``: rays/s through the ideal lens and each optiland system.

The source is the manual's example (the bundled 150 × 100 picture with the Source Wizard
values, rgb3) at ``--rays-per-pixel`` (default 50, about 1 M rays), written once as ``.npy``.
In the same run, on the same rays, three baselines:

* ``read``: iterating the file in chunks and summing the flux (the floor of any renderer);
* ``numpy histogram2d``: reading plus ``np.histogram2d`` of the ray positions, weighted by
  flux, onto 512 × 512 bins (what "binning rays into a picture" costs with plain NumPy);
* ``optiland trace``: reading plus ``optic.surfaces.trace`` of the rays through the Cooke
  triplet, nothing else (the tracer's own speed, for the optiland systems' overhead).

Every case is timed in this process after one warm-up run (optiland's first trace compiles
with numba); the best of ``--repeat`` runs is kept.  Ratios are to the histogram2d baseline
of the same run (this machine is shared: compare ratios, not seconds).

Usage::

    python benchmarks/bench_render.py                       # ideal + optiland systems
    python benchmarks/bench_render.py --rays-per-pixel 150  # the manual's 2.7 M-ray file
    python benchmarks/bench_render.py --json out.json --repeat 3
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
IMAGE = REPO / "data" / "examples" / "colorchecker.png"
WIZARD = REPO / "data" / "examples" / "manual_example.toml"
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_convert import machine  # noqa: E402

CHUNK = 1 << 20


def make_rays(tmp: Path, rays_per_pixel: int) -> Path:
    """The manual's example as an rgb3 ``.npy`` ray file."""
    from specsource import convert
    from specsource.config import build_config, load_toml

    out = tmp / "manual.npy"
    convert(IMAGE, out, build_config(load_toml(WIZARD) | {"rays-per-pixel": rays_per_pixel}))
    return out


def _read(path: Path) -> None:
    from specsource.formats import iter_rays

    total = 0.0
    for b in iter_rays(path, CHUNK):
        total += b.total_flux()


def _histogram(path: Path) -> None:
    from specsource.formats import iter_rays

    image = np.zeros((512, 512))
    edges = np.linspace(-50.0, 50.0, 513)
    for b in iter_rays(path, CHUNK):
        image += np.histogram2d(b.y_mm, b.x_mm, bins=(edges, edges), weights=b.flux)[0]


def _optiland_trace(path: Path) -> None:
    from optiland.rays import RealRays

    from specsource.formats import iter_rays
    from specsource.preview.systems import _quiet_jit, triplet_optic

    lens = triplet_optic()
    for b in iter_rays(path, CHUNK):
        rays = RealRays(
            b.x_mm.astype(float),
            b.y_mm.astype(float),
            b.z_mm.astype(float) - 8.0,
            b.l.astype(float),
            b.m.astype(float),
            b.n.astype(float),
            np.ones(len(b)),
            b.wavelength_nm.astype(float) * 1e-3,
        )
        with _quiet_jit():
            lens.surfaces.trace(rays, record=False)


def _render(path: Path, system: str, **options) -> Callable[[], None]:
    from specsource.preview import render

    def run() -> None:
        render(path, system, chunk_rays=CHUNK, **options)

    return run


def cases(path: Path, with_optiland: bool) -> list[tuple[str, str, Callable[[], None]]]:
    """(name, kind, function) of every case; kind is ``baseline`` or ``render``."""
    out = [
        ("read", "baseline", lambda: _read(path)),
        ("numpy histogram2d", "baseline", lambda: _histogram(path)),
        ("ideal, grid source", "render", _render(path, "ideal", grid="source")),
        ("ideal, grid auto 512", "render", _render(path, "ideal", grid="auto", size_px=512)),
        (
            "ideal N-BK7 chromatic, grid source",
            "render",
            _render(path, "ideal", glass="N-BK7", grid="source"),
        ),
        ("ideal, spectral bands", "render", _render(path, "ideal", grid="source", spectral=True)),
    ]
    if with_optiland:
        out += [
            ("optiland trace (triplet)", "baseline", lambda: _optiland_trace(path)),
            ("singlet", "render", _render(path, "singlet", grid="source")),
            ("triplet", "render", _render(path, "triplet", grid="source")),
            ("prism", "render", _render(path, "prism", grid="auto", size_px=512)),
        ]
    return out


def bench(rays_per_pixel: int, repeat: int) -> dict:
    """Time every case (best of ``repeat`` after a warm-up)."""
    from specsource.formats import probe_rays

    with_optiland = importlib.util.find_spec("optiland") is not None
    rows = []
    with tempfile.TemporaryDirectory(prefix="specsource-bench-render-") as tmp:
        path = make_rays(Path(tmp), rays_per_pixel)
        n = probe_rays(path).n_rays
        for name, kind, fn in cases(path, with_optiland):
            fn()  # warm-up: imports, numba compilation, caches
            best = min(_time(fn) for _ in range(repeat))
            rows.append({"case": name, "kind": kind, "seconds": best, "rays_per_s": n / best})
    base = next(r["seconds"] for r in rows if r["case"] == "numpy histogram2d")
    for r in rows:
        r["ratio_to_histogram2d"] = r["seconds"] / base
    return {
        "machine": machine(),
        "rays_per_pixel": rays_per_pixel,
        "n_rays": n,
        "repeat": repeat,
        "optiland": with_optiland,
        "rows": rows,
    }


def _time(fn: Callable[[], None]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def markdown(result: dict) -> str:
    """The result as a markdown table."""
    lines = [
        f"Machine: {result['machine']}; {result['n_rays']:,} rays (the manual's example at "
        f"{result['rays_per_pixel']} rays/pixel, rgb3, .npy); best of {result['repeat']} after a warm-up.",
        "",
        "| case | kind | seconds | rays/s | × histogram2d baseline |",
        "|---|---|---:|---:|---:|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['case']} | {r['kind']} | {r['seconds']:.3f} | {r['rays_per_s'] / 1e6:.2f} M | "
            f"{r['ratio_to_histogram2d']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--rays-per-pixel", type=int, default=50, help="source density (default 50)"
    )
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per case (best kept)")
    parser.add_argument("--json", type=Path, help="also write the results as JSON")
    args = parser.parse_args()
    result = bench(args.rays_per_pixel, args.repeat)
    print(markdown(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
