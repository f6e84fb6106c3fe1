"""What needs no cluster: scheduler values, range boundaries, pickled jobs, frame keys, image
sequences converted in-process, and the error without Dask."""

from __future__ import annotations

import pickle
import sys

import pytest
from scalekit import inprocess_client, sha

from specsource.config import build_config
from specsource.errors import OptionError
from specsource.scale import convert_frames, parse_scheduler, task_ranges


def test_ranges_start_on_chunk_boundaries():
    assert task_ranges(10, 4, 3) == [(0, 6), (6, 10)]
    assert task_ranges(0, 4, 3) == []
    assert task_ranges(7, 100, 3) == [(0, 7)]
    assert all(a % 250 == 0 for a, _ in task_ranges(8000, 1000, 250))


def test_the_job_pickles_with_its_stages_and_rebuilds_its_generator(example_png):
    import specsource

    job = specsource.plan(example_png, rays=3000, bands=8, seed=2)
    first = [b.to_records().tobytes() for b in job.rays(0, 3000)]  # the generator is built
    copy = pickle.loads(pickle.dumps(job))
    assert "_generator" not in copy.__dict__ and "allocation" in copy.__dict__
    assert [b.to_records().tobytes() for b in copy.rays(0, 3000)] == first


def test_frame_key_keys_the_streams(example_png):
    import specsource

    a = specsource.Job(example_png, rays=2000, seed=2, frame_key=7)
    b = specsource.Job(example_png, rays=2000, seed=2)
    assert a.frame == 7 and b.frame == 0
    assert (
        next(a.rays(0, 100)).to_records().tobytes() != next(b.rays(0, 100)).to_records().tobytes()
    )


def test_scheduler_values():
    assert parse_scheduler("threads").kind == "threads" and not parse_scheduler(None).distributed
    assert parse_scheduler("local:3").workers == 3
    assert parse_scheduler("tcp://10.0.0.1:8786").address == "tcp://10.0.0.1:8786"
    for bad in ("local:0", "local", "dask", "10.0.0.1:8786"):
        with pytest.raises(OptionError, match="--scheduler"):
            parse_scheduler(bad)


def test_without_dask_a_distributed_scheduler_is_a_one_line_error(
    cli, tmp_path, monkeypatch, example_png
):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed → ImportError
    r = cli(
        "convert", example_png, "-o", tmp_path / "o.sdf", "--rays", "1000", "--scheduler", "local:2"
    )
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert (
        len(lines) == 1
        and "pip install 'specsource[dask]'" in lines[0]
        and "--scheduler" in lines[0]
    )
    assert list(tmp_path.iterdir()) == []


def test_sequence_frames_do_not_depend_on_the_others(tmp_path, exr_sequence):
    from specsource.scale import frame_specs

    cfg = build_config({"rays": 1500, "seed": 9})
    pattern = str(exr_sequence / "render.%04d.exr")
    (tmp_path / "all").mkdir()
    (tmp_path / "one").mkdir()
    every = convert_frames(frame_specs(pattern, tmp_path / "all" / "r.npy"), cfg)
    alone = convert_frames(frame_specs(pattern, tmp_path / "one" / "r.npy", "3"), cfg)
    assert [o.result.frame for o in every] == [1001, 1002, 1003, 1004, 1005]
    assert [o.spec.output.name for o in alone] == ["r_1004.npy"]
    assert sha(tmp_path / "all" / "r_1004.npy") == sha(tmp_path / "one" / "r_1004.npy")
    assert sha(tmp_path / "all" / "r_1004.npy") != sha(tmp_path / "all" / "r_1005.npy")


def test_every_worker_is_counted_beyond_five():
    """The frames in flight are sized by the workers: all of them (``scheduler_info()``
    listed only five in some distributed releases)."""
    pytest.importorskip("distributed")
    from specsource.scale.scheduler import n_workers

    with inprocess_client(7) as client:
        client.wait_for_workers(7)
        assert n_workers(client) == 7


def test_the_frames_in_flight_follow_the_workers_as_they_come(tmp_path, exr_sequence, monkeypatch):
    """The workers are counted again while frames wait (a cluster that grows gets more
    frames at once); the files are those of the serial conversion."""
    pytest.importorskip("distributed")
    import specsource.scale.run as run
    from specsource.scale import frame_specs

    counts = []

    def growing(client):
        counts.append(len(client.nthreads()))
        return 1 if len(counts) == 1 else 3  # one worker at first, then three

    monkeypatch.setattr(run, "n_workers", growing)
    monkeypatch.setattr(run, "WORKER_RECOUNT_S", 0.0)
    cfg = build_config({"rays": 1500, "seed": 9, "chunk-rays": 250})
    pattern = str(exr_sequence / "render.%04d.exr")
    (tmp_path / "serial").mkdir()
    (tmp_path / "dask").mkdir()
    convert_frames(frame_specs(pattern, tmp_path / "serial" / "r.npy"), cfg)
    with inprocess_client(2) as client:
        got = convert_frames(
            frame_specs(pattern, tmp_path / "dask" / "r.npy"), cfg, scheduler=client,
            task_rays=500,
        )  # fmt: skip
    assert [o.result.frame for o in got] == [1001, 1002, 1003, 1004, 1005]
    assert len(counts) >= 2 and set(counts) == {2}  # counted again, every worker each time
    for n in range(1001, 1006):
        assert sha(tmp_path / "dask" / f"r_{n}.npy") == sha(tmp_path / "serial" / f"r_{n}.npy")
