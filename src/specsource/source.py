"""The one function that runs the pipeline: :func:`convert` (image → ray file)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from specsource._version import __version__
from specsource.config import ConvertConfig, build_config
from specsource.errors import OptionError
from specsource.imaging.image import Image

__all__ = ["ConvertPlan", "ConvertResult", "convert"]


@dataclass(frozen=True)
class ConvertPlan:
    """What a conversion will do, known before any ray is drawn.

    Attributes
    ----------
    n_rays
        Rays that will be generated (zero-flux rays excepted).
    rays_per_wavelength
        Rays per wavelength, nm → count.
    format
        Output format name.
    estimated_bytes
        Approximate output file size.
    """

    n_rays: int
    rays_per_wavelength: dict[float, int]
    format: str
    estimated_bytes: int


@dataclass(frozen=True)
class ConvertResult:
    """What :func:`convert` wrote.

    Attributes
    ----------
    path
        The ray file.
    sidecar
        Its JSON provenance record.
    format
        Format name.
    n_rays
        Rays written.
    total_flux
        Sum of the written ray fluxes (W).
    seed
        The job seed (drawn and recorded when none was given).
    frame
        The frame converted.
    rays_per_wavelength
        Rays per wavelength, nm → count.
    seconds
        Wall time of the conversion.
    """

    path: Path
    sidecar: Path
    format: str
    n_rays: int
    total_flux: float
    seed: int
    rays_per_wavelength: dict[float, int] = field(default_factory=dict)
    seconds: float = 0.0
    frame: int = 0


_BYTES_PER_RAY = {"zemax": 32, "tracepro": 114, "npy": 40, "tm25": 32, "lighttools": 32}


def convert(
    image: str | Path | Image,
    output: str | Path,
    config: ConvertConfig | None = None,
    *,
    frame: int = 0,
    time_s: float | None = None,
    on_plan: Callable[[ConvertPlan], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> ConvertResult:
    """Turn an image into a ray source file.

    Parameters
    ----------
    image
        Image file (or a decoded :class:`~specsource.imaging.image.Image`).
    output
        Ray file to write; its suffix picks the format unless ``format`` is set
        (``.txt`` TracePro, ``.sdf``/``.dat`` Zemax, ``.npy`` native).
    config
        The job; or give options by name as keyword arguments
        (``scene_width=3000``, ``rays_per_pixel=150``...), not both.
    frame
        Frame of a video or multi-frame image (0-based).
    time_s
        Or the frame shown at this time of a video, seconds.
    on_plan
        Called once with the :class:`ConvertPlan` before any ray is drawn.
    progress
        Called with ``(rays_done, rays_total)`` as chunks are written.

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
    from specsource.formats import infer_format, open_writer, write_sidecar
    from specsource.imaging.decode import read_image
    from specsource.sampling.order import shuffled
    from specsource.sampling.rgb3 import iter_rgb3_rays, plan_rgb3
    from specsource.sampling.rng import resolve_seed

    start = time.perf_counter()
    if config is not None and options:
        raise OptionError(
            f"--{next(iter(options)).replace('_', '-')}", "give a config or options, not both"
        )
    if config is None:
        config = build_config(options)
    output = Path(output)
    fmt = infer_format(output, config.format)
    if not output.parent.is_dir():
        raise OptionError("--output", f"{output}: directory {output.parent} does not exist")
    img = image if isinstance(image, Image) else read_image(image, frame=frame, time_s=time_s)
    frame = img.frame
    scene = config.scene.resolve(img.width, img.height)
    config.target.check_one_side_of(scene)
    seed = resolve_seed(config.seed)

    code = img.code_values_8bit()
    plan = plan_rgb3(code, img.alpha(), config.rgb3)
    per_channel = plan.rays_per_wavelength()
    per_wavelength: dict[float, int] = {}
    for wl, n in zip(config.rgb3.wavelengths_nm, per_channel, strict=True):
        per_wavelength[wl] = per_wavelength.get(wl, 0) + n
    if on_plan is not None:
        on_plan(
            ConvertPlan(
                n_rays=plan.n_rays,
                rays_per_wavelength=per_wavelength,
                format=fmt,
                estimated_bytes=plan.n_rays * _BYTES_PER_RAY.get(fmt, 40),
            )
        )

    description = (
        config.description or f"specsource {__version__} {config.mode}: {Path(img.path).name}"
    )
    rays = shuffled(
        iter_rgb3_rays(
            plan,
            scene,
            config.target,
            config.rgb3,
            seed=seed,
            chunk_rays=config.chunk_rays,
            frame=frame,
        ),
        plan.n_rays,
        seed=seed,
        frame=frame,
        chunk_rays=config.chunk_rays,
        temp_dir=output.parent,
    )
    options_record = config.to_dict() | scene.to_dict() | {"seed": seed}
    extra: dict[str, Any] = {}
    if fmt == "tm25":  # the TM-25 header records the wavelengths and its text fields the provenance
        extra = {
            "wavelengths_nm": sorted(per_wavelength),
            "data_reference": str(img.path),
            "additional_info": options_record,
        }
    done = 0
    with open_writer(output, fmt, description=description, units=config.units, **extra) as writer:
        for batch in rays:
            writer.write(batch)
            done += len(batch)
            if progress is not None:
                progress(done, plan.n_rays)
    summary = writer.summary
    sidecar = write_sidecar(
        output,
        {
            "specsource": __version__,
            "file": output.name,
            "format": fmt,
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
            "image": {
                "path": str(img.path),
                "width": img.width,
                "height": img.height,
                "format": img.format,
                "bit_depth": img.bit_depth,
                "frame": img.frame,
            },
            "mode": config.mode,
            "seed": seed,
            "options": options_record,
            "scene": scene.to_dict(),
            "target": config.target.to_dict(),
            "n_rays": summary.n_rays,
            "total_flux": summary.total_flux,
            "units": config.units,
            "rays_per_wavelength": {f"{k:g}": v for k, v in per_wavelength.items()},
        },
    )
    return ConvertResult(
        path=output,
        sidecar=sidecar,
        format=fmt,
        n_rays=summary.n_rays,
        total_flux=summary.total_flux,
        seed=seed,
        rays_per_wavelength=per_wavelength,
        seconds=time.perf_counter() - start,
        frame=frame,
    )
