"""``specsource info IMAGE --json``: the keys of issue 3 and their values on generated files."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from specsource.cli.main import main
from specsource.colourspace import icc
from specsource.colourspace import spaces as sp
from specsource.report.image import INFO_KEYS, image_info


def _png(path, pixels: np.ndarray, chunks=()) -> None:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    h, w, c = pixels.shape
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))
    body = chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, {3: 2, 4: 6}[c], 0, 0, 0))
    body += b"".join(chunk(k, d) for k, d in chunks)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + body + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


def _run(capsys, *args: str) -> tuple[int, dict | str, str]:
    with pytest.raises(SystemExit) as info:
        main(["info", *args])
    out, err = capsys.readouterr()
    code = info.value.code
    return code, (json.loads(out) if "--json" in args and code == 0 else out), err


def _as_printed(info: dict) -> dict:
    """``info`` through JSON, as ``--json`` prints it."""
    return json.loads(
        json.dumps(info, default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v))
    )


def test_json_is_image_info_for_adobe_rgb_png(tmp_path, capsys):
    """The values themselves are tested on the library (tests/report/test_image_info.py)."""
    s = sp.lookup_space("Adobe RGB (1998)")
    profile = icc.build_profile(s.primaries, s.white, s.transfer, description="Adobe RGB (1998)")
    px = np.zeros((3, 4, 3), np.uint8)
    px[0, 0] = (255, 255, 255)
    px[1, 1] = (0, 255, 0)  # Adobe green: outside sRGB
    path = tmp_path / "adobe.png"
    _png(path, px, [(b"iCCP", b"adobe\x00\x00" + zlib.compress(profile))])
    code, info, err = _run(capsys, str(path), "--json")
    assert code == 0, err
    assert list(info)[: len(INFO_KEYS)] == list(INFO_KEYS)
    assert (info["colourspace"], info["rule"], info["negative_pixels"]) == (
        "Adobe RGB (1998)",
        "icc",
        1,
    )
    assert info == _as_printed(image_info(path))


def test_options_reach_image_info(tmp_path, capsys):
    path = tmp_path / "p.png"
    _png(path, np.full((2, 2, 3), 200, np.uint8), [(b"sRGB", b"\x00")])
    code, info, err = _run(capsys, str(path), "--json", "--working-space", "Rec.2020",
                           "--exposure", "1", "--white-luminance", "250", "--gamut", "keep")  # fmt: skip
    assert code == 0, err
    assert (info["working_space"], info["exposure_ev"], info["white_luminance_cd_m2"]) == (
        "Rec.2020", 1.0, 250.0)  # fmt: skip
    assert info == _as_printed(
        image_info(path, working_space="Rec.2020", exposure=1, white_luminance=250, gamut="keep")
    )


def test_assumed_and_working_space_option(tmp_path, capsys):
    path = tmp_path / "plain.png"
    _png(path, np.full((2, 2, 3), 128, np.uint8))
    code, info, _ = _run(capsys, str(path), "--json", "--working-space", "ACEScg")
    assert code == 0
    assert (info["colourspace"], info["rule"], info["assumed"], info["working_space"]) == (
        "sRGB", "assumed", True, "ACEScg")  # fmt: skip
    assert info["warnings"][0].startswith("colour space assumed: sRGB")


def test_nan_counted_in_exr(tmp_path, capsys):
    import OpenImageIO as oiio

    px = np.ones((2, 3, 3), np.float32)
    px[0, 0, 0] = np.nan
    path = tmp_path / "nan.exr"
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(3, 2, 3, "half"))
    out.write_image(px)
    out.close()
    code, info, _ = _run(capsys, str(path), "--json")
    assert code == 0 and info["nan_pixels"] == 1 and info["rule"] == "assumed"
    assert info["colourspace"] == "Linear sRGB" and info["bit_depth"] == 16
    code, _, err = _run(capsys, str(path), "--nan", "error")
    assert code == 1
    assert err == (
        f"specsource: error: {path}: 1 pixel holds NaN or Inf (first at row 0, "
        "column 0); pass --nan zero to set them to 0\n"
    )


def test_bad_option_is_a_usage_error(tmp_path, capsys):
    path = tmp_path / "p.png"
    _png(path, np.zeros((1, 1, 3), np.uint8))
    code, _, err = _run(capsys, str(path), "--colourspace", "nonsense-space")
    assert code == 2
    assert err.startswith("specsource: error: --colourspace: unknown colour space 'nonsense-space'")
    assert err.count("\n") == 1


def test_text_output(tmp_path, capsys):
    path = tmp_path / "p.png"
    _png(path, np.zeros((1, 1, 3), np.uint8), [(b"sRGB", b"\x00")])
    code, out, _ = _run(capsys, str(path))
    assert code == 0
    lines = dict(line.split(None, 1) for line in out.splitlines())
    assert lines["colourspace"] == "sRGB" and lines["rule"] == "srgb"


def test_upsampling_report_only_when_asked(tmp_path, capsys):
    px = np.zeros((2, 3, 3), np.uint8)
    px[0, 0], px[1, 2] = (255, 0, 0), (30, 200, 90)
    path = tmp_path / "u.png"
    _png(path, px, [(b"sRGB", b"\x00")])
    code, info, _ = _run(capsys, str(path), "--json")
    assert code == 0 and "upsampling" not in info
    code, info, err = _run(capsys, str(path), "--json", "--upsampling")
    assert code == 0, err
    u = info["upsampling"]
    assert (u["method"], u["colourspace"], u["mode"]) == ("jakob2019", "sRGB", "emission")
    assert u["pixels"] == 6
    assert u["unreachable_pixels"] == 0 and 0 <= u["worst_delta_E"] < 0.01
    assert u["delta_E_threshold"] == 1.0
    code, out, _ = _run(capsys, str(path), "--upsampling")
    lines = dict(line.split(None, 1) for line in out.splitlines())
    assert lines["upsampling"].startswith(
        "jakob2019 emission in sRGB: 0 of 6 pixels unreachable (ΔE00 > 1), worst ΔE00 "
    )
