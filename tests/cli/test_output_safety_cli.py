"""Issue 13 from the command line: outputs that are refused, sidecars that are ignored."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from specsource.formats import check_sidecar, read_rays, read_sidecar, sidecar_path

RGB3 = ("--mode", "rgb3", "--rays-per-pixel", "3", "--seed", "1")


@pytest.fixture
def png(tmp_path: Path) -> Path:
    import OpenImageIO as oiio

    pixels = np.random.default_rng(0).integers(40, 256, (6, 8, 3)).astype(np.uint8)
    path = tmp_path / "same.png"
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(8, 6, 3, "uint8"))
    out.write_image(pixels)
    out.close()
    return path


def test_the_input_is_never_the_output(cli, png: Path) -> None:
    before = png.read_bytes()
    r = cli("convert", png, "-o", png, "--format", "zemax", *RGB3)
    assert r.code == 2
    assert r.err.strip().splitlines()[-1] == (
        f"specsource: error: --output: {png} is the input file {png}; expected a different "
        "output name"
    )
    assert png.read_bytes() == before
    assert sorted(p.name for p in png.parent.iterdir()) == ["same.png"]


def test_a_fifo_output_is_refused(cli, png: Path) -> None:
    fifo = png.parent / "pipe.sdf"
    os.mkfifo(fifo)
    r = cli("convert", png, "-o", fifo, *RGB3)
    assert r.code == 2
    assert "--output: " in r.err and "pipe.sdf is a FIFO (named pipe); expected a regular" in r.err
    assert sorted(p.name for p in png.parent.iterdir()) == ["pipe.sdf", "same.png"]


def test_a_json_named_ray_file_keeps_its_rays_and_its_record(cli, png: Path) -> None:
    out = png.parent / "out.json"
    r = cli("convert", png, "-o", out, "--format", "npy", *RGB3, "--json")
    assert r.code == 0, r.err
    report = json.loads(r.out)
    assert report["sidecar"] == str(png.parent / "out.json.json")
    assert len(read_rays(out)) == report["n_rays"]
    side = read_sidecar(out)
    assert side is not None and side["file"] == "out.json" and side["n_rays"] == report["n_rays"]


def test_inspect_notes_a_sidecar_of_another_file_and_honours_format(cli, png: Path) -> None:
    a, b = png.parent / "a.sdf", png.parent / "b.sdf"
    for out, seed in ((a, "1"), (b, "2")):
        assert cli("convert", png, "-o", out, "--mode", "rgb3", "--seed", seed).code == 0
    r = cli("inspect", a)
    assert r.code == 0 and "sidecar     yes" in r.out and r.err == ""
    os.replace(sidecar_path(b), sidecar_path(a))  # b's record beside a
    note = check_sidecar(a).note
    assert note is not None
    r = cli("inspect", a)
    assert r.code == 0, r.err
    assert "sidecar     ignored" in r.out
    assert r.err.strip() == f"note: {note}"
    r = cli("inspect", a, "--json")
    info = json.loads(r.out)
    assert info["sidecar"] is None and info["sidecar_note"] == note
    r = cli("inspect", a, "--format", "tracepro")
    assert r.code == 2
    assert r.err.strip() == (
        f"specsource: error: --format: {a} holds zemax rays by its content, not tracepro; "
        "expected a tracepro file (or leave --format out to read it as zemax)"
    )
    assert cli("inspect", a, "--format", "zemax").code == 0


def test_render_grid_source_ignores_a_mismatched_sidecar_with_a_note(cli, png: Path) -> None:
    rays = png.parent / "r.npy"
    assert cli("convert", png, "-o", rays, *RGB3).code == 0
    r = cli("render", rays, "-o", png.parent / "ok.png", "--grid", "source", "-q")
    assert r.code == 0, r.err
    record = json.loads(sidecar_path(rays).read_text())
    record["file_sha256"] = "0" * 64
    sidecar_path(rays).write_text(json.dumps(record))
    r = cli("render", rays, "-o", png.parent / "no.png", "--grid", "source", "-q")
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert lines[0] == f"note: {check_sidecar(rays).note}"
    assert "its SHA-256 does not match r.npy" in lines[0]
    assert lines[1].startswith(
        "specsource: error: --grid: source needs the ray file's JSON sidecar"
    )
