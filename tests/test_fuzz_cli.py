"""The fuzz corpus of every input format, through the command line (docs/reliability.md).

Small generated fixtures — PNG, JPEG, GIF, BMP, TIFF (plain, LZW, 16-bit, float), OpenEXR
(multi-layer, tiled), Radiance HDR and video (MP4/MPEG-4, MKV/FFV1, written with PyAV) —
get seeded byte mutations (flips, truncations, duplicated chunks, overwritten header runs)
and each mutant goes through ``specsource convert`` (alternating modes and output formats,
small ray counts) and ``specsource info``, in process.  Every run must:

* exit 0, or print one clean ``specsource: error:`` line of at most 300 characters (no
  traceback, no ``internal error``);
* on failure leave nothing in the output folder (no ``*.tmp``, no partial output, no
  sidecar);
* on success write a file whose rays are finite with flux >= 0 (read back with
  :func:`specsource.read_rays`), and its sidecar.

The default run takes 54 mutants (3 a fixture, about 10 s), the ``slow`` run 450 (25 a
fixture, about 75 s).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

#: Channels of the multi-layer EXR fixture.
LAYERED = ("R", "G", "B", "diffuse.R", "diffuse.G", "diffuse.B")

#: Output suffixes the mutants are converted to, in turn.
OUTPUTS = (".npy", ".sdf", ".tm25ray", ".txt", ".ray")


def _pixels(h: int = 12, w: int = 16) -> np.ndarray:
    """A smooth gradient with a bright square: compresses like a picture, not like noise."""
    y, x = np.mgrid[0:h, 0:w]
    px = np.stack([x / (w - 1), y / (h - 1), 0.5 + 0.0 * x], axis=2)
    px[3:7, 4:9] = (0.9, 0.8, 0.2)
    return px.astype(np.float32)


def _pil(path: Path, **save: object) -> Path:
    from PIL import Image as PILImage

    mode = save.pop("mode", "RGB")
    img = PILImage.fromarray(np.rint(_pixels() * 255).astype(np.uint8))
    img.convert(str(mode)).save(path, **save)
    return path


def _oiio(path: Path, pixels: np.ndarray, fmt: str, channels: tuple[str, ...] = ("R", "G", "B"),
          tile: int = 0, compression: str | None = None) -> Path:  # fmt: skip
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = channels
    if tile:
        spec.tile_width = spec.tile_height = tile
    if compression:
        spec.attribute("compression", compression)
    out = oiio.ImageOutput.create(str(path))
    assert out is not None and out.open(str(path), spec), oiio.geterror()
    assert out.write_image(np.ascontiguousarray(pixels)), out.geterror()
    out.close()
    return path


def _video(path: Path, codec: str, pix_fmt: str) -> Path:
    import av

    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=10)
        stream.width, stream.height, stream.pix_fmt = 16, 16, pix_fmt
        for i in range(3):
            rgb = np.rint(_pixels(16, 16) * (200 - 40 * i)).astype(np.uint8)
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def _fixtures(d: Path) -> dict[str, Path]:
    px = _pixels()
    layered = np.concatenate([px, px[..., ::-1] * 2.0], axis=2)
    return {
        "png": _pil(d / "s.png"),
        "png-alpha": _pil(d / "sa.png", mode="RGBA"),
        "jpeg": _pil(d / "s.jpg", quality=90),
        "gif": _pil(d / "s.gif", mode="P"),
        "bmp": _pil(d / "s.bmp"),
        "tiff": _pil(d / "s.tif"),
        "tiff-lzw": _pil(d / "lzw.tif", compression="tiff_lzw"),
        "tiff-16": _oiio(d / "s16.tif", np.rint(px * 65535).astype(np.uint16), "uint16"),
        "tiff-float": _oiio(d / "sf.tif", px * 4.0, "float"),
        "exr": _oiio(d / "s.exr", px, "half"),
        "exr-layers": _oiio(d / "layers.exr", layered, "half", LAYERED),
        "exr-tiled": _oiio(d / "tiled.exr", px * 3.0, "float", tile=8, compression="zip"),
        "hdr": _oiio(d / "s.hdr", px * 8.0, "float"),
        "mp4": _video(d / "s.mp4", "mpeg4", "yuv420p"),
        "mkv": _video(d / "s.mkv", "ffv1", "yuv444p"),
        "mov": _video(d / "s.mov", "mjpeg", "yuvj444p"),
        "tiff-page": _oiio(d / "p.tif", px, "float", compression="lzw"),
        "exr-zip-float": _oiio(d / "z.exr", px * 0.5, "float", compression="piz"),
    }


def _mutant(data: bytes, rng: np.random.Generator) -> bytes:
    """One seeded mutation: flips, a truncation, a duplicated chunk or a header overwrite."""
    out = bytearray(data)
    kind = int(rng.integers(0, 4))
    if kind == 0:  # flip bytes
        for _ in range(int(rng.integers(1, 9))):
            out[int(rng.integers(0, len(out)))] ^= int(rng.integers(1, 256))
    elif kind == 1:  # truncate
        out = out[: int(rng.integers(1, len(out)))]
    elif kind == 2:  # duplicate a chunk somewhere else
        a = int(rng.integers(0, len(out)))
        b = min(len(out), a + int(rng.integers(1, 257)))
        at = int(rng.integers(0, len(out)))
        out[at:at] = out[a:b]
    else:  # overwrite a run in the header area
        at = int(rng.integers(0, min(len(out), 256)))
        out[at : at + 8] = rng.integers(0, 256, 8).astype(np.uint8).tobytes()
    return bytes(out)


def _one_line_error(err: str) -> None:
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("specsource: error: ")]
    assert len(errors) == 1, err
    assert len(errors[0]) <= 300, errors[0]
    assert "internal error" not in errors[0], errors[0]


def _check_convert(cli, image: Path, out_dir: Path, i: int) -> str:
    from specsource import read_rays

    out = out_dir / f"o{OUTPUTS[i % len(OUTPUTS)]}"
    mode = ["--rays", "150"] if i % 2 == 0 else ["--mode", "rgb3", "--rays-per-pixel", "1"]
    r = cli("convert", image, "-o", out, "--seed", i, *mode)
    if r.code != 0:
        assert r.code in (1, 2), (r.code, r.err)
        _one_line_error(r.err)
        assert sorted(p.name for p in out_dir.iterdir()) == [], r.err  # nothing left behind
        return "error"
    assert "Traceback" not in r.err
    assert sorted(p.name for p in out_dir.iterdir()) == sorted([out.name, out.name + ".json"])
    rays = read_rays(out)
    for name in ("x_mm", "y_mm", "z_mm", "l", "m", "n", "flux", "wavelength_nm"):
        assert np.isfinite(getattr(rays, name)).all(), name
    assert (rays.flux >= 0).all()
    for p in out_dir.iterdir():
        p.unlink()
    return "ok"


def _check_info(cli, image: Path) -> str:
    r = cli("info", image)
    if r.code != 0:
        assert r.code in (1, 2), (r.code, r.err)
        _one_line_error(r.err)
        return "error"
    assert "Traceback" not in r.err
    return "ok"


@pytest.fixture
def small_budget(monkeypatch):
    """Mutated headers may claim huge images: decode with a small pixel budget."""
    import specsource.imaging.decode as decode

    budget = functools.partial(decode.read_image, max_pixels=1 << 18, max_bytes=1 << 24)
    monkeypatch.setattr(decode, "read_image", budget)


def _fuzz(cli, tmp_path: Path, per_fixture: int) -> dict[str, int]:
    (tmp_path / "seed").mkdir()
    fixtures = _fixtures(tmp_path / "seed")
    rng = np.random.default_rng(20261213)
    mutants, out_dir = tmp_path / "mutants", tmp_path / "out"
    mutants.mkdir()
    out_dir.mkdir()
    tally: dict[str, int] = {"ok": 0, "error": 0, "info ok": 0, "info error": 0}
    i = 0
    for name, path in fixtures.items():
        data = path.read_bytes()
        for k in range(per_fixture):
            image = mutants / f"{name}-{k:03d}{path.suffix}"
            image.write_bytes(_mutant(data, rng))
            tally[_check_convert(cli, image, out_dir, i)] += 1
            tally["info " + _check_info(cli, image)] += 1
            i += 1
    return tally


def test_fixtures_convert_cleanly(cli, tmp_path):
    """The unmutated fixtures are valid inputs (the corpus starts from them); modes alternate."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    for i, path in enumerate(_fixtures(tmp_path).values()):
        assert _check_convert(cli, path, out_dir, i) == "ok", path


@pytest.mark.usefixtures("small_budget")
def test_fuzz_corpus_quick(cli, tmp_path):
    tally = _fuzz(cli, tmp_path, 1)
    assert sum(tally.values()) == 2 * 1 * 18
    assert tally["ok"] > 0 and tally["error"] > 0


@pytest.mark.slow
@pytest.mark.usefixtures("small_budget")
def test_fuzz_corpus_full(cli, tmp_path):
    tally = _fuzz(cli, tmp_path, 25)
    assert tally["ok"] > 0 and tally["error"] > 0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="libpng prints 'libpng error: ...' on file descriptor 2 itself (OpenImageIO's PNG "
    "reader), before specsource's one line; the in-process corpus cannot see it",
)
def test_corrupt_png_prints_one_line_at_the_file_descriptor_level(tmp_path):
    import os
    import subprocess
    import sys

    data = bytearray(_pil(tmp_path / "s.png").read_bytes())
    data[40] ^= 0xFF  # inside IDAT: zlib data check fails
    bad = tmp_path / "bad.png"
    bad.write_bytes(bytes(data))
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run(
        [sys.executable, "-m", "specsource", "convert", str(bad), "-o", str(tmp_path / "o.npy")],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 1
    assert [line.split(":")[0] for line in run.stderr.splitlines()] == ["specsource"], run.stderr
