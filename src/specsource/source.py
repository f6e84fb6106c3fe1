"""The one-call conversion: :func:`convert` (image → ray file) is ``plan(...).write(...)``."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from specsource.job import ConvertPlan, ConvertResult, Job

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
        Plan only: report the ray count and size, write nothing.
    on_plan
        Called once with the :class:`ConvertPlan` before any ray is drawn.
    progress
        Called with ``(work_done, work_total)`` as chunks are generated and written:
        ``work_total`` is twice the ray count (each ray is generated, then written).

    Returns
    -------
    ConvertResult

    Raises
    ------
    specsource.errors.SpecsourceError
        Bad image, option or output path.  Nothing is left under ``output``.

    Examples
    --------
    >>> convert("scene.png", "scene.sdf", rays_per_pixel=150, seed=1)  # doctest: +SKIP
    """
    start = time.perf_counter()
    job = Job(image, config, frame=frame, time_s=time_s, **options)
    fmt = job.output_format(output)  # output mistakes before the image is read
    if on_plan is not None:
        on_plan(job.estimate(fmt))
    result = job.dry_run(output) if dry_run else job.write(output, progress=progress)
    return dataclasses.replace(result, seconds=time.perf_counter() - start)
