"""Spectral input to rays: time and peak memory of a measured-spectra conversion vs RGB.

A spectral OpenEXR (Fichet 2021: ``S0.<λ>`` channels plus an R, G, B preview) is
generated strip by strip, then converted twice, each in a fresh process so that its peak
resident memory (``VmHWM``) is its own:

* ``measured``: the rays carry the file's spectra (the default for a spectral image);
* ``rgb``: the same frame's RGB preview, upsampled (``--ignore-spectra``).

Usage::

    python benchmarks/bench_spectral_input.py [--width 3840 --height 2160 --channels 81]
        [--rays 2000000] [--bands N]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def write_cube(path: Path, width: int, height: int, channels: int) -> None:
    """A smooth scene with a narrow line, written in row strips (never the whole cube)."""
    import numpy as np
    import OpenImageIO as oiio

    wl = np.linspace(380.0, 780.0, channels)
    names = ["R", "G", "B"] + [f"S0.{str(float(w)).replace('.', ',')}nm" for w in wl]
    spec = oiio.ImageSpec(width, height, len(names), "half")
    spec.channelnames = tuple(names)
    spec.attribute("spectralLayoutVersion", "1.0")
    spec.attribute("emissiveUnits", "W.m^-2.sr^-1")
    spec.attribute("compression", "zip")
    out = oiio.ImageOutput.create(str(path))
    assert out is not None and out.open(str(path), spec), oiio.geterror()
    x = np.linspace(0.0, 1.0, width, dtype=np.float32)
    line = np.exp(-0.5 * ((wl - 546.0) / 3.0) ** 2).astype(np.float32)
    base = np.exp(-0.5 * ((wl - 600.0) / 120.0) ** 2).astype(np.float32)
    rows = 64
    for y0 in range(0, height, rows):
        n = min(rows, height - y0)
        yy = np.linspace(y0 / height, (y0 + n) / height, n, dtype=np.float32)[:, None, None]
        s = 0.01 * (base * (0.2 + x[None, :, None]) + line * yy)  # (n, W, K)
        rgb = (
            np.stack(
                [
                    s[..., wl > 580].mean(-1),
                    s[..., (wl > 490) & (wl <= 580)].mean(-1),
                    s[..., wl <= 490].mean(-1),
                ],
                -1,
            )
            * 50
        )
        data = np.concatenate([rgb, s], axis=-1).astype(np.float16)
        assert out.write_scanlines(y0, y0 + n, 0, data), out.geterror()
    assert out.close()


def _child(path: str, mode: str, rays: int, bands: int | None) -> None:
    import specsource

    opts: dict[str, object] = {"rays": rays, "seed": 1}
    if bands:
        opts["bands"] = bands
    if mode == "rgb":
        opts["ignore_spectra"] = True
    t0 = time.perf_counter()
    job = specsource.plan(path, **opts)
    t_plan = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        res = job.write(Path(d) / "rays.npy")
    total = time.perf_counter() - t0
    hwm = 0
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            hwm = int(line.split()[1]) * 1024
    print(
        json.dumps(
            {
                "mode": mode,
                "plan_s": t_plan,
                "total_s": total,
                "peak_bytes": hwm,
                "rays": res.n_rays,
                "flux": res.total_flux,
                "timings": job.timings,
                "in_memory": (job.model.measured or {}).get("in_memory") if job.model else None,
            }
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=3840)
    ap.add_argument("--height", type=int, default=2160)
    ap.add_argument("--channels", type=int, default=81)
    ap.add_argument("--rays", type=int, default=2_000_000)
    ap.add_argument("--bands", type=int, default=None)
    ap.add_argument("--child", nargs=2, metavar=("PATH", "MODE"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a.child[0], a.child[1], a.rays, a.bands)
        return
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "cube.exr"
        t0 = time.perf_counter()
        write_cube(path, a.width, a.height, a.channels)
        print(
            f"wrote {a.width}x{a.height}x{a.channels} ({path.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t0:.1f} s"
        )
        cube_gb = a.width * a.height * a.channels * 4 / 1e9
        print(f"cube in float32: {cube_gb:.2f} GB")
        for mode in ("measured", "rgb"):
            cmd = [sys.executable, __file__, "--child", str(path), mode, "--rays", str(a.rays)]
            if a.bands:
                cmd += ["--bands", str(a.bands)]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            stages = ", ".join(f"{k} {v:.1f}" for k, v in r["timings"].items())
            print(
                f"{mode:9s} total {r['total_s']:.1f} s (plan {r['plan_s']:.1f} s; {stages}); "
                f"peak {r['peak_bytes'] / 2**20:.0f} MiB; {r['rays']} rays, {r['flux']:.4g} W; "
                f"in memory: {r['in_memory']}"
            )


if __name__ == "__main__":
    main()
