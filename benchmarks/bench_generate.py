"""Benchmark ray generation: rays/s of rgb3 and spectral rays, against a floor in the same run.

Cases (warm, in one process: the numba kernels are compiled or loaded and the per-pixel
tables built before timing):

* ``generate``: ``Job.rays()`` consumed, no file;
* ``zemax``: ``Job.write(out.sdf)``, generation and the Zemax binary writer;
* ``floor``: NumPy writing the same number of bytes (``tofile`` + ``fsync``).

Images: the manual's example (150 × 100, the wizard's geometry; rgb3 at 150 rays per pixel
and channel, spectral 150 rays per lit pixel, continuous and 31 bands) and, with ``--4k``,
a generated 3840 × 2160 gradient.  The spectral/rgb3 ratio is per ray.  ``--compile``
also measures the first-run cost of the numba kernels in a fresh process with an empty
cache.

Usage::

    python benchmarks/bench_generate.py [--4k] [--compile] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
IMAGE = REPO / "data" / "examples" / "colorchecker.png"
WIZARD = REPO / "data" / "examples" / "manual_example.toml"


def _gradient_4k(path: Path) -> Path:
    from PIL import Image

    y, x = np.mgrid[0:2160, 0:3840]
    rgb = np.stack([x * 255 // 3839, y * 255 // 2159, (x + y) * 255 // 5998], axis=2).astype(
        np.uint8
    )
    Image.fromarray(rgb).save(path)
    return path


def _floor(n_bytes: int, tmp: Path) -> float:
    data = np.zeros(n_bytes // 4, np.float32)
    path = tmp / "floor.bin"
    t = time.perf_counter()
    with path.open("wb") as fh:
        data.tofile(fh)
        fh.flush()
        os.fsync(fh.fileno())
    dt = time.perf_counter() - t
    path.unlink()
    return dt


def _case(image: Path, options: dict[str, Any], repeat: int, tmp: Path) -> dict[str, Any]:
    import specsource
    from specsource.config import build_config, load_toml

    wiz = load_toml(WIZARD) if image == IMAGE else {}
    if options.get("mode", "spectral") == "spectral":
        wiz = {k: v for k, v in wiz.items() if k not in ("wavelengths-nm", "weights")}
        wiz["mode"] = "spectral"
    cfg = build_config(wiz | options)
    job = specsource.plan(image, cfg)
    for _ in job.rays(0, min(job.n_rays, 1000)):  # kernels and tables ready
        pass
    gen, write, floor = [], [], []
    for _ in range(repeat):
        t = time.perf_counter()
        n = sum(len(b) for b in job.rays())
        gen.append(time.perf_counter() - t)
        out = tmp / "rays.sdf"
        t = time.perf_counter()
        job.write(out)
        write.append(time.perf_counter() - t)
        size = out.stat().st_size
        out.unlink()
        floor.append(_floor(size, tmp))
    return {
        "image": image.name,
        "options": options,
        "n_rays": n,
        "generate_rays_per_s": n / min(gen),
        "zemax_rays_per_s": n / min(write),
        "floor_rays_per_s": n / min(floor),
        "zemax_x_floor": min(write) / min(floor),
    }


def _compile_cost() -> dict[str, float]:
    """First call in a fresh process with an empty numba cache, then with a warm cache."""
    img = str(IMAGE)
    code = (
        "import time, specsource; t=time.perf_counter();"
        f"j=specsource.plan({img!r}, rays=2000, bands=8, seed=1); sum(len(b) for b in j.rays());"
        f"j=specsource.plan({img!r}, mode='rgb3', rays_per_pixel=1, seed=1); sum(len(b) for b in j.rays());"
        f"j=specsource.plan({img!r}, rays=2000, seed=1); sum(len(b) for b in j.rays());"
        "print(time.perf_counter()-t)"
    )
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = os.environ | {"NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(REPO / "src")}
        for label in ("cold_cache_s", "warm_cache_s"):
            r = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            out[label] = float(r.stdout.strip().splitlines()[-1])
    out["compile_s"] = out["cold_cache_s"] - out["warm_cache_s"]
    return out


def main() -> None:
    """Run the cases and print a table (and optionally JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--4k", dest="uhd", action="store_true", help="also a generated 3840 x 2160 image"
    )
    ap.add_argument("--compile", action="store_true", help="measure the numba compile cost")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    results: dict[str, Any] = {"cases": []}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        cases: list[tuple[Path, dict[str, Any]]] = [
            (IMAGE, {"mode": "rgb3", "rays-per-pixel": 150}),
            (IMAGE, {"rays-per-pixel": 150}),
            (IMAGE, {"rays-per-pixel": 150, "bands": 31}),
        ]
        if args.uhd:
            big = _gradient_4k(tmp / "gradient4k.png")
            cases += [
                (big, {"mode": "rgb3", "rays-per-pixel": 1}),
                (big, {"rays": 8_000_000}),
                (big, {"rays": 8_000_000, "bands": 31}),
            ]
        for image, options in cases:
            res = _case(image, options, args.repeat, tmp)
            results["cases"].append(res)
            print(
                f"{res['image']:<16} {json.dumps(options):<44} {res['n_rays']:>11,d} rays  "
                f"generate {res['generate_rays_per_s'] / 1e6:6.2f} M/s  zemax {res['zemax_rays_per_s'] / 1e6:6.2f} M/s  "
                f"floor {res['floor_rays_per_s'] / 1e6:7.1f} M/s  ({res['zemax_x_floor']:.1f} x floor)",
                flush=True,
            )
    by_image: dict[str, float] = {}
    for res in results["cases"]:
        if res["options"].get("mode") == "rgb3":
            by_image[res["image"]] = res["generate_rays_per_s"]
    for res in results["cases"]:
        if res["options"].get("mode") != "rgb3":
            ratio = by_image[res["image"]] / res["generate_rays_per_s"]
            res["x_rgb3_time_per_ray"] = ratio
            print(
                f"{res['image']:<16} {json.dumps(res['options']):<44} spectral ray = {ratio:.2f} x rgb3 ray"
            )
    if args.compile:
        results["compile"] = _compile_cost()
        print("numba:", results["compile"])
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
