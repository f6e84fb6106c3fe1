"""Benchmark scale-out: frames of a 1080p HDR video, and one giant frame in range tasks.

Two cases, each run in-process (``--scheduler threads``) and on a local Dask cluster
(``local:N``), checked byte for byte against each other:

* ``video``: the first ``--frames`` frames of a synthetic 1920 × 1080 HDR10 video (HEVC
  10-bit, PQ, BT.2020; written with PyAV into a temporary folder), ``--video-rays`` rays
  each, one Zemax ``.sdf`` a frame;
* ``giant``: one frame (the video's first) of ``--giant-rays`` rays (10⁸; ``--quick``: 10⁷)
  split into range tasks of ``--task-rays``.

It also measures the per-task overhead of the cluster (a round trip of an empty task) and
of a range task (the same frame in small and in large ranges).  Times are wall times; the
machine may be shared: compare the ratios of one run.

Usage::

    python benchmarks/bench_scale.py                 # 8 1080p frames × 2·10⁶ rays, 10⁸-ray frame, local:2
    python benchmarks/bench_scale.py --quick         # 8 640×360 frames × 2·10⁵ rays, 10⁷-ray frame
    python benchmarks/bench_scale.py --workers 4 --json out.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def write_video(path: Path, frames: int, width: int = 1920, height: int = 1080) -> Path:
    """A synthetic HDR10 video: a moving gradient with bright patches, lossless HEVC."""
    import av

    container = av.open(str(path), "w")
    stream = container.add_stream("libx265", rate=24)
    stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p10le"
    stream.options = {"preset": "ultrafast", "x265-params": "log-level=none:lossless=1"}
    cc = stream.codec_context
    cc.color_primaries, cc.color_trc, cc.colorspace, cc.color_range = 9, 16, 9, 1
    from av.video.reformatter import ColorRange, Colorspace

    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    s = width / 1920
    for i in range(frames):
        rgb = np.empty((height, width, 3), np.float32)
        rgb[..., 0] = 0.3 + 0.2 * np.sin((x + 40 * i) / 200.0)
        rgb[..., 1] = 0.25 + 0.2 * (y / height)
        rgb[..., 2] = 0.2 + 0.1 * np.cos(x / 300.0)
        p = int(300 * s) + int(20 * s) * i
        rgb[int(200 * s) : int(400 * s), p : p + int(200 * s)] = 0.75  # a bright patch (PQ ~0.75)
        code = np.round(np.clip(rgb, 0, 1) * 65535).astype(np.uint16)
        frame = av.VideoFrame.from_ndarray(code, format="rgb48le").reformat(
            format="yuv420p10le", dst_colorspace=Colorspace.BT2020, dst_color_range=ColorRange.MPEG
        )
        frame.pts = i
        for packet in stream.encode(frame):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    return path


def _sha(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 24):
            h.update(block)
    return h.hexdigest()


def _timed(fn: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="smaller ray counts (CI smoke)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster worker processes")
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument(
        "--size", default=None, help="video frame size WxH (default 1920x1080; --quick 640x360)"
    )
    ap.add_argument("--video-rays", type=float, default=None)
    ap.add_argument("--giant-rays", type=float, default=None)
    ap.add_argument("--task-rays", type=float, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    video_rays = int(args.video_rays or (2e5 if args.quick else 2e6))
    giant_rays = int(args.giant_rays or (1e7 if args.quick else 1e8))
    task_rays = int(args.task_rays or (1e6 if args.quick else 1e7))
    width, height = (
        int(v) for v in (args.size or ("640x360" if args.quick else "1920x1080")).split("x")
    )

    import distributed

    from specsource.config import build_config
    from specsource.scale import FrameSpec, convert_frames, frame_specs

    results: dict[str, Any] = {
        "workers": args.workers,
        "quick": args.quick,
        "size": [width, height],
    }
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        d = Path(tmp)
        t, video = _timed(lambda: write_video(d / "hdr10.mov", args.frames, width, height))
        print(
            f"video: {args.frames} frames {width}x{height} HDR10 written in {t:.1f} s",
            file=sys.stderr,
        )
        cfg = build_config({"rays": video_rays, "seed": 1})
        big = build_config({"rays": giant_rays, "seed": 2})
        for sub in ("s", "p", "gs", "gp", "gq"):
            (d / sub).mkdir()
        t_serial, _ = _timed(
            lambda: convert_frames(frame_specs(video, d / "s" / "f.sdf", f"0:{args.frames}"), cfg)
        )
        t_giant_serial, _ = _timed(
            lambda: convert_frames([FrameSpec(video, d / "gs" / "g.sdf")], big)
        )

        with (
            distributed.LocalCluster(
                n_workers=args.workers,
                threads_per_worker=1,
                dashboard_address=None,
                silence_logs=40,
                env={"SPECSOURCE_THREADS": str(max(1, (os.cpu_count() or 1) // args.workers))},
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            # warm the workers (imports, numba caches) on a tiny conversion, as a long job would be
            convert_frames(
                [FrameSpec(video, d / "warm.sdf")], build_config({"rays": 1000}), scheduler=client
            )
            n = 200
            t_noop, _ = _timed(
                lambda: client.gather([client.submit(int, i, pure=False) for i in range(n)])
            )
            t_par, outs = _timed(
                lambda: convert_frames(
                    frame_specs(video, d / "p" / "f.sdf", f"0:{args.frames}"),
                    cfg,
                    scheduler=client,
                    task_rays=task_rays,
                )
            )
            tasks = sum(o.tasks for o in outs)
            t_giant_par, [g] = _timed(
                lambda: convert_frames(
                    [FrameSpec(video, d / "gp" / "g.sdf")],
                    big,
                    scheduler=client,
                    task_rays=task_rays,
                )
            )
            small = max(1, task_rays // 10)
            t_giant_small, [g2] = _timed(
                lambda: convert_frames(
                    [FrameSpec(video, d / "gq" / "g.sdf")], big, scheduler=client, task_rays=small
                )
            )
        same = all(
            _sha(d / "s" / f"f_{i:04d}.sdf") == _sha(d / "p" / f"f_{i:04d}.sdf")
            for i in range(args.frames)
        )
        giant_same = (
            _sha(d / "gs" / "g.sdf") == _sha(d / "gp" / "g.sdf") == _sha(d / "gq" / "g.sdf")
        )
        per_range = (t_giant_small - t_giant_par) / max(1, g2.tasks - g.tasks)
        results |= {
            "video": {
                "frames": args.frames,
                "rays_per_frame": video_rays,
                "serial_s": t_serial,
                "dask_s": t_par,
                "speedup": t_serial / t_par,
                "range_tasks": tasks,
                "identical": same,
            },
            "giant": {
                "rays": giant_rays,
                "task_rays": task_rays,
                "tasks": g.tasks,
                "serial_s": t_giant_serial,
                "dask_s": t_giant_par,
                "speedup": t_giant_serial / t_giant_par,
                "serial_rays_per_s": giant_rays / t_giant_serial,
                "dask_rays_per_s": giant_rays / t_giant_par,
                "small_tasks": g2.tasks,
                "small_tasks_s": t_giant_small,
                "identical": giant_same,
                "bytes": (d / "gp" / "g.sdf").stat().st_size,
            },
            "overhead": {"empty_task_ms": 1e3 * t_noop / n, "range_task_ms": 1e3 * per_range},
        }
    v, g_ = results["video"], results["giant"]
    print(
        f"video  {v['frames']} × {v['rays_per_frame']:.3g} rays: serial {v['serial_s']:.1f} s, local:{args.workers} "
        f"{v['dask_s']:.1f} s ({v['range_tasks']} range tasks) → ×{v['speedup']:.2f}; identical: {v['identical']}"
    )
    print(
        f"giant  {g_['rays']:.3g} rays: serial {g_['serial_s']:.1f} s ({g_['serial_rays_per_s'] / 1e6:.2f} M/s), "
        f"local:{args.workers} {g_['tasks']} tasks {g_['dask_s']:.1f} s ({g_['dask_rays_per_s'] / 1e6:.2f} M/s) "
        f"→ ×{g_['speedup']:.2f}; {g_['small_tasks']} tasks {g_['small_tasks_s']:.1f} s; identical: {g_['identical']}"
    )
    o = results["overhead"]
    print(
        f"overhead: empty task {o['empty_task_ms']:.1f} ms, range task {o['range_task_ms']:.1f} ms"
    )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0 if results["video"]["identical"] and results["giant"]["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
