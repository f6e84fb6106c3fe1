"""Peak memory and time of decoding a 4K spectral image and reading it strip by strip.

Writes a 3840 x 2160 cube of 81 wavelengths (380-780 nm, 5 nm; float32, 2.7 GB of values)
as an ENVI cube (BIL and BSQ, written strip by strip) and as a spectral OpenEXR in the
Fichet 2021 layout (R, G, B + 81 ``S0`` channels, zip, written strip by strip), then, in a
fresh process per file, measures:

- ``decode``: :func:`specsource.imaging.read_image` (the EXR's RGB preview is decoded, the
  spectra are not);
- ``pass``: one pass over :meth:`SpectralCube.strips` (every value read once and summed);

each as the growth of the process's peak resident memory (``VmHWM`` minus the resident
memory before decoding) and wall time.  Issue 12 asks for a peak of at most 1.5 GB.

Usage::

    python benchmarks/bench_spectral_decode.py [DIR] [--size WxH] [--bands K] [--keep]
        [--only envi|exr]

``DIR`` holds the files (a temporary folder by default; about 8 GB of disk for 4K).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

_CHILD = r"""
import json, sys, time
import numpy as np
from specsource.imaging import read_image

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
    return 0

path = sys.argv[1]
base = status("VmRSS:")
t0 = time.perf_counter()
img = read_image(path)
t1 = time.perf_counter()
decode_peak = status("VmHWM:") - base
cube = img.spectral
total = np.zeros(cube.n_wavelengths)
for _, block in cube.strips():
    total += block.sum(axis=(0, 1), dtype=np.float64)
t2 = time.perf_counter()
print(json.dumps({
    "decode_s": t1 - t0, "pass_s": t2 - t1, "decode_peak": decode_peak,
    "pass_peak": status("VmHWM:") - base, "strip_rows": cube.strip_rows,
    "checksum": float(total.sum()), "cube_bytes": cube.nbytes,
}))
"""


def _values(y0: int, y1: int, width: int, wl: np.ndarray) -> np.ndarray:
    """Smooth spectra varying across the picture, rows ``y0:y1``: ``(rows, W, K)`` float32."""
    y = np.arange(y0, y1, dtype=np.float32)[:, None, None]
    x = np.arange(width, dtype=np.float32)[None, :, None]
    centre = 450.0 + 300.0 * (x / width) + 20.0 * np.sin(y / 97.0)
    return np.exp(-(((wl[None, None, :] - centre) / 60.0) ** 2)).astype(np.float32)


def write_envi(path: Path, width: int, height: int, wl: np.ndarray, interleave: str) -> Path:
    """An ENVI float32 cube (header by hand), written in strips of 64 rows."""
    data = path.with_suffix(".img")
    with open(data, "wb") as f:
        if interleave == "bsq":
            f.truncate(width * height * wl.size * 4)
            mm = np.memmap(data, dtype="<f4", mode="r+", shape=(wl.size, height, width))
            for y in range(0, height, 64):
                mm[:, y : y + 64, :] = _values(y, min(height, y + 64), width, wl).transpose(2, 0, 1)
            mm.flush()
            del mm
        else:
            for y in range(0, height, 64):
                block = _values(y, min(height, y + 64), width, wl)
                f.write(block.transpose(0, 2, 1).astype("<f4").tobytes())
    listed = ", ".join(f"{w:g}" for w in wl)
    path.write_text(
        "ENVI\n"
        f"samples = {width}\nlines = {height}\nbands = {wl.size}\nheader offset = 0\n"
        f"data type = 4\ninterleave = {interleave}\nbyte order = 0\n"
        f"wavelength units = Nanometers\nwavelength = {{{listed}}}\n"
        "data units = W/(m2 sr nm)\n"
    )
    return path


def write_exr(path: Path, width: int, height: int, wl: np.ndarray) -> Path:
    """A Fichet 2021 spectral OpenEXR (zip), R, G, B + ``S0`` channels, in strips of 64 rows."""
    import OpenImageIO as oiio

    names = ["R", "G", "B"] + ["S0." + f"{w:.6f}".replace(".", ",") + "nm" for w in wl]
    order = np.argsort(names[3:], kind="stable")  # OpenEXR stores channels sorted by name
    spec = oiio.ImageSpec(width, height, len(names), "float")
    spec.channelnames = tuple(["R", "G", "B"] + [names[3 + i] for i in order])
    spec.attribute("compression", "zip")
    spec.attribute("spectralLayoutVersion", "1.0")
    spec.attribute("emissiveUnits", "W.m^-2.sr^-1")
    out = oiio.ImageOutput.create(str(path))
    assert out is not None and out.open(str(path), spec), oiio.geterror()
    for y in range(0, height, 64):
        s = _values(y, min(height, y + 64), width, wl)
        block = np.concatenate([s[..., [60, 34, 14]], s[..., order]], axis=2)
        assert out.write_scanlines(y, min(height, y + 64), 0, np.ascontiguousarray(block))
    assert out.close()
    return path


def measure(path: Path) -> dict[str, float]:
    """Decode and one strip pass of ``path`` in a fresh process (see the module docstring)."""
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True, check=True
    )
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def main(argv: list[str]) -> None:
    """Write the files, measure each, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("dir", nargs="?")
    parser.add_argument("--size", default="3840x2160")
    parser.add_argument("--bands", type=int, default=81)
    parser.add_argument("--keep", action="store_true", help="keep the files in DIR")
    parser.add_argument("--only", choices=("envi", "exr"), help="measure one kind of file")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    wl = np.linspace(380.0, 780.0, args.bands)
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        folder = Path(args.dir) if args.dir and args.keep else Path(tmp)
        files = {}
        for name, write in (
            (
                "ENVI BIL float32",
                lambda p: write_envi(p / "cube_bil.hdr", width, height, wl, "bil"),
            ),
            (
                "ENVI BSQ float32",
                lambda p: write_envi(p / "cube_bsq.hdr", width, height, wl, "bsq"),
            ),
            ("EXR zip float32", lambda p: write_exr(p / "cube.exr", width, height, wl)),
        ):
            if args.only and not name.lower().startswith(args.only):
                continue
            t0 = time.perf_counter()
            files[name] = write(folder)
            print(f"wrote {name} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        mib = 1 << 20
        print(f"{width} x {height} x {args.bands} float32 = "
              f"{width * height * args.bands * 4 / mib:.0f} MiB of values")  # fmt: skip
        print(f"{'file':<18} {'decode s':>9} {'decode peak MiB':>16} {'pass s':>7} "
              f"{'pass peak MiB':>14} {'strip rows':>11}")  # fmt: skip
        for name, path in files.items():
            r = measure(path)
            print(f"{name:<18} {r['decode_s']:>9.2f} {r['decode_peak'] / mib:>16.0f} "
                  f"{r['pass_s']:>7.2f} {r['pass_peak'] / mib:>14.0f} {r['strip_rows']:>11}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
