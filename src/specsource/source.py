"""The one-call conversion: :func:`convert` (image → ray file) is ``plan(...).write(...)``."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from specsource.job import ConvertPlan, ConvertResult, Job, StageHook

if TYPE_CHECKING:
    from specsource.config import ConvertConfig
    from specsource.imaging.image import Image

__all__ = ["ConvertPlan", "ConvertResult", "convert"]


def convert(
    image: str | Path | Image,
    output: str | Path,
    config: ConvertConfig | None = None,
    *,
    frame: int = 0,
    time_s: float | None = None,
    dry_run: bool = False,
    on_plan: Callable[[ConvertPlan], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_stage: StageHook | None = None,
    **options: Any,
) -> ConvertResult:
    """Turn an image into a ray source file: :func:`specsource.plan` then :meth:`Job.write`.

    Parameters
    ----------
    image
        Image file (or a decoded :class:`~specsource.imaging.image.Image`).
    output
        Ray file to write; its suffix picks the format unless ``format`` is set
        (``.txt`` TracePro, ``.sdf``/``.dat`` Zemax, ``.tm25ray`` TM-25, ``.ray``
        LightTools, ``.npy`` native).
    config
        The job; or give options by name as keyword arguments
        (``scene_width=3000``, ``rays_per_pixel=150``...), not both.
    frame
        Frame of a video or multi-frame image (0-based).
    time_s
        Or the frame shown at this time of a video, seconds.
    dry_run
        Plan only: report the ray count, size and time and the free space, write nothing
        (and never refuse for want of space).
    on_plan
        Called once with the :class:`ConvertPlan` (which holds the free space of the
        output's directory) before any ray is drawn.
    progress
        Called with ``(work_done, work_total)`` as chunks are generated and written:
        ``work_total`` is twice the ray count (each ray is generated, then written).
    on_stage
        Called with ``(stage, done, total)`` as each stage runs (see :class:`Job`).

    Returns
    -------
    ConvertResult

    Raises
    ------
    specsource.errors.SpecsourceError
        Bad image, option or output path.  Nothing is left under ``output``.
    specsource.errors.OptionError
        (``--output``) the file (or the shuffle's temporary files) would need more than
        the free space of its file system: refused before any ray is drawn.

    Examples
    --------
    >>> convert("scene.png", "scene.sdf", rays_per_pixel=150, seed=1)  # doctest: +SKIP
    """
    start = time.perf_counter()
    job = Job(image, config, frame=frame, time_s=time_s, on_stage=on_stage, **options)
    fmt = job.output_format(output)  # output mistakes before the image is read
    plan = job.estimate(fmt, output)
    if not dry_run:
        plan.check_space(output)
    if on_plan is not None:
        on_plan(plan)
    if dry_run:
        result = job.dry_run(output)
    else:
        result = job.write(output, progress=progress)
        _learn(job, plan)
    return dataclasses.replace(result, seconds=time.perf_counter() - start)


def _learn(job: Job, plan: ConvertPlan) -> None:
    """Teach this machine's cost model what the conversion just cost (large ones only)."""
    from specsource.costs import learn

    t = job.timings
    if "generate" in t and "write" in t:
        learn(job.kind, plan.format, plan.n_rays, job.lit_pixels, t["generate"], t["write"])
