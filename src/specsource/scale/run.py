"""Converting many frames, and giant frames, on a Dask cluster: :func:`convert_frames`.

Each frame is planned once, on a worker (:func:`~specsource.scale.tasks.plan_frame`:
the decode → allocate stages), and its planned job stays there as a future.  The client
opens the frame's writer (the temporary file beside the output, the provisional header),
sizes the file for every record (:func:`~specsource.formats.ranges.preallocate`) and
submits one range task per ``task_rays`` rays (rounded up to whole chunks), each
depending on the plan future.  A range task writes its records in place when it sees the
temporary file, else returns them and the client writes them.  When every range is in,
the client adds the ranges' totals in file order (:func:`~specsource.formats.ranges.absorb`),
gets the sidecar record from the plan, and closes the writer: the header is patched, the
sidecar and then the file are renamed into place — the bytes of a serial
:meth:`Job.write <specsource.job.Job.write>`.

Failures: a task whose worker dies is rerun by Dask (and ``retries`` times more if it
raises); a frame that cannot be planned fails with a line naming it.  By default the first
failure stops the job (every future cancelled, every temporary file removed); with
``keep_going`` the other frames go on and the failures are reported with the results.
Ctrl-C (or any exception) cancels the futures and removes the temporary files.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from specsource.errors import SpecsourceError
from specsource.scale.scheduler import connect, n_workers, parse_scheduler
from specsource.scale.tasks import (
    Failed,
    FrameHead,
    FrameSpec,
    RangeHook,
    RangeResult,
    describe,
    finish_record,
    plan_frame,
    write_range,
)

if TYPE_CHECKING:
    from specsource.config import ConvertConfig
    from specsource.formats.writer import RayWriter
    from specsource.job import ConvertResult

__all__ = [
    "DEFAULT_TASK_RAYS",
    "FrameOutcome",
    "ScaleProgress",
    "convert_frames",
    "frame_specs",
    "task_ranges",
]

#: Rays per range task by default (``--task-rays``), rounded up to whole chunks.
DEFAULT_TASK_RAYS = 10_000_000

#: Seconds between counts of a cluster's workers while frames wait to start (the frames in
#: flight are two per worker).
WORKER_RECOUNT_S = 1.0


@dataclass(frozen=True)
class FrameOutcome:
    """One frame's outcome: its result, or why it failed.

    Attributes
    ----------
    spec
        The frame.
    result
        What was written (None when it failed).
    error
        The one-line reason it failed (None when it was written).
    tasks
        Range tasks it took (0 in-process).
    """

    spec: FrameSpec
    result: ConvertResult | None = None
    error: str | None = None
    tasks: int = 0


@dataclass(frozen=True)
class ScaleProgress:
    """Progress over all frames and tasks.

    Attributes
    ----------
    frames_done, frames_failed, frames_total
        Frames written, failed, asked for.
    rays_done
        Rays written so far.
    rays_planned
        Rays of the frames planned so far.
    tasks_done, tasks_submitted
        Range tasks finished and submitted so far.
    seconds
        Since the start.
    """

    frames_done: int
    frames_failed: int
    frames_total: int
    rays_done: int
    rays_planned: int
    tasks_done: int
    tasks_submitted: int
    seconds: float

    @property
    def rate(self) -> float:
        """Rays written per second so far."""
        return self.rays_done / self.seconds if self.seconds > 0 else 0.0


def task_ranges(n_rays: int, task_rays: int, chunk_rays: int) -> list[tuple[int, int]]:
    """The file positions of a frame's range tasks.

    Each range but the last holds ``task_rays`` rounded up to a whole number of
    ``chunk_rays``, so that every range starts at a chunk boundary: its batches, and the
    order the header totals are summed in, are those of a serial writer.
    """
    chunk = max(1, int(chunk_rays))
    step = max(1, -(-max(1, int(task_rays)) // chunk)) * chunk
    return [(a, min(n_rays, a + step)) for a in range(0, n_rays, step)]


def convert_frames(
    frames: Sequence[FrameSpec],
    config: ConvertConfig,
    *,
    scheduler: object = "threads",
    task_rays: int = DEFAULT_TASK_RAYS,
    keep_going: bool = False,
    retries: int = 2,
    progress: Callable[[ScaleProgress], None] | None = None,
    on_frame: Callable[[FrameOutcome], None] | None = None,
    task_hook: RangeHook | None = None,
    announce: bool = True,
) -> list[FrameOutcome]:
    """Convert frames — of a video, an image sequence, or one giant image — on a scheduler.

    Parameters
    ----------
    frames
        The frames and their outputs (:func:`specsource.scale.frame_specs` builds them).
    config
        The job's options (the same for every frame; each frame has its own random
        streams, keyed by its number).
    scheduler
        ``"threads"`` (in this process, frame after frame), ``"local:N"`` (a local cluster
        of N worker processes for this call), ``"tcp://HOST:PORT"`` (a running
        scheduler), or a :class:`distributed.Client`.
    task_rays
        Rays per range task (distributed schedulers), rounded up to whole chunks
        (``config.chunk_rays``); a frame of more rays is spread over the workers.
    keep_going
        Convert the other frames when one fails (its failure is in the outcomes);
        default: stop at the first failure.
    retries
        Reruns of a task that raised (a task whose worker died is rerun anyway).
    progress
        Called with a :class:`ScaleProgress` as tasks and frames finish.
    on_frame
        Called with each frame's :class:`FrameOutcome` as it finishes.
    task_hook
        Run on the worker before every range task, ``hook(frame, start, stop)`` (tests,
        instrumentation).
    announce
        Print a local cluster's dashboard address to standard error.

    Returns
    -------
    list of FrameOutcome
        In the order of ``frames``.

    Raises
    ------
    SpecsourceError
        Without ``keep_going``: the first frame that failed, one line naming it (nothing
        of the unfinished frames is left on disk).  Bad options or outputs before any work.
    """
    sched = parse_scheduler(scheduler)
    if not frames:
        return []
    fmts = [_check_output(spec, config) for spec in frames]
    run = _Run(frames, fmts, config, task_rays, keep_going, retries, progress, on_frame, task_hook)
    if not sched.distributed:
        return run.in_process()
    with connect(sched, announce=announce) as client:
        return run.on_cluster(client)


def _check_output(spec: FrameSpec, config: ConvertConfig) -> str:
    """The frame's format; refuses a bad output before any work."""
    from specsource.errors import OptionError
    from specsource.formats import check_output, infer_format, sidecar_path

    fmt = infer_format(spec.output, config.format)
    if not spec.output.parent.is_dir():
        raise OptionError(
            "--output", f"{spec.output}: directory {spec.output.parent} does not exist"
        )
    check_output(spec.output, sidecar=sidecar_path(spec.output), protect=(spec.source,))
    return fmt


@dataclass
class _Frame:
    """The client's state of one frame in flight."""

    index: int
    spec: FrameSpec
    fmt: str
    start: float
    plan: Any = None
    head: FrameHead | None = None
    writer: RayWriter | None = None
    ranges: list[tuple[int, int]] = field(default_factory=list)
    futures: dict[str, Any] = field(default_factory=dict)
    results: dict[int, RangeResult] = field(default_factory=dict)


class _Run:
    def __init__(
        self,
        frames: Sequence[FrameSpec],
        fmts: list[str],
        config: ConvertConfig,
        task_rays: int,
        keep_going: bool,
        retries: int,
        progress: Callable[[ScaleProgress], None] | None,
        on_frame: Callable[[FrameOutcome], None] | None,
        hook: RangeHook | None,
    ) -> None:
        self.frames, self.fmts, self.config = list(frames), fmts, config
        self.task_rays, self.keep_going, self.retries = task_rays, keep_going, max(0, retries)
        self._progress, self._on_frame, self.hook = progress, on_frame, hook
        self.outcomes: dict[int, FrameOutcome] = {}
        self.t0 = time.perf_counter()
        self.rays_done = self.rays_planned = self.tasks_done = self.tasks_submitted = 0

    # -- reporting --------------------------------------------------------------------------

    def report(self) -> None:
        if self._progress is None:
            return
        failed = sum(o.error is not None for o in self.outcomes.values())
        self._progress(
            ScaleProgress(
                frames_done=len(self.outcomes) - failed,
                frames_failed=failed,
                frames_total=len(self.frames),
                rays_done=self.rays_done,
                rays_planned=self.rays_planned,
                tasks_done=self.tasks_done,
                tasks_submitted=self.tasks_submitted,
                seconds=time.perf_counter() - self.t0,
            )
        )

    def done(self, index: int, outcome: FrameOutcome) -> None:
        self.outcomes[index] = outcome
        if self._on_frame is not None:
            self._on_frame(outcome)
        self.report()
        if outcome.error is not None and not self.keep_going:
            raise SpecsourceError(outcome.error)

    def ordered(self) -> list[FrameOutcome]:
        return [self.outcomes[i] for i in sorted(self.outcomes)]

    # -- in process -------------------------------------------------------------------------

    def in_process(self) -> list[FrameOutcome]:
        from specsource.job import Job

        for index, spec in enumerate(self.frames):
            try:
                job = Job(spec.source, self.config, frame=spec.frame, frame_key=spec.key)
                job.allocation  # noqa: B018
                self.rays_planned += job.n_rays
                result = job.write(spec.output)
            except SpecsourceError as exc:
                self.done(
                    index, FrameOutcome(spec, error=f"{spec.label}: {' '.join(str(exc).split())}")
                )
                continue
            self.rays_done += result.n_rays
            self.done(index, FrameOutcome(spec, result=result))
        return self.ordered()

    # -- on a cluster -----------------------------------------------------------------------

    def on_cluster(self, client: Any) -> list[FrameOutcome]:
        from distributed import as_completed

        token = uuid.uuid4().hex[:12]
        queue = list(enumerate(self.frames))[::-1]
        live: dict[int, _Frame] = {}
        owner: dict[str, tuple[int, str, int]] = {}  # future key -> (frame index, kind, range)
        ac = as_completed()

        counted_at, window = -float("inf"), 2  # when the workers were last counted

        def start_next() -> None:
            # Two frames in flight per worker, the workers counted again at most every
            # WORKER_RECOUNT_S (an adaptive or batch-queue cluster gains them as it runs).
            nonlocal counted_at, window
            now = time.perf_counter()
            if queue and now - counted_at >= WORKER_RECOUNT_S:
                counted_at, window = now, max(2, 2 * n_workers(client))
            while queue and len(live) < window:
                index, spec = queue.pop()
                fr = _Frame(index, spec, self.fmts[index], time.perf_counter())
                fr.plan = client.submit(
                    plan_frame,
                    spec,
                    self.config,
                    key=f"specsource-plan-{token}-{index}",
                    retries=self.retries,
                )
                head = client.submit(
                    describe,
                    fr.plan,
                    fr.fmt,
                    key=f"specsource-head-{token}-{index}",
                    retries=self.retries,
                )
                fr.futures[head.key] = head
                owner[head.key] = (index, "head", -1)
                live[index] = fr
                ac.add(head)

        def drop(fr: _Frame) -> None:
            for fut in fr.futures.values():
                fut.cancel()
            if fr.plan is not None:
                fr.plan.cancel()
            if fr.writer is not None:
                fr.writer.abort()
            live.pop(fr.index, None)

        def fail(fr: _Frame, message: str) -> None:
            drop(fr)
            self.done(fr.index, FrameOutcome(fr.spec, error=message, tasks=len(fr.ranges)))

        def finish(fr: _Frame) -> None:
            try:
                outcome = self._finish(fr)
            except SpecsourceError as exc:  # e.g. every ray dropped: the frame fails, as serially
                fail(fr, f"{fr.spec.label}: {' '.join(str(exc).split())}")
                return
            live.pop(fr.index)
            self.done(fr.index, outcome)

        try:
            start_next()
            for fut in ac:
                where = owner.pop(fut.key, None)
                if where is None or where[0] not in live:
                    continue  # a future of a frame already dropped
                fr = live[where[0]]
                fr.futures.pop(fut.key, None)
                if fut.status != "finished":
                    fail(fr, f"{fr.spec.label}: {_reason(fut)}")
                elif where[1] == "head":
                    head = fut.result()
                    if isinstance(head, Failed):
                        fail(fr, head.message)
                    else:
                        self._open(client, fr, head, token, owner, ac)
                        if not fr.ranges:
                            finish(fr)
                else:
                    fr.results[where[2]] = fut.result()
                    self.tasks_done += 1
                    self._place(fr, where[2])
                    self.rays_done += fr.results[where[2]].totals.n_rays
                    self.report()
                    if len(fr.results) == len(fr.ranges):
                        finish(fr)
                start_next()
        except BaseException:
            for fr in list(live.values()):
                drop(fr)
            raise
        return self.ordered()

    def _open(
        self, client: Any, fr: _Frame, head: FrameHead, token: str, owner: dict[str, Any], ac: Any
    ) -> None:
        """Open the frame's writer, size its file and submit its range tasks."""
        from specsource.formats import open_writer
        from specsource.formats.ranges import preallocate, temp_path

        fr.head = head
        self.rays_planned += head.n_rays
        plan, spec = fr.plan, fr.spec

        def metadata(summary: Any) -> dict[str, Any]:
            # called by the writer at close; raising here aborts the write (as serially)
            dropped = _dropped_note(head, summary, spec.output, self.config.allow_empty)
            inexact, max_error = _combined_match(fr)
            record, notes = client.submit(
                finish_record,
                plan,
                str(spec.output),
                fr.fmt,
                summary,
                inexact,
                max_error,
                pure=False,
            ).result()
            fr.head = FrameHead(**{**head.__dict__, "notes": [*notes, *dropped]})
            return record

        fr.writer = writer = open_writer(
            spec.output, fr.fmt, metadata=metadata, protect=(spec.source,), **head.writer_options
        )
        size = preallocate(writer, head.n_rays)
        temp = str(temp_path(writer))
        fr.ranges = task_ranges(head.n_rays, self.task_rays, head.chunk_rays)
        options = head.writer_options
        for i, (a, b) in enumerate(fr.ranges):
            fut = client.submit(
                write_range, plan, fr.fmt, str(spec.output), options, a, b, temp, size, self.hook,
                key=f"specsource-range-{token}-{fr.index}-{i}", retries=self.retries,
            )  # fmt: skip
            fr.futures[fut.key] = fut
            owner[fut.key] = (fr.index, "range", i)
            ac.add(fut)
        self.tasks_submitted += len(fr.ranges)

    def _place(self, fr: _Frame, i: int) -> None:
        """A range returned as bytes (its worker did not see the file): write it in its slot."""
        res = fr.results[i]
        if res.data is None:
            return
        writer = fr.writer
        assert writer is not None and writer._fh is not None and writer.record_bytes is not None
        writer._fh.seek(writer.header_bytes + res.totals.start * writer.record_bytes)
        writer._fh.write(res.data)
        res.data = None

    def _finish(self, fr: _Frame) -> FrameOutcome:
        """Every range is in: combine the totals in file order and commit the file.

        Raises
        ------
        SpecsourceError
            The file cannot be committed (every ray dropped as zero-flux without
            ``allow_empty``, the output changed meanwhile, …): nothing is left of it.
        """
        from specsource.formats.ranges import absorb, compact
        from specsource.job import ConvertResult

        writer, head = fr.writer, fr.head
        assert writer is not None and head is not None
        totals = [fr.results[i].totals for i in range(len(fr.ranges))]
        try:
            compact(writer, totals)
            absorb(writer, totals)
            summary = writer.close()
        except BaseException:
            writer.abort()
            raise
        finally:
            if fr.plan is not None:
                fr.plan.release()
                fr.plan = None
        head = fr.head
        assert head is not None
        result = ConvertResult(
            path=fr.spec.output,
            sidecar=summary.sidecar,
            format=fr.fmt,
            n_rays=summary.n_rays,
            total_flux=summary.total_flux,
            seed=head.seed,
            rays_per_wavelength=head.rays_per_wavelength,
            seconds=time.perf_counter() - fr.start,
            frame=head.frame,
            notes=head.notes,
        )
        return FrameOutcome(fr.spec, result=result, tasks=len(fr.ranges))


def _dropped_note(head: FrameHead, summary: Any, output: Path, allow_empty: bool) -> list[str]:
    """The note on the zero-flux rays the ranges dropped, as a list of 0 or 1: the serial
    write's (:func:`~specsource.planning_checks.dropped_rays`).

    ``summary.n_dropped`` is the sum of the ranges' counts (added up by
    :func:`~specsource.formats.ranges.absorb`): every planned ray is written or dropped,
    else the ranges lost some.

    Raises
    ------
    RayFileError
        The ranges account for fewer or more rays than were planned.
    EmptyOutputError
        Every ray was dropped, without ``allow_empty``.
    """
    from specsource.errors import RayFileError
    from specsource.planning_checks import dropped_rays

    if summary.n_rays + summary.n_dropped != head.n_rays:
        raise RayFileError(
            output,
            f"{head.n_rays} rays were planned but the range tasks wrote {summary.n_rays} "
            f"and dropped {summary.n_dropped}",
        )
    note = dropped_rays(head.n_rays, summary.n_rays, output, allow_empty=allow_empty)
    return [] if note is None else [note]


def _combined_match(fr: _Frame) -> tuple[bytes | None, float]:
    """The union of the ranges' colour-inexact pixels and the largest error."""
    import numpy as np

    packed = [r.inexact for r in fr.results.values() if r.inexact is not None]
    if not packed:
        return None, 0.0
    bits = np.frombuffer(packed[0], np.uint8).copy()
    for p in packed[1:]:
        bits |= np.frombuffer(p, np.uint8)
    return bits.tobytes(), max(r.max_error for r in fr.results.values())


def _reason(fut: Any) -> str:
    """One line for a failed or cancelled future."""
    if fut.status == "cancelled":
        return "cancelled"
    try:
        exc = fut.exception()
    except Exception as err:  # pragma: no cover - the exception itself cannot be fetched
        exc = err
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if not isinstance(exc, SpecsourceError) else text


def frame_specs(
    source: str | Path, output: str | Path, frames: str | None = None
) -> list[FrameSpec]:
    """The frames of an input: a video's (``frames`` selects, ``A:B``), an image
    sequence's (a printf pattern or a glob; ``frames`` selects by position), or one image.

    Output names follow :func:`specsource.imaging.frames.frame_output_path`; a frame's
    number is its index in a video, the number in its name for a printf pattern, or its
    position in the sorted glob.
    """
    from specsource.imaging.frames import (
        count_frames,
        expand_sequence,
        frame_output_path,
        is_sequence,
        parse_frame_range,
    )

    out = Path(output)
    if is_sequence(source):
        seq = expand_sequence(source)
        picked = seq if frames is None else [seq[i] for i in parse_frame_range(frames, len(seq))]
        last = max(n for n, _ in seq)
        return [FrameSpec(path, frame_output_path(out, n, last + 1), 0, n) for n, path in picked]
    src = Path(source)
    if frames is None:
        return [FrameSpec(src, out)]
    total = count_frames(src)
    return [
        FrameSpec(src, frame_output_path(out, f, total), f)
        for f in parse_frame_range(frames, total)
    ]
