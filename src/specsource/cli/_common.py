"""Helpers shared by the command modules (progress bar, JSON output)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["STAGE_LABELS", "StageProgress", "print_json", "progress_bar", "stage_progress"]

#: What the terminal says while a stage of :class:`specsource.job.Job` runs.
STAGE_LABELS = {
    "decode": "decoding the image",
    "linearise": "linearising",
    "region": "cropping",
    "upsample": "upsampling spectra",
    "allocate": "allocating rays",
    "coefficients": "looking up spectral coefficients",
    "write": "generating and writing rays",
}


def print_json(payload: Any) -> None:
    """Print one JSON object on standard output."""
    sys.stdout.write(json.dumps(payload, indent=2, default=_jsonable) + "\n")


def _jsonable(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def interactive() -> bool:
    """True when standard error is a terminal (progress is shown only there)."""
    return sys.stderr.isatty()


@contextmanager
def progress_bar(description: str, enabled: bool) -> Iterator[Callable[[int, int], None] | None]:
    """A rich progress bar on a terminal (standard error); nothing when piped."""
    if not (enabled and interactive()):
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


class StageProgress:
    """One line per stage of a job on a rich display: planning stages, then generate+write.

    A planning stage shows a spinner and its elapsed time, then a tick; the generate+write
    line a bar over its known total (twice the ray count: generate and write) from the
    start, counted in rays.

    Parameters
    ----------
    bar
        A :class:`rich.progress.Progress`.
    """

    def __init__(self, bar: Any) -> None:
        self._bar = bar
        self._tasks: dict[str, Any] = {}

    def start(self, stage: str, total: int) -> None:
        """Show ``stage`` with ``total`` units of work (before its first event)."""
        if stage not in self._tasks:
            self._tasks[stage] = self._bar.add_task(
                STAGE_LABELS.get(stage, stage), total=max(total, 1), count=""
            )

    def __call__(self, stage: str, done: int, total: int) -> None:
        """The :data:`specsource.job.StageHook`: ``(stage, done, total)``."""
        self.start(stage, total)
        task = self._tasks[stage]
        finished = done >= total
        # The write stage's units are generate + write (twice the ray count): show rays.
        count = f"{done // 2:,}/{total // 2:,} rays" if stage == "write" else ""
        self._bar.update(task, completed=max(done, 0), total=max(total, 1), count=count)
        if finished:
            self._bar.stop_task(task)


@contextmanager
def stage_progress(enabled: bool) -> Iterator[StageProgress | None]:
    """A :class:`StageProgress` on a terminal (standard error); None when piped or quiet."""
    if not (enabled and interactive()):
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    with Progress(
        SpinnerColumn(finished_text="✓"),
        "[progress.description]{task.description}",
        BarColumn(),
        TextColumn("{task.fields[count]}"),
        TimeElapsedColumn(),
        console=Console(stderr=True, force_terminal=True),
        transient=True,
    ) as bar:
        yield StageProgress(bar)
