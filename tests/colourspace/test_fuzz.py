"""Mutation fuzzing of decode + linearise, in a child process under a memory cap.

Every mutant must either decode or fail with a one-line ``specsource`` error; the
child dying (signal) or any other exception fails the test.  The default run
takes 40 mutants of each format; the ``slow`` run 300.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from colour_fixtures import iccp, write_oiio, write_png

from specsource.colourspace import icc
from specsource.colourspace import spaces as sp

CHILD = textwrap.dedent(
    """
    import json, resource, sys, warnings
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
    warnings.simplefilter("ignore")
    from specsource.errors import SpecsourceError
    from specsource.colourspace.linearisation import linearise
    from specsource.imaging.decode import read_image
    results = {"ok": 0, "error": 0, "bad": []}
    for path in sys.argv[1:]:
        try:
            linearise(read_image(path, max_pixels=1 << 22, max_bytes=1 << 26), nan="zero")
            results["ok"] += 1
        except SpecsourceError as exc:
            text = str(exc)
            if "\\n" in text or "\\r" in text or not text.startswith(path):
                results["bad"].append([path, "message: " + repr(text)])
            results["error"] += 1
        except Exception as exc:
            results["bad"].append([path, type(exc).__name__ + ": " + str(exc)[:200]])
    print(json.dumps(results))
    """
)


def _seeds(d) -> dict[str, bytes]:
    rng = np.random.default_rng(7)
    px8 = rng.integers(0, 256, (24, 32, 3)).astype(np.uint8)
    s = sp.lookup_space("Display P3")
    profile = icc.build_profile(s.primaries, s.white, s.transfer, description="P3")
    files = {
        "png": write_png(d / "s.png", px8, [iccp(profile)]),
        "jpg": write_oiio(d / "s.jpg", px8, icc=profile),
        "tif": write_oiio(d / "s.tif", px8.astype(np.uint16) * 257, icc=profile),
        "gif": write_oiio(d / "s.gif", px8),
        "hdr": write_oiio(d / "s.hdr", px8.astype(np.float32) / 64, fmt="float"),
        "exr": write_oiio(d / "s.exr", px8.astype(np.float32) / 255, fmt="half",
                          chromaticities=(0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.3127, 0.329)),
    }  # fmt: skip
    return {k: v.read_bytes() for k, v in files.items()}


def _mutants(seed: bytes, n: int, rng: np.random.Generator) -> list[bytes]:
    out = []
    for _ in range(n):
        data = bytearray(seed)
        kind = rng.integers(0, 4)
        if kind == 0:  # flip bytes
            for _ in range(int(rng.integers(1, 9))):
                data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
        elif kind == 1:  # truncate
            data = data[: int(rng.integers(1, len(data)))]
        elif kind == 2:  # overwrite a run in the header area
            at = int(rng.integers(0, min(len(data), 512)))
            data[at : at + 8] = rng.integers(0, 256, 8).astype(np.uint8).tobytes()
        else:  # insert junk
            at = int(rng.integers(0, len(data)))
            data[at:at] = rng.integers(0, 256, int(rng.integers(1, 64))).astype(np.uint8).tobytes()
        out.append(bytes(data))
    return out


def _fuzz(tmp_path, per_format: int) -> None:
    rng = np.random.default_rng(20261212)
    paths = []
    for suffix, seed in _seeds(tmp_path).items():
        for i, data in enumerate(_mutants(seed, per_format, rng)):
            p = tmp_path / f"m{i:04d}.{suffix}"
            p.write_bytes(data)
            paths.append(str(p))
    run = subprocess.run([sys.executable, "-c", CHILD, *paths], capture_output=True, text=True,
                         timeout=600)  # fmt: skip
    assert run.returncode == 0, f"child died with {run.returncode}: {run.stderr[-2000:]}"
    results = json.loads(run.stdout.strip().splitlines()[-1])
    assert results["bad"] == []
    assert results["ok"] + results["error"] == len(paths)
    assert results["error"] > 0


def test_fuzz_quick(tmp_path):
    _fuzz(tmp_path, 40)


@pytest.mark.slow
def test_fuzz_full(tmp_path):
    _fuzz(tmp_path, 300)


def test_decompression_bomb_refused_before_allocation(tmp_path):
    """A PNG of compressed zeros that claims 20000 x 20000 pixels (1.2 GB decoded).

    The refusal comes from the header, before any row is inflated, so the 1.2 MB of IDAT
    only has to look plausible (OpenImageIO itself refuses claims far beyond the file size)."""
    import struct
    import zlib

    from specsource.errors import ImageError
    from specsource.imaging.decode import read_image

    w = h = 20000
    idat = zlib.compress(b"\x00" + bytes(w * 3)) + bytes(1_200_000)

    def chunk(kind, data):
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    path = tmp_path / "bomb.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", idat) + chunk(b"IEND", b""))  # fmt: skip
    with pytest.raises(ImageError, match=r"over the pixel budget .* refused before decoding"):
        read_image(path, max_pixels=50_000_000)
