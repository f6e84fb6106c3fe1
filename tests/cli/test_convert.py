"""``specsource convert``: end to end, determinism, and bad input (exit code, message, no output)."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from specsource.formats import read_rays, read_sidecar
from specsource.imaging import read_image
from specsource.sampling.rgb3 import rays_per_channel


def write_png(path: Path, pixels: np.ndarray) -> Path:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


@pytest.fixture
def small_png(tmp_path) -> Path:
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, (20, 30, 3)).astype(np.uint8)
    pixels[0, 0] = 0
    return write_png(tmp_path / "small.png", pixels)


@pytest.mark.parametrize(
    ("suffix", "fmt"), [(".txt", "tracepro"), (".sdf", "zemax"), (".dat", "zemax"), (".npy", "npy")]
)
def test_convert_writes_every_format(cli, small_png, tmp_path, suffix, fmt):
    out = tmp_path / f"rays{suffix}"
    args = [
        "convert",
        small_png,
        "-o",
        out,
        "--mode",
        "rgb3",
        "--rays-per-pixel",
        "5",
        "--seed",
        "3",
        "--json",
    ]
    r = cli(*args)
    if suffix == ".dat":
        # Flux-only Zemax files drop the per-ray wavelength: the writer warns about it, and
        # the command line prints the warning as one "warning: ..." line.
        lines = [line for line in r.err.splitlines() if "wavelength" in line]
        assert lines and all(line.startswith("warning: ") for line in lines), r.err
    assert r.code == 0, r.err
    report = json.loads(r.out)
    assert report["format"] == fmt
    code = read_image(small_png).code_values_8bit()
    assert report["n_rays"] == int(rays_per_channel(code, 5).sum())
    rays = read_rays(out)
    assert len(rays) == report["n_rays"]
    assert rays.total_flux() == pytest.approx(report["total_flux"], rel=1e-6)
    side = read_sidecar(out)
    assert side["seed"] == 3 and side["mode"] == "rgb3" and side["image"]["width"] == 30
    assert side["options"]["scene-width"] == 3000 and side["options"]["scene-height"] == 2000
    assert side["n_rays"] == report["n_rays"]


@pytest.mark.parametrize(
    "mode",
    [["--mode", "rgb3"], ["--bands", "8"], pytest.param(["--continuous"], marks=pytest.mark.slow)],
)
def test_same_seed_gives_byte_identical_files_whatever_the_chunk_size(
    cli, small_png, tmp_path, mode
):
    for suffix in (".sdf", ".txt", ".npy"):
        a, b, c = (tmp_path / f"{name}{suffix}" for name in "abc")
        assert (
            cli(
                "convert", small_png, "-o", a, "--seed", "7", "--rays-per-pixel", "9", "-q", *mode
            ).code
            == 0
        )
        assert (
            cli(
                "convert",
                small_png,
                "-o",
                b,
                "--seed",
                "7",
                "--rays-per-pixel",
                "9",
                "--chunk-rays",
                "101",
                "-q",
                *mode,
            ).code
            == 0
        )
        assert (
            cli(
                "convert", small_png, "-o", c, "--seed", "8", "--rays-per-pixel", "9", "-q", *mode
            ).code
            == 0
        )
        assert a.read_bytes() == b.read_bytes()
        assert a.read_bytes() != c.read_bytes()


def test_config_file_and_options_precedence(cli, small_png, tmp_path):
    cfg = tmp_path / "job.toml"
    cfg.write_text('mode = "rgb3"\nrays-per-pixel = 2\nseed = 5\nscene-width = 600\n')
    out = tmp_path / "a.npy"
    assert (
        cli("convert", small_png, "-o", out, "--config", cfg, "--rays-per-pixel", "4", "-q").code
        == 0
    )
    side = read_sidecar(out)
    assert side["options"]["rays-per-pixel"] == 4  # the command line wins
    assert side["seed"] == 5 and side["options"]["scene-width"] == 600
    assert side["options"]["scene-height"] == 400  # square pixels from the 30 x 20 image


def test_manual_walkthrough_counts(cli, example_png, example_toml, example_code, tmp_path):
    out = tmp_path / "TestBitmapOneRayPerPixel.txt"
    r = cli("convert", example_png, "-o", out, "--config", example_toml, "--json")
    assert r.code == 0, r.err
    n = json.loads(r.out)["n_rays"]
    assert n <= 45_000 and n == np.count_nonzero(example_code)
    text = out.read_text().splitlines()
    assert len(text) == 8 + n


def bad_images(tmp_path: Path, good: Path) -> dict[str, Path]:
    def png_chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    huge = b"\x89PNG\r\n\x1a\n" + png_chunk(
        b"IHDR", struct.pack(">IIBBBBB", 100_000, 100_000, 8, 2, 0, 0, 0)
    )
    huge += png_chunk(b"IDAT", zlib.compress(b"\x00" * 1000)) + png_chunk(b"IEND", b"")
    blob = good.read_bytes()
    files = {
        "zero-byte": (tmp_path / "empty.png", b""),
        "truncated": (tmp_path / "truncated.png", blob[: len(blob) // 2]),
        "random": (tmp_path / "random.jpg", np.random.default_rng(1).bytes(5000)),
        "huge": (tmp_path / "huge.png", huge),
    }
    for path, data in files.values():
        path.write_bytes(data)
    return {k: p for k, (p, _) in files.items()}


@pytest.mark.parametrize("case", ["zero-byte", "truncated", "random", "huge"])
def test_bad_images_exit_1_with_one_line_and_no_output(cli, small_png, tmp_path, case):
    bad = bad_images(tmp_path, small_png)[case]
    out = tmp_path / "out.sdf"
    r = cli("convert", bad, "-o", out)
    assert r.code == 1
    lines = r.err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"specsource: error: {bad}: ")
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["small.png", *[p.name for p in bad_images(tmp_path, small_png).values()]]
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--target", "rectangle", "--target-radius", "5"],
            "--target-radius: applies to --target circle only",
        ),
        (
            ["--target", "rectangle", "--target-width", "5"],
            "--target-height: required with --target rectangle (mm)",
        ),
        (
            ["--scene-up", "0,0,1"],
            "--scene-up: up vector (0.0, 0.0, 1.0) is parallel to --scene-normal",
        ),
        (["--scene-width", "-3"], "--scene-width: expected a positive number, got -3.0"),
        (
            ["--mode", "rgb3", "--wavelengths-nm", "611,549"],
            "--wavelengths-nm: expected three comma-separated numbers",
        ),
        (["--format", "speos"], "--format: unknown format 'speos'"),
        (
            ["--target-center", "0,0,-10000"],
            "--target-center: the target straddles or touches the scene plane",
        ),
        (["--mode", "cmyk"], "--mode: expected one of spectral, rgb3, got 'cmyk'"),
        (
            ["--mode", "rgb3", "--bands", "8"],
            "--bands: applies to --mode spectral only (this job is --mode rgb3)",
        ),
        (
            ["--weights", "1,1,1"],
            "--weights: applies to --mode rgb3 only (this job is --mode spectral)",
        ),
        (["--method", "magic"], "method: unknown upsampling method 'magic'"),
    ],
)
def test_bad_options_exit_2_naming_the_option(cli, small_png, tmp_path, args, message):
    out = tmp_path / "out.sdf"
    r = cli("convert", small_png, "-o", out, *args)
    assert r.code == 2, r.err
    assert r.err.strip().startswith(f"specsource: error: {message}"), r.err
    assert len(r.err.strip().splitlines()) == 1
    assert not out.exists()


def test_unknown_output_suffix_and_missing_directory(cli, small_png, tmp_path):
    r = cli("convert", small_png, "-o", tmp_path / "rays.xyz")
    assert r.code == 2 and "--format" in r.err and "rays.xyz" in r.err
    r = cli("convert", small_png, "-o", tmp_path / "nowhere" / "rays.sdf")
    assert r.code == 2 and "does not exist" in r.err


def test_usage_errors_exit_2(cli, small_png):
    assert cli("convert", small_png).code == 2  # no -o
    r = cli("convert", small_png, "-o", "x.sdf", "--no-such-option")
    assert r.code == 2 and r.err.startswith("specsource: error: No such option")


def test_help_runs_in_a_fresh_process_quickly():
    import subprocess
    import sys
    import time

    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "specsource.cli.main", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0
    assert "convert" in proc.stdout and "inspect" in proc.stdout
    assert time.perf_counter() - start < 10  # generous: a sanity bound, not a benchmark
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, specsource; print(sorted(m for m in ('numpy', 'colour', 'OpenImageIO') if m in sys.modules))",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert proc.stdout.strip() == "[]"  # import specsource stays light


@pytest.mark.parametrize("suffix", [".tm25ray", ".ray"])
def test_convert_to_tm25_and_lighttools(cli, small_png, tmp_path, suffix):
    out = tmp_path / f"rays{suffix}"
    r = cli(
        "convert",
        small_png,
        "-o",
        out,
        "--mode",
        "rgb3",
        "--rays-per-pixel",
        "3",
        "--seed",
        "1",
        "--json",
    )
    assert r.code == 0, r.err
    rays = read_rays(out)
    assert len(rays) == json.loads(r.out)["n_rays"]
    np.testing.assert_array_equal(np.unique(rays.wavelength_nm), np.float32([464, 549, 611]))
    if suffix == ".tm25ray":
        raw = out.read_bytes()
        text = raw[288 : 288 + 9 * 4000].decode("utf-32-le")
        assert str(small_png) in text and '"rays-per-pixel":3' in text.replace(" ", "")
