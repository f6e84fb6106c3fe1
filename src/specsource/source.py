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
        Rays per wavelength, nm → count (rgb3; empty in spectral mode).
    format
        Output format name.
    estimated_bytes
        Approximate output file size.
    notes
        What the planning decided or had to assume (one line each).
    """

    n_rays: int
    rays_per_wavelength: dict[float, int]
    format: str
    estimated_bytes: int
    notes: list[str] = field(default_factory=list)

    def estimated_seconds(self) -> float:
        """A rough wall time (from docs/performance.md: ~2 M rays/s, text ~1 M rays/s)."""
        rate = 1.0e6 if self.format == "tracepro" else 2.0e6
        return 0.5 + self.n_rays / rate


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
    notes
        What the planning decided or had to assume.
    written
        False for a dry run (then ``total_flux`` is the expected power, NaN in rgb3).
    rays_per_wavelength
        Rays per wavelength, nm → count.
    seconds
        Wall time of the conversion.
    """

    path: Path
    sidecar: Path | None
    format: str
    n_rays: int
    total_flux: float
    seed: int
    rays_per_wavelength: dict[float, int] = field(default_factory=dict)
    seconds: float = 0.0
    frame: int = 0
    notes: list[str] = field(default_factory=list)
    written: bool = True


_BYTES_PER_RAY = {"zemax": 32, "tracepro": 114, "npy": 40, "tm25": 32, "lighttools": 32}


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
    from specsource.formats import infer_format, open_writer, write_sidecar
    from specsource.imaging.decode import read_image
    from specsource.sampling.order import shuffled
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
    layer = config.spectral.layer if config.mode == "spectral" else None
    img = image if isinstance(image, Image) else read_image(image, frame=frame, time_s=time_s, layer=layer)
    frame = img.frame
    seed = resolve_seed(config.seed)
    job = (_rgb3_job if config.mode == "rgb3" else _spectral_job)(img, config, seed, frame)
    if on_plan is not None:
        on_plan(
            ConvertPlan(
                n_rays=job.n_rays,
                rays_per_wavelength=job.rays_per_wavelength,
                format=fmt,
                estimated_bytes=job.n_rays * _BYTES_PER_RAY.get(fmt, 40),
                notes=job.notes,
            )
        )
    if dry_run:
        return ConvertResult(
            path=output,
            sidecar=None,
            format=fmt,
            n_rays=job.n_rays,
            total_flux=job.expected_flux,
            seed=seed,
            rays_per_wavelength=job.rays_per_wavelength,
            seconds=time.perf_counter() - start,
            frame=frame,
            notes=job.notes,
            written=False,
        )

    description = (
        config.description or f"specsource {__version__} {config.mode}: {Path(img.path).name}"
    )
    total_work = 2 * job.n_rays
    done = 0

    def generated(batches: Any) -> Any:
        # The file-order shuffle sees every ray before it emits the first: count both phases.
        nonlocal done
        for batch, keys in batches:
            done += len(batch)
            if progress is not None:
                progress(done, total_work)
            yield batch, keys

    rays = shuffled(
        generated(job.rays(config.chunk_rays)),
        job.n_rays,
        seed=seed,
        frame=frame,
        chunk_rays=config.chunk_rays,
        temp_dir=output.parent,
    )
    options_record = config.to_dict() | job.scene.to_dict() | {"seed": seed}
    extra: dict[str, Any] = {}
    if fmt == "tm25":  # the TM-25 header records the wavelengths and its text fields the provenance
        extra = {
            "wavelengths_nm": job.wavelengths_nm,
            "data_reference": str(img.path),
            "additional_info": options_record,
        }
    with open_writer(output, fmt, description=description, units=config.units, **extra) as writer:
        for batch in rays:
            writer.write(batch)
            done += len(batch)
            if progress is not None:
                progress(done, total_work)
    summary = writer.summary
    if job.finish is not None:
        job.finish()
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
                "crop": list(config.crop) if config.crop else None,
            },
            "mode": config.mode,
            "seed": seed,
            "options": options_record,
            "scene": job.scene.to_dict(),
            "target": config.target.to_dict(),
            **job.record,
            "n_rays": summary.n_rays,
            "total_flux": summary.total_flux,
            "units": config.units,
            "rays_per_wavelength": _wavelength_record(job.rays_per_wavelength, summary),
        },
    )
    return ConvertResult(
        path=output,
        sidecar=sidecar,
        format=fmt,
        n_rays=summary.n_rays,
        total_flux=summary.total_flux,
        seed=seed,
        rays_per_wavelength=job.rays_per_wavelength,
        seconds=time.perf_counter() - start,
        frame=frame,
        notes=job.notes,
    )


def _wavelength_record(per_wavelength: dict[float, int], summary: Any) -> dict[str, Any]:
    if per_wavelength:
        return {f"{k:g}": v for k, v in per_wavelength.items()}
    wl = [float(v) for v in summary.wavelengths_nm]
    if getattr(summary, "wavelengths_complete", False):
        return {"distinct_nm": wl}
    return {"min_nm": min(wl) if wl else None, "max_nm": max(wl) if wl else None}


@dataclass(frozen=True)
class _Job:
    """A planned conversion: counts known, rays not yet drawn."""

    scene: Any
    n_rays: int
    rays: Callable[[int], Any]
    rays_per_wavelength: dict[float, int]
    wavelengths_nm: list[float] | None
    expected_flux: float
    record: dict[str, Any]
    notes: list[str]
    finish: Callable[[], None] | None = None


def crop_scene(scene: Any, nx: int, ny: int, crop: tuple[int, int, int, int]) -> Any:
    """The part of ``scene`` that pixels ``x..x+w, y..y+h`` of an ``nx × ny`` image cover."""
    import numpy as np

    from specsource.geometry import Scene

    x, y, w, h = crop
    if x + w > nx or y + h > ny:
        raise OptionError("--crop", f"{x},{y},{w},{h} reaches outside the {nx} x {ny} image")
    centre = scene.pixel_points_mm(
        nx, ny, np.array([y]), np.array([x]), np.array([w / 2]), np.array([h / 2])
    )[0]
    return Scene(
        width_mm=scene.width_mm * w / nx,
        height_mm=scene.height_mm * h / ny,
        origin_mm=tuple(centre.tolist()),
        normal=scene.normal,
        up=scene.up,
    )


def _rgb3_job(img: Image, config: ConvertConfig, seed: int, frame: int) -> _Job:
    from specsource.sampling.rgb3 import iter_rgb3_rays, plan_rgb3

    scene = config.scene.resolve(img.width, img.height)
    code, alpha = img.code_values_8bit(), img.alpha()
    if config.crop is not None:
        x, y, w, h = config.crop
        scene = crop_scene(scene, img.width, img.height, config.crop)
        code = code[y : y + h, x : x + w]
        alpha = None if alpha is None else alpha[y : y + h, x : x + w]
    config.target.check_one_side_of(scene)
    plan = plan_rgb3(code, alpha, config.rgb3)
    per_wavelength: dict[float, int] = {}
    for wl, n in zip(config.rgb3.wavelengths_nm, plan.rays_per_wavelength(), strict=True):
        per_wavelength[wl] = per_wavelength.get(wl, 0) + n

    def rays(chunk_rays: int) -> Any:
        return iter_rgb3_rays(
            plan, scene, config.target, config.rgb3, seed=seed, chunk_rays=chunk_rays, frame=frame
        )

    return _Job(
        scene=scene,
        n_rays=plan.n_rays,
        rays=rays,
        rays_per_wavelength=per_wavelength,
        wavelengths_nm=sorted(per_wavelength),
        expected_flux=float("nan"),
        record={},
        notes=[],
    )


def _spectral_job(img: Image, config: ConvertConfig, seed: int, frame: int) -> _Job:
    import numpy as np

    from specsource.colourspace import linearise
    from specsource.sampling.spectral import iter_spectral_rays
    from specsource.sampling.spectral_plan import plan_spectral

    sp = config.spectral
    lin = linearise(
        img,
        colourspace=sp.colourspace,
        working_space=sp.working_space,
        nan=sp.nan,
        gamut=sp.gamut,
        white_luminance=sp.white_luminance,
        exposure_ev=sp.exposure,
    )
    scene = config.scene.resolve(img.width, img.height)
    rgb, mask = np.asarray(lin.rgb), np.asarray(lin.mask)
    if config.crop is not None:
        x, y, w, h = config.crop
        scene = crop_scene(scene, img.width, img.height, config.crop)
        rgb, mask = rgb[y : y + h, x : x + w], mask[y : y + h, x : x + w]
    if sp.downsample > 1:
        rgb, mask, scene = _downsample(rgb, mask, scene, sp.downsample)
    config.target.check_one_side_of(scene)
    plan, info = plan_spectral(
        rgb,
        mask,
        working_space=lin.working_space,
        white_luminance_cd_m2=lin.white_luminance_cd_m2,
        scene=scene,
        target=config.target,
        options=sp,
        photometric=config.units == "photometric",
    )
    notes = list(lin.warnings)
    if info.auto is not None:
        notes.append(info.auto.describe())
    if info.clipped_reflectance:
        notes.append(
            f"{info.clipped_reflectance} pixels above 1 were clipped for --interpretation reflectance"
        )
    record = {
        "spectral": {
            "bands": None if plan.bands is None else plan.bands.n,
            "band_edges_nm": None if plan.bands is None else plan.bands.edges_nm.tolist(),
            "continuous": plan.bands is None,
            "range_nm": list(plan.range_nm),
            "method": sp.method,
            "auto": None if info.auto is None else info.auto.as_dict(),
            "expected_power_W": info.power_W,
            "lit_pixels": info.lit_pixels,
            "upsample": info.upsample,
        },
        "colour": {
            "detection": lin.detection.as_dict(),
            "working_space": lin.working_space,
            "white_luminance_cd_m2": lin.white_luminance_cd_m2,
            "nan_pixels": lin.nan_pixels,
            "negative_pixels": lin.negative_pixels,
            "clipped_pixels": lin.clipped_pixels,
            "transparent_pixels": lin.transparent_pixels,
        },
    }

    def rays(chunk_rays: int) -> Any:
        return iter_spectral_rays(
            plan, scene, config.target, seed=seed, chunk_rays=chunk_rays, frame=frame
        )

    wavelengths = None if plan.bands is None else [float(v) for v in plan.bands.centres_nm]

    def finish() -> None:
        if plan.bands is None:
            return
        inexact = sum(m.unmatched for m in plan.match)
        worst = max((m.max_relative_error for m in plan.match), default=0.0)
        record["spectral"]["inexact_pixels"] = inexact
        record["spectral"]["max_relative_xyz_error"] = worst
        if inexact:
            notes.append(
                f"{inexact} of {info.lit_pixels} pixels had too few rays for the {plan.bands.n} bands "
                "their colour needs and keep unbiased but not colour-exact weights; "
                "raise --rays-per-pixel or use fewer --bands"
            )

    return _Job(
        scene=scene,
        n_rays=plan.n_rays,
        rays=rays,
        rays_per_wavelength={},
        wavelengths_nm=wavelengths,
        expected_flux=info.power_W,
        record=record,
        notes=notes,
        finish=finish,
    )


def _downsample(rgb: Any, mask: Any, scene: Any, f: int) -> tuple[Any, Any, Any]:
    """Average ``f × f`` blocks in linear light; incomplete edge blocks are dropped (and
    the scene shrinks with them, so pixels keep their place)."""
    import numpy as np

    hh, ww = rgb.shape[0] // f, rgb.shape[1] // f
    if hh == 0 or ww == 0:
        raise OptionError(
            "--downsample", f"{f} is larger than the {rgb.shape[1]} x {rgb.shape[0]} image"
        )
    scene = crop_scene(scene, rgb.shape[1], rgb.shape[0], (0, 0, ww * f, hh * f))
    lit = mask[: hh * f, : ww * f]
    block = np.where(lit[..., None], rgb[: hh * f, : ww * f], 0.0)
    out = block.reshape(hh, f, ww, f, 3).mean(axis=(1, 3))
    return out, lit.reshape(hh, f, ww, f).any(axis=(1, 3)) & (out.max(axis=2) > 0), scene
