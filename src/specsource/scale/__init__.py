"""Beyond one process: videos, image sequences and giant frames on a Dask cluster.

:func:`convert_frames` converts a list of frames (:func:`frame_specs`: a video's, an image
sequence's, or one image) on a scheduler — ``"threads"`` (in this process), ``"local:N"``
(a local cluster of N worker processes), ``"tcp://HOST:PORT"`` or a
:class:`distributed.Client` — and writes, frame by frame, the bytes a serial conversion
writes (docs/scale.md).  Dask is imported only when a distributed scheduler is used.
"""

from __future__ import annotations

from specsource.scale.run import (
    DEFAULT_TASK_RAYS,
    FrameOutcome,
    ScaleProgress,
    convert_frames,
    frame_specs,
    task_ranges,
)
from specsource.scale.scheduler import INSTALL_HINT, Scheduler, parse_scheduler
from specsource.scale.tasks import FrameSpec

__all__ = [
    "DEFAULT_TASK_RAYS",
    "INSTALL_HINT",
    "FrameOutcome",
    "FrameSpec",
    "ScaleProgress",
    "Scheduler",
    "convert_frames",
    "frame_specs",
    "parse_scheduler",
    "task_ranges",
]
