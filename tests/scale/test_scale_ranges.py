"""Range tasks on a Dask cluster: one frame split over workers equals the serial file, byte for
byte, in every format; worker deaths, unreadable frames and cancellation leave nothing partial."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import scalekit
from scalekit import (
    UNDERFLOW,
    UNDERFLOW_RAYS,
    UNDERFLOW_TASK_RAYS,
    KillOnce,
    dropped_note,
    inprocess_client,
    leftovers,
    sha,
    write_exr,
)

from specsource.config import build_config
from specsource.errors import SpecsourceError
from specsource.scale import FrameSpec, convert_frames

pytest.importorskip("distributed")

#: Every test here runs on a LocalCluster of 2 workers (seconds each): CI runs them with -m slow.
pytestmark = pytest.mark.slow

EXAMPLE = "data/examples/colorchecker.png"

#: output name → job options (small: ~8 000 rays, chunks of 250, ranges of 1 000 → ≥ 8 tasks)
CASES = {
    "continuous.sdf": {"rays": 8000, "seed": 4},
    "flux.dat": {"rays": 8000, "seed": 4},
    "bands.tm25ray": {"rays": 8000, "bands": 8, "seed": 5},
    "auto.ray": {"rays": 8000, "bands": "auto", "seed": 6, "sampler": "random"},
    "photometric.txt": {"rays": 8000, "seed": 8, "units": "photometric", "method": "mallett2019"},
    "reflectance.npy": {
        "rays-per-pixel": 2,
        "seed": 7,
        "interpretation": "reflectance",
        "downsample": 2,
    },
    "rgb3.txt": {"mode": "rgb3", "rays-per-pixel": 2, "seed": 3},
    "rgb3.sdf": {"mode": "rgb3", "rays-per-pixel": 2, "seed": 3},
}


def _record(path):
    data = json.loads(path.with_name(path.name + ".json").read_text())
    data.pop("created")
    data.pop("file")
    return data


@pytest.mark.filterwarnings("ignore::specsource.errors.SpecsourceWarning")
@pytest.mark.parametrize(
    "name",
    sorted(CASES),
)
def test_one_frame_in_eight_or_more_range_tasks_equals_the_serial_file(
    name, client, tmp_path, example_png
):
    cfg = build_config({**CASES[name], "chunk-rays": 250})
    serial, spread = tmp_path / f"s_{name}", tmp_path / f"p_{name}"
    [one] = convert_frames([FrameSpec(example_png, serial)], cfg)
    [many] = convert_frames([FrameSpec(example_png, spread)], cfg, scheduler=client, task_rays=1000)
    assert many.error is None and many.tasks >= 8
    assert sha(spread) == sha(serial)
    assert _record(spread) == _record(serial)  # the sidecar too (its binding and totals)
    assert (
        many.result.n_rays == one.result.n_rays and many.result.total_flux == one.result.total_flux
    )
    assert many.result.notes == one.result.notes
    assert not leftovers(tmp_path)


def test_a_killed_worker_is_replaced_and_the_bytes_do_not_change(client, tmp_path, example_png):
    import cloudpickle

    cloudpickle.register_pickle_by_value(scalekit)
    cfg = build_config({"rays": 8000, "bands": 8, "seed": 5, "chunk-rays": 250})
    marker = tmp_path / "killed"
    [ref] = convert_frames([FrameSpec(example_png, tmp_path / "ref.sdf")], cfg)
    [out] = convert_frames(
        [FrameSpec(example_png, tmp_path / "out.sdf")], cfg, scheduler=client, task_rays=1000,
        task_hook=KillOnce(marker, start=3000),
    )  # fmt: skip
    assert marker.exists(), "the hook did not end a worker"
    assert out.error is None
    assert sha(tmp_path / "out.sdf") == sha(tmp_path / "ref.sdf")
    assert out.result.notes == ref.result.notes
    assert not leftovers(tmp_path)
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it, for the next tests


def _sequence_with_a_corrupt_frame(tmp_path):
    d = tmp_path / "seq"
    d.mkdir()
    for i in range(4):
        write_exr(d / f"f.{i:04d}.exr", 0.5 + 0.2 * i)
    (d / "f.0002.exr").write_bytes(b"v/1\x01" + b"\0" * 200)  # an EXR magic, then nothing
    return d


def test_an_unreadable_frame_stops_the_job_with_a_line_naming_it(client, tmp_path):
    from specsource.scale import frame_specs

    d = _sequence_with_a_corrupt_frame(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    specs = frame_specs(str(d / "f.%04d.exr"), out / "ray.sdf")
    cfg = build_config({"rays": 2000, "seed": 1})
    with pytest.raises(SpecsourceError) as err:
        convert_frames(specs, cfg, scheduler=client)
    message = str(err.value)
    assert message.startswith("frame 2 (") and "f.0002.exr" in message and "\n" not in message
    assert not (out / "ray_0002.sdf").exists() and not leftovers(out)


def test_keep_going_converts_the_other_frames(client, tmp_path, cli):
    from specsource.scale import frame_specs

    d = _sequence_with_a_corrupt_frame(tmp_path)
    out, serial = tmp_path / "out", tmp_path / "serial"
    out.mkdir()
    serial.mkdir()
    cfg = build_config({"rays": 2000, "seed": 1})
    outcomes = convert_frames(
        frame_specs(str(d / "f.%04d.exr"), out / "ray.sdf"), cfg, scheduler=client, keep_going=True
    )
    assert [o.error is None for o in outcomes] == [True, True, False, True]
    assert "f.0002.exr" in outcomes[2].error
    assert sorted(p.name for p in out.iterdir() if p.suffix == ".sdf") == [
        "ray_0000.sdf", "ray_0001.sdf", "ray_0003.sdf"
    ]  # fmt: skip
    assert not leftovers(out)
    # the command line, in-process: the same policy, exit status 1, a JSON row per frame
    r = cli("convert", d / "f.%04d.exr", "-o", serial / "ray.sdf", "--rays", "2000", "--seed", "1",
            "--keep-going", "--json")  # fmt: skip
    assert r.code == 1
    rows = json.loads(r.out)
    assert [row["frame"] for row in rows] == [0, 1, 2, 3]
    assert [row["written"] for row in rows] == [True, True, False, True]
    assert "f.0002.exr" in rows[2]["error"] and "f.0002.exr" in r.err
    for name in ("ray_0000.sdf", "ray_0001.sdf", "ray_0003.sdf"):
        assert sha(out / name) == sha(serial / name)
    r = cli(
        "convert", d / "f.%04d.exr", "-o", serial / "again.sdf", "--rays", "2000", "--seed", "1"
    )
    errors = [line for line in r.err.splitlines() if line.startswith("specsource: error:")]
    assert r.code == 1 and len(errors) == 1 and "frame 2 (" in errors[0]
    assert not (serial / "again_0002.sdf").exists() and not (serial / "again_0003.sdf").exists()


def test_cancelling_leaves_no_parts(client, tmp_path, example_png):
    cfg = build_config({"rays": 20000, "seed": 4, "chunk-rays": 250})

    def interrupt(p):
        if p.tasks_done >= 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        convert_frames(
            [FrameSpec(example_png, tmp_path / f"o{i}.sdf") for i in range(3)], cfg,
            scheduler=client, task_rays=250, progress=interrupt,
        )  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    deadline = time.monotonic() + 20  # the scheduler forgets cancelled keys asynchronously
    while any(k.startswith("specsource-range") for k in client.who_has()):
        assert time.monotonic() < deadline, "range tasks left on the cluster"
        time.sleep(0.1)


def test_zero_flux_rays_dropped_in_range_tasks_are_the_serial_note(client, tmp_path, example_png):
    import specsource

    cfg = build_config(UNDERFLOW)
    job = specsource.plan(example_png, config=cfg)
    n, step = job.n_rays, UNDERFLOW_TASK_RAYS
    assert n == UNDERFLOW_RAYS
    zero = [
        sum(int((b.flux == 0).sum()) for b in job.rays(a, min(n, a + step)))
        for a in range(0, n, step)
    ]
    assert all(zero), zero  # every range task leaves gaps for the client to close
    out = tmp_path / "o.sdf"
    [one] = convert_frames([FrameSpec(example_png, out)], cfg)
    serial, serial_record = out.read_bytes(), _record(out)
    out.unlink()
    out.with_name("o.sdf.json").unlink()
    [many] = convert_frames([FrameSpec(example_png, out)], cfg, scheduler=client, task_rays=step)
    assert many.error is None and many.tasks == 9
    assert out.read_bytes() == serial and _record(out) == serial_record
    assert many.result.n_rays == one.result.n_rays == n - sum(zero)
    note = dropped_note(sum(zero), n, out, n - sum(zero))
    assert one.result.notes[-1] == note
    assert many.result.notes == one.result.notes
    assert not leftovers(tmp_path)


def test_the_dropped_rays_note_is_in_the_json_row_of_the_frame(client, tmp_path, cli, example_png):
    args = ["convert", example_png, "-o", tmp_path / "o.sdf", "--json"]
    args += [f"--{k}={v}" for k, v in UNDERFLOW.items()]
    r = cli(*args)  # the plain command: in this process
    assert r.code == 0, r.err
    serial, out = json.loads(r.out), tmp_path / "o.sdf"
    r = cli(*args, "--scheduler", client.scheduler.address, "--task-rays", str(UNDERFLOW_TASK_RAYS))
    assert r.code == 0, r.err
    spread = json.loads(r.out)
    n = UNDERFLOW_RAYS
    assert spread["tasks"] == 9 and spread["n_rays"] == serial["n_rays"] < n
    note = dropped_note(n - serial["n_rays"], n, out, serial["n_rays"])
    assert note in serial["notes"] and spread["notes"] == serial["notes"]


@pytest.mark.filterwarnings("ignore::specsource.errors.SpecsourceWarning")
def test_every_ray_dropped_fails_the_frame_as_serially_and_leaves_nothing(
    tmp_path, example_png, monkeypatch
):
    # No physical job loses every ray at write time (the plan refuses one whose rays would all
    # be below float32's range), so the writers drop them all here, on in-process workers.
    from specsource.formats import writer

    real = writer.RayWriter._prepare
    monkeypatch.setattr(
        writer.RayWriter, "_prepare", lambda self, b: real(self, b.take(np.zeros(len(b), bool)))
    )
    cfg = build_config({"rays": 8000, "seed": 1, "chunk-rays": 250})
    out = tmp_path / "o.sdf"
    messages = []
    with inprocess_client(2) as client:
        for scheduler in ("threads", client):
            with pytest.raises(SpecsourceError) as err:
                convert_frames(
                    [FrameSpec(example_png, out)], cfg, scheduler=scheduler, task_rays=1000
                )
            messages.append(str(err.value))
            assert sorted(p.name for p in tmp_path.iterdir()) == []
        expected = (
            f"frame 0 ({example_png}): {out}: 8000 of 8000 rays carried a flux too small for "
            "float32 (0 once written) and were dropped, leaving no ray; pass --allow-empty to "
            "write it anyway"
        )
        assert messages == [expected, expected]
        [kept] = convert_frames(
            [FrameSpec(example_png, tmp_path / "k.sdf")], cfg, scheduler=client, task_rays=1000,
            keep_going=True,
        )  # fmt: skip
        assert kept.error == messages[0].replace("o.sdf", "k.sdf") and not leftovers(tmp_path)
        cfg = build_config({"rays": 8000, "seed": 1, "chunk-rays": 250, "allow-empty": True})
        [one] = convert_frames([FrameSpec(example_png, out)], cfg)
        serial = out.read_bytes()
        [many] = convert_frames(
            [FrameSpec(example_png, out)], cfg, scheduler=client, task_rays=1000
        )
    assert out.read_bytes() == serial and many.result.n_rays == one.result.n_rays == 0
    assert many.result.notes == one.result.notes
