"""dask-jobqueue: conversions through a ``JobQueueCluster`` whose batch jobs are local processes.

``dask_jobqueue.local.LocalCluster`` uses all of dask-jobqueue's machinery (a job script per job,
``python -m distributed.cli.dask_worker … --nanny`` in it, one ``Job`` object per batch job
and ``cluster.scale(jobs=N)``) but starts each job as a local process instead of submitting it
to SLURM or PBS.  The cluster is passed to :func:`~specsource.scale.convert_frames` as a
:class:`distributed.Client`, as docs/scale.md shows; the files equal the serial ones byte for
byte, and every process of the jobs ends with the test, whether it passed or failed.
"""

from __future__ import annotations

import ast
import asyncio
import inspect
import json
import os
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import pytest
from scalekit import UNDERFLOW, UNDERFLOW_RAYS, UNDERFLOW_TASK_RAYS, dropped_note, leftovers, sha

from specsource.config import build_config
from specsource.errors import SpecsourceError
from specsource.scale import FrameSpec, convert_frames

pytest.importorskip("distributed")
local = pytest.importorskip("dask_jobqueue.local")

REPO = Path(__file__).resolve().parents[2]


class _ReapedJob(local.LocalJob):
    """dask-jobqueue's ``LocalJob`` that, once its cancel command (``kill -9`` of the job's
    process, as ``scancel`` ends a batch job) has run, waits for the process and closes its
    pipes: no zombie and no open file are left in the test process."""

    async def close(self) -> None:
        from distributed.core import Status

        process = getattr(self, "process", None)  # the job's process, once submitted
        try:
            if self.job_id is not None:
                await super().close()
            elif process is not None:  # submitted but never registered: no job id to cancel
                process.proc.kill()
        finally:
            if process is not None:
                deadline = time.monotonic() + 30
                while process.proc.poll() is None and time.monotonic() < deadline:
                    await asyncio.sleep(0.05)
                process.stdout.close()
                process.stderr.close()
            self.status = Status.closed  # (dask-jobqueue's Job.close leaves it running)


class JobqueueCluster:
    """``with JobqueueCluster(tmp_path, jobs) as client``: a dask-jobqueue cluster of ``jobs``
    local batch jobs of one single-threaded worker each, and its client.

    On leaving (normally or by an exception) the client and the cluster are closed; then
    every process the jobs had (each job's ``dask worker`` process and its nanny's worker
    process) must have ended within 30 s: :attr:`processes` lists them, :attr:`survivors`
    those that had not (killed then, by their id, so that nothing outlives the test).
    """

    def __init__(self, tmp_path: Path, jobs: int) -> None:
        self.tmp_path, self.jobs = tmp_path, jobs
        self.cluster: Any = None
        self.client: Any = None
        self.processes: list[Any] = []
        self.survivors: list[Any] = []

    def __enter__(self) -> Any:
        import distributed

        self.cluster = local.LocalCluster(
            job_cls=_ReapedJob,
            cores=1,  # a job: one worker process (processes=1) of one task thread
            processes=1,
            memory="2GiB",
            local_directory=str(self.tmp_path / "dask-jobs"),
            worker_extra_args=["--no-dashboard"],
            scheduler_options={"host": "127.0.0.1", "dashboard_address": "127.0.0.1:0"},
        )
        try:
            self.cluster.scale(jobs=self.jobs)
            self.client = distributed.Client(self.cluster)
            self.client.wait_for_workers(self.jobs, timeout=120)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self.client

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        import psutil

        try:
            procs = []
            for job in list(self.cluster.workers.values()):
                process = getattr(job, "process", None)
                if process is None:
                    continue
                try:
                    top = psutil.Process(process.proc.pid)
                    procs += [top, *top.children(recursive=True)]
                except psutil.NoSuchProcess:
                    pass
            self.processes = procs
            if self.client is not None:
                self.client.close()
        finally:
            self.cluster.close()
            deadline = time.monotonic() + 30
            while (alive := [p for p in self.processes if _running(p)]) and (
                time.monotonic() < deadline
            ):
                time.sleep(0.1)
            self.survivors = alive
            for p in alive:
                try:
                    p.kill()
                except psutil.NoSuchProcess:
                    pass


def _running(process: Any) -> bool:
    """Not ended (a zombie has ended: only its exit status waits to be collected)."""
    import psutil

    try:
        return process.is_running() and process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _record(path: Path) -> dict[str, Any]:
    data = json.loads(path.with_name(path.name + ".json").read_text())
    data.pop("created")
    data.pop("file")
    return data


@pytest.mark.slow
def test_range_tasks_on_dask_jobqueue_jobs_equal_the_serial_file(
    tmp_path, example_png, monkeypatch
):
    from dask_jobqueue import JobQueueCluster

    monkeypatch.setenv("SPECSOURCE_THREADS", "1")  # the jobs inherit it, as from a job script
    bands = build_config({"rays": 8000, "bands": 8, "seed": 5, "chunk-rays": 250})
    underflow = build_config(UNDERFLOW)
    serial, jobs = tmp_path / "serial", tmp_path / "jobs"
    serial.mkdir()
    jobs.mkdir()
    [one] = convert_frames([FrameSpec(example_png, serial / "b.tm25ray")], bands)
    [low] = convert_frames([FrameSpec(example_png, serial / "u.sdf")], underflow)
    queue = JobqueueCluster(tmp_path, jobs=2)
    with queue as client:
        assert isinstance(queue.cluster, JobQueueCluster)
        assert "distributed.cli.dask_worker" in queue.cluster.job_script()
        workers = client.scheduler_info()["workers"].values()
        assert sorted(w["nthreads"] for w in workers) == [1, 1]
        pids = set(client.run(os.getpid).values())  # the worker processes, children of the jobs'
        [many] = convert_frames(
            [FrameSpec(example_png, jobs / "b.tm25ray")], bands, scheduler=client, task_rays=1000
        )
        [spread] = convert_frames(
            [FrameSpec(example_png, jobs / "u.sdf")], underflow, scheduler=client,
            task_rays=UNDERFLOW_TASK_RAYS,
        )  # fmt: skip
    assert many.error is None and many.tasks == 8
    assert sha(jobs / "b.tm25ray") == sha(serial / "b.tm25ray")
    assert _record(jobs / "b.tm25ray") == _record(serial / "b.tm25ray")
    assert many.result.notes == one.result.notes
    # zero-flux rays dropped in the range tasks: the serial file and the serial note (its path aside)
    assert spread.error is None and spread.tasks == 9
    assert sha(jobs / "u.sdf") == sha(serial / "u.sdf")
    n, planned = low.result.n_rays, UNDERFLOW_RAYS
    assert spread.result.n_rays == n < planned
    assert low.result.notes[-1] == dropped_note(planned - n, planned, serial / "u.sdf", n)
    assert spread.result.notes == [
        note.replace(str(serial), str(jobs)) for note in low.result.notes
    ]
    assert not leftovers(jobs)
    ended = {p.pid for p in queue.processes}  # each job's process, its worker's and any helper
    assert len(pids) == 2 and pids <= ended and len(ended) >= 4
    assert queue.survivors == []


@pytest.mark.slow
def test_a_failing_conversion_still_ends_every_process_of_the_jobs(tmp_path):
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"v/1\x01" + b"\0" * 200)  # an EXR magic, then nothing
    queue = JobqueueCluster(tmp_path, jobs=1)
    with pytest.raises(SpecsourceError) as err, queue as client:
        pids = set(client.run(os.getpid).values())
        convert_frames(
            [FrameSpec(bad, tmp_path / "o.sdf")], build_config({"rays": 1000}), scheduler=client
        )
    assert str(err.value).startswith(f"frame 0 ({bad}): ")
    assert pids <= {p.pid for p in queue.processes} and len(queue.processes) >= 2
    assert queue.survivors == []
    assert not (tmp_path / "o.sdf").exists() and not leftovers(tmp_path)


def _documented_slurm_call() -> ast.Call:
    """The ``SLURMCluster(...)`` call of docs/scale.md's dask-jobqueue example."""
    text = (REPO / "docs" / "scale.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    [block] = [b for b in blocks if "SLURMCluster(" in b]
    calls = [
        node
        for node in ast.walk(ast.parse(block))
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "SLURMCluster"
    ]
    assert len(calls) == 1 and "cluster.scale(jobs=" in block and "scheduler=client" in block
    return calls[0]


def test_the_documented_slurm_cluster_is_valid_for_the_installed_dask_jobqueue():
    import dask_jobqueue
    from dask_jobqueue.slurm import SLURMJob

    call = _documented_slurm_call()
    options = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
    assert not call.args
    # the job those options give (what SLURMCluster submits, without starting a scheduler)
    script = SLURMJob("tcp://head:8786", name="w", **options).job_script()
    assert "#SBATCH --cpus-per-task=16" in script and "#SBATCH -t 02:00:00" in script
    assert "\nexport SPECSOURCE_THREADS=4\n" in script
    assert " --nthreads 1 " in script and " --nworkers 4 " in script
    assert "jobs" in inspect.signature(dask_jobqueue.SLURMCluster.scale).parameters
