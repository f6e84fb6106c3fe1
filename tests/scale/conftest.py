"""Fixtures of the scale-out tests: one small Dask cluster for the session, small inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scalekit import H, W, write_exr


@pytest.fixture(autouse=True)
def _fixed_date(monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")  # TM-25 headers carry a date


@pytest.fixture(scope="session")
def client():
    """A two-worker local cluster shared by the tests (worker processes, as ``local:2``)."""
    import distributed

    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
        silence_logs=50,
        env={"SPECSOURCE_THREADS": "1"},
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture
def exr_sequence(tmp_path) -> Path:
    """``seq/render.1001.exr`` … ``render.1005.exr``: five frames of a printf sequence."""
    d = tmp_path / "seq"
    d.mkdir()
    for i in range(5):
        write_exr(d / f"render.{1001 + i:04d}.exr", 0.5 + 0.25 * i)
    return d


@pytest.fixture(scope="session")
def video(tmp_path_factory) -> Path:
    """A 6-frame 8-bit H.264 video (lossless), a different flat colour each frame."""
    av = pytest.importorskip("av")
    from av.video.reformatter import ColorRange, Colorspace

    path = tmp_path_factory.mktemp("video") / "six.mp4"
    container = av.open(str(path), "w")
    stream = container.add_stream("libx264", rate=24)
    stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
    stream.options = {"qp": "0", "preset": "ultrafast"}
    cc = stream.codec_context
    cc.color_primaries, cc.color_trc, cc.colorspace, cc.color_range = 1, 1, 1, 1
    for i in range(6):
        rgb = np.empty((H, W, 3), np.uint16)
        rgb[:] = np.round(np.array([0.1 + 0.12 * i, 0.5, 0.25]) * 65535).astype(np.uint16)
        rgb[:, : W // 2, 1] = 20000  # some structure
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb48le").reformat(
            format="yuv420p", dst_colorspace=Colorspace.ITU709, dst_color_range=ColorRange.MPEG
        )
        frame.pts = i
        for packet in stream.encode(frame):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    return path
