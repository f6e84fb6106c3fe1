"""``convert`` on videos and animations: --frame, --time and --frames A:B (one file per frame)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from specsource.formats import read_rays, read_sidecar

W, H, FRAMES = 32, 16, 5


@pytest.fixture(scope="module")
def video(tmp_path_factory) -> Path:
    """An 8-bit H.264 clip at 24 fps whose red level rises frame by frame."""
    av = pytest.importorskip("av")
    path = tmp_path_factory.mktemp("clip") / "clip.mp4"
    container = av.open(str(path), "w")
    stream = container.add_stream("libx264", rate=24)
    stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
    stream.options = {"qp": "0", "preset": "ultrafast"}
    for i in range(FRAMES):
        rgb = np.zeros((H, W, 3), np.uint8)
        rgb[..., 0] = 40 + 40 * i
        rgb[..., 1] = 128
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format="yuv420p")
        frame.pts = i
        for packet in stream.encode(frame):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    return path


def red_rays(path: Path) -> int:
    rays = read_rays(path)
    return int(np.count_nonzero(rays.wavelength_nm == np.float32(611)))


def test_frames_range_writes_one_file_per_frame(cli, video, tmp_path):
    out = tmp_path / "clip.sdf"
    r = cli(
        "convert",
        video,
        "-o",
        out,
        "--frames",
        "1:4",
        "--mode",
        "rgb3",
        "--rays-per-pixel",
        "20",
        "--seed",
        "3",
        "--json",
    )
    assert r.code == 0, r.err
    reports = json.loads(r.out)
    assert [rep["frame"] for rep in reports] == [1, 2, 3]
    names = sorted(p.name for p in tmp_path.glob("clip_*.sdf"))
    assert names == ["clip_0001.sdf", "clip_0002.sdf", "clip_0003.sdf"]
    assert not out.exists()
    # The red level rises by 40 code values a frame: so do the red ray counts.
    reds = [red_rays(tmp_path / n) for n in names]
    assert reds[0] < reds[1] < reds[2]
    assert read_sidecar(tmp_path / "clip_0002.sdf")["image"]["frame"] == 2
    # Frames have their own random streams: the same seed does not repeat positions.
    a, b = read_rays(tmp_path / names[0]), read_rays(tmp_path / names[1])
    assert not np.array_equal(a.x_mm[:100], b.x_mm[:100])


def test_single_frame_by_index_and_time(cli, video, tmp_path):
    by_index, by_time = tmp_path / "i.npy", tmp_path / "t.npy"
    assert (
        cli(
            "convert", video, "-o", by_index, "--frame", "2", "--seed", "1", "-q", "--mode", "rgb3"
        ).code
        == 0
    )
    assert (
        cli(
            "convert",
            video,
            "-o",
            by_time,
            "--time",
            str(2.2 / 24),
            "--seed",
            "1",
            "-q",
            "--mode",
            "rgb3",
        ).code
        == 0
    )
    assert by_index.read_bytes() == by_time.read_bytes()


def test_bad_frame_range(cli, video, tmp_path):
    r = cli("convert", video, "-o", tmp_path / "x.sdf", "--frames", "7:9")
    assert r.code == 2
    assert r.err.startswith("specsource: error: --frames")
    assert list(tmp_path.iterdir()) == []
