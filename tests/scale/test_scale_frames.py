"""Frames on a cluster from the command line: a video and an EXR sequence with
``--scheduler local:2`` equal the serial conversion frame by frame; a scheduler and workers
started as users start them (``dask scheduler``, ``dask worker``)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest
from scalekit import leftovers, no_dask_env, sha

pytest.importorskip("distributed")

ARGS = ["--rays", "3000", "--seed", "11", "--chunk-rays", "250"]


@pytest.mark.slow
def test_video_frames_on_local2_equal_the_serial_files(cli, video, tmp_path):
    (tmp_path / "serial").mkdir()
    (tmp_path / "dask").mkdir()
    r = cli("convert", video, "-o", tmp_path / "serial" / "v.sdf", "--frames", "0:6", *ARGS, "-q")
    assert r.code == 0, r.err
    r = cli("convert", video, "-o", tmp_path / "dask" / "v.sdf", "--frames", "0:6", *ARGS,
            "--scheduler", "local:2", "--task-rays", "1000", "--json")  # fmt: skip
    assert r.code == 0, r.err
    rows = json.loads(r.out)
    assert [row["frame"] for row in rows] == list(range(6))
    assert all(row["tasks"] >= 3 for row in rows)
    names = [f"v_{i:04d}.sdf" for i in range(6)]
    assert sorted(p.name for p in (tmp_path / "dask").iterdir() if p.suffix == ".sdf") == names
    for name in names:
        assert sha(tmp_path / "dask" / name) == sha(tmp_path / "serial" / name)
    assert len({sha(tmp_path / "dask" / n) for n in names}) == 6
    assert not leftovers(tmp_path / "dask")


@pytest.mark.slow
def test_exr_sequence_on_local2_equals_the_serial_files(cli, exr_sequence, tmp_path):
    for sub in ("serial", "dask", "glob"):
        (tmp_path / sub).mkdir()
    pattern = exr_sequence / "render.%04d.exr"
    r = cli(
        "convert", pattern, "-o", tmp_path / "serial" / "r.tm25ray", *ARGS, "--bands", "6", "-q"
    )
    assert r.code == 0, r.err
    r = cli("convert", pattern, "-o", tmp_path / "dask" / "r.tm25ray", *ARGS, "--bands", "6",
            "--scheduler", "local:2", "--task-rays", "1000", "-q")  # fmt: skip
    assert r.code == 0, r.err
    names = [f"r_{n}.tm25ray" for n in range(1001, 1006)]
    for name in names:
        assert sha(tmp_path / "dask" / name) == sha(tmp_path / "serial" / name)
    # a quoted glob: frames numbered by position, the first two selected by --frames
    r = cli("convert", exr_sequence / "*.exr", "-o", tmp_path / "glob" / "g_%04d.tm25ray", *ARGS,
            "--bands", "6", "--frames", ":2", "-q")  # fmt: skip
    assert r.code == 0, r.err
    assert sorted(p.name for p in (tmp_path / "glob").iterdir() if p.suffix == ".tm25ray") == [
        "g_0000.tm25ray", "g_0001.tm25ray"
    ]  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_a_scheduler_and_workers_started_as_users_start_them(cli, example_png, tmp_path):
    port = _free_port()
    env = no_dask_env()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--dashboard-address",
                f"127.0.0.1:{_free_port()}",
                "--no-show",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "distributed.cli.dask_worker",
                        address,
                        "--nthreads",
                        "1",
                        "--nworkers",
                        "1",
                        "--no-dashboard",
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        import distributed

        deadline = time.monotonic() + 60
        while True:
            try:
                with distributed.Client(address, timeout="5s") as c:
                    c.wait_for_workers(2, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        args = ["convert", example_png, "--rays", "8000", "--seed", "3", "--chunk-rays", "250"]
        r = cli(*args, "-o", tmp_path / "serial.ray", "-q")
        assert r.code == 0, r.err
        r = cli(
            *args,
            "-o",
            tmp_path / "dask.ray",
            "--scheduler",
            address,
            "--task-rays",
            "1000",
            "--json",
        )
        assert r.code == 0, r.err
        assert json.loads(r.out)["tasks"] == 8
        assert sha(tmp_path / "dask.ray") == sha(tmp_path / "serial.ray")
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
