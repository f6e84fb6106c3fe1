"""The work a Dask worker does for :func:`specsource.scale.convert_frames`.

Three kinds of task, all pure functions of their arguments (a task that is rerun — its
worker died, or it raised and has retries left — gives the same result and rewrites the
same bytes):

* :func:`plan_frame` — decode → allocate one frame; its result, a planned
  :class:`~specsource.job.Job`, stays on the worker as a future that the frame's other
  tasks depend on (Dask moves it to another worker when needed: the job pickles, without
  its ray generator, which each worker rebuilds once);
* :func:`describe` — what the client needs to open the frame's file (ray count, writer
  options), small;
* :func:`write_range` — file positions ``start:stop`` of the frame, written in place into
  the client's preallocated temporary file when this worker sees it, else returned as
  bytes;
* :func:`finish_record` — the frame's sidecar record, once the totals are known.

A frame that cannot be planned (unreadable, bad options for it) is a :class:`Failed`
value, not an exception: it is not retried, and the client names the frame.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from specsource.errors import SpecsourceError

if TYPE_CHECKING:
    from specsource.config import ConvertConfig
    from specsource.formats.ranges import RangeTotals
    from specsource.job import Job

__all__ = [
    "Failed",
    "FrameHead",
    "FrameSpec",
    "RangeResult",
    "describe",
    "finish_record",
    "plan_frame",
    "write_range",
]

#: A test or instrumentation hook run on the worker before a range: ``hook(frame, start, stop)``.
RangeHook = Callable[[int, int, int], None]


@dataclass(frozen=True)
class FrameSpec:
    """One frame to convert.

    Attributes
    ----------
    source
        The image or video file.
    output
        Its ray file.
    frame
        The frame to decode (0 for a still).
    key
        The frame number keying its random streams and file order (None: ``frame``);
        a sequence's files are stills, each with its own key.
    """

    source: Path
    output: Path
    frame: int = 0
    key: int | None = None

    @property
    def number(self) -> int:
        """The frame's number: its key, else the decoded frame."""
        return self.frame if self.key is None else self.key

    @property
    def label(self) -> str:
        """``frame 7 (render.0007.exr)``: how messages name it."""
        return f"frame {self.number} ({self.source})"


@dataclass(frozen=True)
class Failed:
    """A frame that cannot be converted: the one-line reason, naming the frame."""

    message: str


@dataclass(frozen=True)
class FrameHead:
    """What the client needs to open a frame's file (from :func:`describe`)."""

    n_rays: int
    writer_options: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    seed: int = 0
    frame: int = 0
    rays_per_wavelength: dict[float, int] = field(default_factory=dict)
    planning_seconds: float = 0.0
    chunk_rays: int = 1 << 18


@dataclass
class RangeResult:
    """One range's totals and, when it could not write in place, its bytes."""

    totals: RangeTotals
    data: bytes | None = None
    inexact: bytes | None = None
    max_error: float = 0.0


def plan_frame(spec: FrameSpec, config: ConvertConfig) -> Job | Failed:
    """Decode, linearise, upsample and allocate one frame (once per frame).

    Returns
    -------
    Job or Failed
        The planned job, or why the frame cannot be converted (naming it).
    """
    from specsource.job import Job

    try:
        job = Job(spec.source, config, frame=spec.frame, frame_key=spec.key)
        job.allocation  # noqa: B018 - the planning stages, here on the worker
    except (SpecsourceError, OSError) as exc:
        return Failed(f"{spec.label}: {' '.join(str(exc).split())}")
    return job


def describe(job: Job | Failed, fmt: str) -> FrameHead | Failed:
    """The ray count and the writer options of a planned frame."""
    from specsource.job import PLANNING_STAGES

    if isinstance(job, Failed):
        return job
    return FrameHead(
        n_rays=job.n_rays,
        writer_options=job.writer_options(fmt),
        notes=job.notes,
        seed=job.seed,
        frame=job.frame,
        rays_per_wavelength=job.rays_per_wavelength,
        planning_seconds=sum(job.timings.get(k, 0.0) for k in PLANNING_STAGES),
        chunk_rays=job.config.chunk_rays,
    )


def write_range(
    job: Job,
    fmt: str,
    output: str,
    options: dict[str, Any],
    start: int,
    stop: int,
    temp: str,
    size: int,
    hook: RangeHook | None = None,
) -> RangeResult:
    """Generate and encode file positions ``start:stop`` of a frame.

    Parameters
    ----------
    job
        The frame's planned job (the plan future's value).
    fmt, output, options
        The file's format, final path and writer options (as the client's writer).
    start, stop
        File positions; ``start`` a multiple of the job's chunk size.
    temp, size
        The client's preallocated temporary file and its size: written in place at the
        range's slot when this worker sees it (same path, same size), else the bytes
        are returned.
    hook
        Called first as ``hook(frame, start, stop)`` (tests: end the worker once).

    Returns
    -------
    RangeResult
    """
    from specsource.formats.ranges import range_writer
    from specsource.formats.ranges import write_range as encode

    if hook is not None:
        hook(job.frame, start, stop)
    writer = range_writer(output, fmt, **options)
    record = writer.record_bytes
    assert record is not None
    batches = job.rays(start, stop)
    data = None
    try:
        shared = os.path.getsize(temp) == size
    except OSError:
        shared = False
    if shared:
        with open(temp, "r+b") as fh:
            fh.seek(writer.header_bytes + start * record)
            totals = encode(writer, batches, fh, start=start, stop=stop)
            fh.flush()
            os.fsync(fh.fileno())
    else:
        buf = io.BytesIO()
        totals = encode(writer, batches, buf, start=start, stop=stop)
        data = buf.getvalue()
    inexact, max_error = _match(job)
    return RangeResult(totals=totals, data=data, inexact=inexact, max_error=max_error)


def _match(job: Job) -> tuple[bytes | None, float]:
    """Band mode: the pixels found colour-inexact so far on this worker (packed bits)."""
    import numpy as np

    if not job.spectral or job.allocation.bands is None:
        return None, 0.0
    gen = job._generator
    if gen._inexact is None:
        return None, 0.0
    return np.packbits(gen._inexact).tobytes(), float(gen._max_err)


def finish_record(
    job: Job, output: str, fmt: str, summary: Any, inexact: bytes | None, max_error: float
) -> tuple[dict[str, Any], list[str]]:
    """The frame's sidecar record and notes, given the combined colour report of its ranges."""
    import numpy as np

    if inexact is not None:
        from specsource.sampling.bands import MatchReport

        bits = np.unpackbits(np.frombuffer(inexact, np.uint8))
        job._finish(MatchReport(unmatched=int(bits.sum()), max_relative_error=max_error))
    return job.sidecar_record(output, fmt, summary), job.notes
