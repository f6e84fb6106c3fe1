"""The staged pipeline: :func:`plan` an image into a :class:`Job`, then write its rays.

A job runs the stages of ``DESIGN.md`` §2 in order and keeps each one's result::

    image ──decode──▶ .image ──linearise──▶ .linear ──crop/downsample──▶ .region
          ──upsample──▶ .model ──allocate──▶ .allocation ──generate (any range)──▶ .rays()
          ──write──▶ .write(output)

Every stage is computed once, on first use, and timed (:attr:`Job.timings`); :func:`plan`
runs them up to the allocation, so that :attr:`Job.n_rays` and :meth:`Job.estimate` are
known before any ray is drawn.  rgb3 jobs (the manual's algorithm) have no ``.linear`` and
no ``.model``: they read the 8-bit code values.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from specsource._version import __version__
from specsource.config import ConvertConfig, build_config
from specsource.errors import OptionError

if TYPE_CHECKING:
    import numpy as np

    from specsource.colourspace.linearisation import LinearImage
    from specsource.geometry import Scene
    from specsource.imaging.image import Image
    from specsource.rays import RayBatch
    from specsource.spectra.image_model import ImageModel

__all__ = ["PLANNING_STAGES", "ConvertPlan", "ConvertResult", "Job", "Region", "StageHook", "plan"]

#: A stage-progress callback: ``(stage, done, total)``.
StageHook = Callable[[str, int, int], None]

#: The planning stages, in the order they run (rgb3 has no ``linearise`` nor ``upsample``).
PLANNING_STAGES = ("decode", "linearise", "region", "upsample", "allocate")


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
    planning_seconds
        Time the planning stages took (measured: :attr:`Job.timings`).
    remaining_seconds
        Time generation and writing will take (:mod:`specsource.costs`); None: unknown.
    disk_bytes
        Most bytes the conversion holds on the output's file system at once: the file, or
        the shuffle's temporary buckets (40 bytes a ray) while they are larger.
    free_bytes
        Free space of the output's file system, when an output was given.
    directory
        The output's directory (absolute), when an output was given.
    """

    n_rays: int
    rays_per_wavelength: dict[float, int]
    format: str
    estimated_bytes: int
    notes: list[str] = field(default_factory=list)
    planning_seconds: float = 0.0
    remaining_seconds: float | None = None
    disk_bytes: int = 0
    free_bytes: int | None = None
    directory: Path | None = None

    def estimated_seconds(self) -> float:
        """The conversion's wall time: planning (measured) plus generation and writing (modelled)."""
        if self.remaining_seconds is None:  # no model: docs/performance.md's ~2 M rays/s
            rate = 1.0e6 if self.format == "tracepro" else 2.0e6
            return self.planning_seconds + 0.5 + self.n_rays / rate
        return self.planning_seconds + self.remaining_seconds

    def check_space(self, output: str | Path) -> None:
        """Refuse an output that will not fit on its file system.

        Raises
        ------
        OptionError
            (``--output``) when :attr:`disk_bytes` exceed :attr:`free_bytes`.
        """
        need = max(self.disk_bytes, self.estimated_bytes)
        if self.free_bytes is not None and need > self.free_bytes:
            raise OptionError(
                "--output",
                f"{output} needs about {format_bytes(need)} but {self.directory} has "
                f"{format_bytes(self.free_bytes)} free",
            )


def format_bytes(n: float) -> str:
    """A size for people: ``3.2 GB``, ``89.4 MB``, ``12 kB`` (decimal units)."""
    if n >= 1e9:
        return f"{n / 1e9:.1f} GB"
    if n >= 1e6:
        return f"{n / 1e6:.1f} MB"
    return f"{n / 1e3:.0f} kB"


def free_space(directory: str | Path) -> int:
    """Free bytes of the file system holding ``directory`` (:func:`shutil.disk_usage`)."""
    return int(shutil.disk_usage(directory).free)


@dataclass(frozen=True)
class ConvertResult:
    """What :meth:`Job.write` (and :func:`specsource.convert`) wrote.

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


@dataclass(frozen=True, eq=False)
class Region:
    """The pixels that become the source, after crop and downsample, and where they are.

    Attributes
    ----------
    scene
        The scene those pixels cover.
    pixels : (H, W, 3) ndarray
        rgb3: 8-bit code values; spectral: linear working-space RGB.
    mask : (H, W) ndarray of bool, or None
        Spectral: pixels that emit.  rgb3: None (see ``alpha``).
    alpha : (H, W) ndarray, or None
        rgb3: the alpha channel, if any.
    """

    scene: Scene
    pixels: np.ndarray
    mask: np.ndarray | None = None
    alpha: np.ndarray | None = None


def plan(
    image: str | Path | Image,
    config: ConvertConfig | None = None,
    *,
    frame: int = 0,
    time_s: float | None = None,
    on_stage: StageHook | None = None,
    **options: Any,
) -> Job:
    """Plan the conversion of an image: decode, linearise, upsample and allocate its rays.

    Parameters
    ----------
    image
        Image file (or a decoded :class:`~specsource.imaging.image.Image`).
    config
        The job; or give options by name as keyword arguments
        (``scene_width=3000``, ``rays_per_pixel=150``...), not both.
    frame
        Frame of a video or multi-frame image (0-based).
    time_s
        Or the frame shown at this time of a video, seconds.
    on_stage
        Called as each stage starts and ends, see :class:`Job`.

    Returns
    -------
    Job
        With every stage up to the allocation computed: ``job.n_rays`` is known,
        no ray is drawn until :meth:`Job.rays` or :meth:`Job.write`.

    Raises
    ------
    specsource.errors.SpecsourceError
        Bad image or option.

    Examples
    --------
    >>> job = plan("data/examples/colorchecker.png", rays=20000, seed=1)  # doctest: +SKIP
    >>> job.n_rays, job.write("scene.sdf").total_flux  # doctest: +SKIP
    """
    job = Job(image, config, frame=frame, time_s=time_s, on_stage=on_stage, **options)
    job.allocation  # noqa: B018 - run the planning stages now
    return job


class Job:
    """A planned conversion; each stage's result is computed on first use and kept.

    Parameters
    ----------
    image, config, frame, time_s, **options
        As :func:`plan` (which also runs the planning stages at once).
    on_stage
        Stage progress: called with ``(stage, 0, 1)`` when a planning stage starts and
        ``(stage, 1, 1)`` when it ends, for ``decode`` (unless a decoded image was given),
        ``linearise`` (spectral), ``region``, ``upsample`` (spectral) and ``allocate``, in
        that order; then, from :meth:`write`, ``("write", done, total)`` as rays are
        generated and written (``total`` twice the ray count, as ``write``'s ``progress``).
        It only observes: the stages and their results are the same without it.
    frame_key
        The frame number keying the random streams and the file order (default: the
        decoded frame's index); an image sequence gives each file its number.

    Attributes
    ----------
    config : ConvertConfig
        The job's options.
    seed : int
        The job seed (drawn when the config has none).
    timings : dict of str to float
        Seconds per stage computed so far: ``decode``, ``linearise``, ``region``,
        ``upsample``, ``allocate``, and after :meth:`write` ``coefficients`` (jakob2019's
        deferred coefficient lookup, when the rays are first drawn), ``generate`` and
        ``write`` (a stage's time includes its first-use imports: it is what the user
        waits for).
    """

    def __init__(
        self,
        image: str | Path | Image,
        config: ConvertConfig | None = None,
        *,
        frame: int = 0,
        time_s: float | None = None,
        on_stage: StageHook | None = None,
        frame_key: int | None = None,
        **options: Any,
    ) -> None:
        from specsource.parallel.warmup import start_warmup
        from specsource.sampling.seed import resolve_seed

        start_warmup()  # numba's start-up beside the decode

        if config is not None and options:
            raise OptionError(
                f"--{next(iter(options)).replace('_', '-')}", "give a config or options, not both"
            )
        self.config: ConvertConfig = build_config(options) if config is None else config
        self.seed: int = resolve_seed(self.config.seed)
        self.timings: dict[str, float] = {}
        self._source = image
        self._frame = frame
        self._time_s = time_s
        self._frame_key = frame_key
        self._post_notes: list[str] = []
        self._plan_notes: list[str] = []
        self._post_record: dict[str, Any] = {}
        self._on_stage = on_stage

    @property
    def spectral(self) -> bool:
        """True for the spectral mode, False for rgb3."""
        return self.config.mode == "spectral"

    # -- stages -----------------------------------------------------------------------------

    @contextmanager
    def _stage(self, name: str) -> Iterator[None]:
        """Time one stage into :attr:`timings` and tell :attr:`_on_stage` it starts and ends."""
        if self._on_stage is not None:
            self._on_stage(name, 0, 1)
        t0 = time.perf_counter()
        yield
        self.timings[name] = time.perf_counter() - t0
        if self._on_stage is not None:
            self._on_stage(name, 1, 1)

    @cached_property
    def image(self) -> Image:
        """The decoded image (stage 1, :mod:`specsource.imaging`)."""
        from specsource.imaging.image import Image

        if isinstance(self._source, Image):
            return self._source
        with self._stage("decode"):
            from specsource.imaging.decode import read_image

            opts = self.config.image
            img = read_image(
                self._source,
                frame=self._frame,
                time_s=self._time_s,
                layer=opts.layer if self.spectral else None,
                spectral_units=opts.spectral_units if self.spectral else None,
                ignore_spectra=opts.ignore_spectra,
            )
        return img

    @property
    def measured(self) -> bool:
        """True when the rays carry the file's measured spectra (a spectral image in
        spectral mode, ``--ignore-spectra`` not given): no linearisation, no upsampling."""
        return self.spectral and self.image.spectral is not None

    @property
    def frame(self) -> int:
        """The frame converted: the key of its random streams and file order (the decoded
        frame of a video, or the ``frame_key`` given, e.g. a sequence's frame number)."""
        if self._frame_key is not None:
            return int(self._frame_key)
        return int(self.image.frame)

    def __getstate__(self) -> dict[str, Any]:
        """The job for pickling (:mod:`specsource.scale` ships planned jobs to workers):
        every computed stage, without the stage hook and the ray generator (rebuilt on
        first use; it holds a lock)."""
        state = self.__dict__.copy()
        state.pop("_generator", None)
        state["_on_stage"] = None
        return state

    @cached_property
    def linear(self) -> LinearImage | None:
        """Linear working-space RGB (stage 2, :mod:`specsource.colourspace`); None in rgb3.

        A file is decoded with the config's layer; an image given decoded is linearised
        with it (its other layers and parts stay in :attr:`image`).
        """
        if not self.spectral or self.measured:
            return None
        img = self.image
        with self._stage("linearise"):
            from specsource.colourspace import linearise
            from specsource.imaging.image import Image

            c = self.config.colour
            lin = linearise(
                img,
                colourspace=c.colourspace,
                working_space=c.working_space,
                nan=c.nan,
                gamut=c.gamut,
                white_luminance=c.white_luminance,
                exposure_ev=c.exposure,
                layer=self.config.image.layer if isinstance(self._source, Image) else None,
            )
        return lin

    @cached_property
    def region(self) -> Region:
        """The pixels that become the source and the scene they cover (crop, downsample)."""
        img, cfg = self.image, self.config
        lin = self.linear
        with self._stage("region"):
            region = self._crop_downsample(img, lin, cfg)
        return region

    def _crop_downsample(self, img: Image, lin: LinearImage | None, cfg: ConvertConfig) -> Region:
        import warnings

        import numpy as np

        from specsource.errors import SpecsourceWarning
        from specsource.imaging.region import crop_region, downsample
        from specsource.planning_checks import geometry_warnings, rgb3_code_values

        scene = cfg.scene.resolve(img.width, img.height)
        for message in geometry_warnings(scene, cfg.target, img.width, img.height):
            warnings.warn(message, SpecsourceWarning, stacklevel=2)
        crop = cfg.image.crop
        if self.measured:  # the cube is read by the model stage, strip by strip
            from specsource.imaging.region import crop_scene
            from specsource.spectra.measured import measured_scene_window

            if crop is not None:
                scene = crop_scene(scene, img.width, img.height, crop)
            (_, _, w, h), rows, cols = measured_scene_window(
                img.width, img.height, crop, cfg.image.downsample
            )
            scene = crop_scene(
                scene, *(crop[2:] if crop else (img.width, img.height)), (0, 0, w, h)
            )
            region = Region(scene=scene, pixels=np.zeros((rows, cols, 0), np.float32))
        elif lin is None:
            code, alpha, self._plan_notes[:] = rgb3_code_values(img, cfg.colour.nan)
            if crop is not None:
                code, alpha, scene = crop_region(code, alpha, scene, crop)
            region = Region(scene=scene, pixels=code, alpha=alpha)
        else:
            rgb, mask = np.asarray(lin.rgb), np.asarray(lin.mask)
            if crop is not None:
                rgb, mask_or_none, scene = crop_region(rgb, mask, scene, crop)
                assert mask_or_none is not None
                mask = mask_or_none
            if cfg.image.downsample > 1:
                rgb, mask, scene = downsample(rgb, mask, scene, cfg.image.downsample)
            region = Region(scene=scene, pixels=rgb, mask=mask)
        cfg.target.check_one_side_of(region.scene)
        return region

    @property
    def scene(self) -> Scene:
        """The scene the converted pixels cover."""
        return self.region.scene

    @cached_property
    def model(self) -> ImageModel | None:
        """The pixels' spectra (stage 3, :mod:`specsource.spectra`); None in rgb3."""
        if not self.spectral:
            return None
        if self.measured:
            return self._measured_model()
        lin, region = self.linear, self.region
        assert lin is not None and region.mask is not None
        with self._stage("upsample"):
            from specsource.spectra.image_model import upsample_image

            model = upsample_image(
                region.pixels,
                region.mask,
                working_space=lin.working_space,
                white_luminance_cd_m2=lin.white_luminance_cd_m2,
                options=self.config.upsampling,
            )
        return model

    def _measured_model(self) -> ImageModel:
        """The file's measured spectra as the model (:mod:`specsource.spectra.measured`)."""
        cube, cfg = self.image.spectral, self.config
        self.region  # noqa: B018 - the crop and downsample checks first
        assert cube is not None
        with self._stage("upsample"):
            from specsource.spectra.measured import measured_image

            c, u = cfg.colour, cfg.upsampling
            model = measured_image(
                cube,
                crop=cfg.image.crop,
                downsample=cfg.image.downsample,
                nan=c.nan,
                gamut=c.gamut,
                exposure_ev=c.exposure,
                white_luminance_cd_m2=c.white_luminance,
                interpretation=u.interpretation,
                illuminant=u.illuminant,
                colourspace=c.working_space,
            )
        return model

    @cached_property
    def allocation(self) -> Any:
        """Rays per pixel (and bands): an ``Rgb3Plan`` or a ``SpectralPlan`` (stage 4,
        :mod:`specsource.sampling`)."""
        region, model = self.region, self.model
        cfg = self.config
        with self._stage("allocate"):
            if model is None:
                from specsource.sampling.rgb3 import plan_rgb3

                allocation: Any = plan_rgb3(region.pixels, region.alpha, cfg.rgb3)
                self._info = None
                if not cfg.allow_empty:
                    from specsource.planning_checks import check_rgb3_plan

                    check_rgb3_plan(
                        allocation, region.pixels, region.alpha, scene=region.scene,
                        target=cfg.target, path=str(self.image.path), cropped=cfg.image.crop is not None,
                    )  # fmt: skip
            else:
                from specsource.sampling.spectral_plan import plan_spectral

                allocation, self._info = plan_spectral(
                    model,
                    scene=region.scene,
                    target=cfg.target,
                    budget=cfg.budget,
                    wavelengths=cfg.wavelengths,
                    sampling=cfg.sampling,
                    photometric=cfg.units == "photometric",
                )
                if not cfg.allow_empty:
                    from specsource.planning_checks import check_spectral_plan

                    check_spectral_plan(
                        allocation.counts, self._info, budget=cfg.budget, scene=region.scene,
                        target=cfg.target, path=str(self.image.path),
                        cropped=cfg.image.crop is not None, units=cfg.units,
                    )  # fmt: skip
        return allocation

    # -- what the plan says -----------------------------------------------------------------

    @property
    def n_rays(self) -> int:
        """Rays the job generates (zero-flux rays excepted)."""
        return int(self.allocation.n_rays)

    @property
    def rays_per_wavelength(self) -> dict[float, int]:
        """rgb3: rays per wavelength, nm → count; empty in spectral mode."""
        if self.spectral:
            return {}
        out: dict[float, int] = {}
        counts = self.allocation.rays_per_wavelength()
        for wl, n in zip(self.config.rgb3.wavelengths_nm, counts, strict=True):
            out[wl] = out.get(wl, 0) + n
        return out

    @property
    def wavelengths_nm(self) -> list[float] | None:
        """The distinct wavelengths of the rays, or None for a continuous spectrum."""
        if not self.spectral:
            return sorted(self.rays_per_wavelength)
        bands = self.allocation.bands
        return None if bands is None else [float(v) for v in bands.centres_nm]

    @property
    def expected_flux(self) -> float:
        """Spectral: the expected total power through the target (W or lm); rgb3: NaN."""
        self.allocation  # noqa: B018
        return float("nan") if self._info is None else float(self._info.power_W)

    @property
    def notes(self) -> list[str]:
        """What the planning (and, after writing, the sampler) decided or had to assume."""
        self.allocation  # noqa: B018
        notes: list[str] = list(self._plan_notes)
        info = self._info
        if info is not None:
            if self.linear is not None:
                notes.extend(self.linear.warnings)
            if self.model is not None:
                notes.extend(self.model.notes)
            notes.extend(info.notes)
            if info.auto is not None:
                notes.append(info.auto.describe())
            if info.clipped_reflectance:
                notes.append(
                    f"{info.clipped_reflectance} pixels above 1 were clipped for "
                    "--interpretation reflectance"
                )
        return notes + self._post_notes

    @property
    def record(self) -> dict[str, Any]:
        """The mode's part of the sidecar record (``spectral`` and ``colour``; empty in rgb3)."""
        self.allocation  # noqa: B018
        info, lin = self._info, self.linear
        if info is None or (lin is None and not self.measured):
            return {}
        p = self.allocation
        spectral = {
            "bands": None if p.bands is None else p.bands.n,
            "band_edges_nm": None if p.bands is None else p.bands.edges_nm.tolist(),
            "continuous": p.bands is None,
            "range_nm": list(p.range_nm),
            "method": "measured" if self.measured else self.config.upsampling.method,
            "auto": None if info.auto is None else info.auto.as_dict(),
            "expected_power_W": info.power_W,
            "lit_pixels": info.lit_pixels,
            "upsample": info.upsample,
            **self._post_record,
        }
        if lin is None:  # measured spectra: no colour stage; "upsample" records the file's spectra
            assert self.model is not None and self.model.measured is not None
            return {"spectral": spectral | {"measured": self.model.measured}}
        colour = {
            "detection": lin.detection.as_dict(),
            "working_space": lin.working_space,
            "white_luminance_cd_m2": lin.white_luminance_cd_m2,
            "nan_pixels": lin.nan_pixels,
            "negative_pixels": lin.negative_pixels,
            "clipped_pixels": lin.clipped_pixels,
            "transparent_pixels": lin.transparent_pixels,
        }
        return {"spectral": spectral, "colour": colour}

    @property
    def kind(self) -> str:
        """``rgb3``, ``continuous`` or ``bands``: what the generator's cost per ray depends on."""
        if not self.spectral:
            return "rgb3"
        return "continuous" if self.allocation.bands is None else "bands"

    @property
    def lit_pixels(self) -> int:
        """Pixels of the region that may get rays (spectral: that emit; rgb3: all)."""
        self.allocation  # noqa: B018
        if self._info is not None:
            return int(self._info.lit_pixels)
        px = self.region.pixels
        return int(px.shape[0] * px.shape[1])

    def estimate(self, format: str | None = None, output: str | Path | None = None) -> ConvertPlan:
        """The ray count, size and time a file of ``format`` (default: the config's) will take.

        Parameters
        ----------
        format
            Output format name (default: the config's, else ``npy``).
        output
            The ray file to be written: the plan then holds the free space of its directory.

        Returns
        -------
        ConvertPlan
            Its time is the planning stages' measured time plus generation and writing
            modelled by :func:`specsource.costs.remaining_seconds`.
        """
        from specsource.costs import lookup_seconds, remaining_seconds
        from specsource.formats import bytes_per_ray

        fmt = format or self.config.format or "npy"
        n = self.n_rays
        nbytes = n * bytes_per_ray(fmt)
        directory = free = None
        if output is not None:
            directory = Path(output).parent.resolve()
            free = free_space(directory)
        return ConvertPlan(
            n_rays=n,
            rays_per_wavelength=self.rays_per_wavelength,
            format=fmt,
            estimated_bytes=nbytes,
            notes=self.notes,
            planning_seconds=sum(self.timings.get(k, 0.0) for k in PLANNING_STAGES),
            remaining_seconds=remaining_seconds(self.kind, fmt, n, self.lit_pixels)
            + lookup_seconds(self._pending_pixels()),
            disk_bytes=nbytes,  # the generator needs no temporary files (partition-free order)
            free_bytes=free,
            directory=directory,
        )

    def _pending_model(self) -> Any:
        """The spectral model if its coefficient lookup is deferred and still to run, else
        None."""
        model: Any = self.model.model if self.model is not None else None
        return model if getattr(model, "pending", False) else None

    def _pending_pixels(self) -> int:
        """Pixels whose coefficients are still to be looked up (0 when none are deferred)."""
        model = self._pending_model()
        return 0 if model is None else len(model)

    # -- rays -------------------------------------------------------------------------------

    @cached_property
    def _generator(self) -> Any:
        """The ray generator of the plan: any range of the file on its own."""
        cfg, region = self.config, self.region
        if self.spectral:
            from specsource.sampling.spectral import SpectralGenerator

            self._resolve_coefficients()

            return SpectralGenerator(
                self.allocation, region.scene, cfg.target, seed=self.seed, frame=self.frame
            )
        from specsource.sampling.rgb3 import Rgb3Generator

        return Rgb3Generator(
            self.allocation, region.scene, cfg.target, cfg.rgb3, seed=self.seed, frame=self.frame
        )

    def _resolve_coefficients(self) -> None:
        """Run the model's deferred coefficient lookup (jakob2019: a plan needs only its
        integrals), timed as the ``coefficients`` stage."""
        model = self._pending_model()
        if model is not None:
            with self._stage("coefficients"):
                model.resolve()

    def _generated(self, start: int, stop: int) -> RayBatch:
        """File positions ``start:stop``, generated on their own (DESIGN.md §7)."""
        return self._generator.rays(start, stop)

    def _file_order(
        self,
        start: int = 0,
        stop: int | None = None,
        *,
        progress: Callable[[int], None] | None = None,
    ) -> Iterator[RayBatch]:
        """The rays ``start:stop`` in file order, in chunks of ``config.chunk_rays``, produced
        range by range on the generator threads (no pass over the other rays)."""
        from specsource.sampling import order

        stop = self.n_rays if stop is None else min(int(stop), self.n_rays)
        start = min(max(0, int(start)), stop)
        whole = start == 0 and stop == self.n_rays
        generator = self._generator
        t0 = time.perf_counter()
        spent = 0.0
        it = order.in_file_order(
            lambda r: generator.rays(*r), start, stop, chunk_rays=self.config.chunk_rays
        )
        while True:
            try:
                batch = next(it)
            except StopIteration:
                break
            finally:
                spent += time.perf_counter() - t0
            if progress is not None:
                progress(len(batch))
            yield batch
            t0 = time.perf_counter()
        if whole:
            self.timings["generate"] = spent
        self._finish()

    def rays(self, start: int = 0, stop: int | None = None) -> Iterator[RayBatch]:
        """The rays in file order, ``start`` to ``stop`` (default: all), in chunks.

        Only that range is generated: any range of the file can be produced on its own,
        in any order, and its rays are those of the whole file at those positions.

        Parameters
        ----------
        start, stop
            Ray indices of the output file (any prefix is an unbiased subsample).

        Yields
        ------
        RayBatch
            At most ``config.chunk_rays`` rays each.
        """
        yield from self._file_order(start, stop)

    def _finish(self, report: Any = None) -> None:
        """After generation: band mode reports the pixels whose colour could not be exact
        (``report``: a ``MatchReport`` of rays generated elsewhere, e.g. on workers)."""
        p = self.allocation
        if not self.spectral or p.bands is None:
            return
        p.match[:] = [self._generator.match_report() if report is None else report]
        inexact = sum(m.unmatched for m in p.match)
        worst = max((m.max_relative_error for m in p.match), default=0.0)
        self._post_record.update(inexact_pixels=inexact, max_relative_xyz_error=worst)
        self._post_notes[:] = [n for n in self._post_notes if "not colour-exact weights" not in n]
        if inexact:
            assert self._info is not None
            n, lit = p.bands.n, self._info.lit_pixels
            if n == 1:
                note = (
                    f"{inexact} of {lit} pixels keep unbiased but not colour-exact weights: one "
                    "band cannot carry a colour; use --bands 3 or more"
                )
            else:
                note = (
                    f"{inexact} of {lit} pixels had too few rays for the {n} bands their colour "
                    "needs and keep unbiased but not colour-exact weights; give every lit pixel "
                    "at least N rays with --min-rays-per-pixel N, raise --rays-per-pixel or "
                    f"--rays, or use {'more' if n <= 3 else 'fewer'} --bands"
                )
            self._post_notes.append(note)

    # -- writing ----------------------------------------------------------------------------

    def output_format(self, output: str | Path) -> str:
        """The format ``output`` will be written in (the config's, else from its suffix).

        Raises
        ------
        OptionError
            Unknown format or suffix, a missing output directory, or an output (or sidecar)
            path that is not a regular file or is the input.
        """
        from specsource.formats import check_output, infer_format, sidecar_path
        from specsource.imaging.image import Image

        output = Path(output)
        fmt = infer_format(output, self.config.format)
        if not output.parent.is_dir():
            raise OptionError("--output", f"{output}: directory {output.parent} does not exist")
        source = self._source.path if isinstance(self._source, Image) else self._source
        check_output(output, sidecar=sidecar_path(output), protect=(source,))
        return fmt

    def write(
        self,
        output: str | Path,
        *,
        progress: Callable[[int, int], None] | None = None,
    ) -> ConvertResult:
        """Generate the rays and write them, with a JSON sidecar (stages 5 and 6).

        Parameters
        ----------
        output
            Ray file; its suffix picks the format unless the config names one.
        progress
            Called with ``(work_done, work_total)``: ``work_total`` is twice the ray
            count (each ray is generated, then written).

        Returns
        -------
        ConvertResult
        """
        from specsource.formats import open_writer
        from specsource.planning_checks import dropped_rays

        start = time.perf_counter()
        output = Path(output)
        fmt = self.output_format(output)
        img = self.image
        total_work = 2 * self.n_rays
        done = 0

        def step(n: int) -> None:
            nonlocal done
            done += n
            if progress is not None:
                progress(done, total_work)
            if self._on_stage is not None:
                self._on_stage("write", done, total_work)

        rays = self._file_order(progress=step)

        dropped: list[str] = []

        def sidecar_record(summary: Any) -> dict[str, Any]:
            # called by the writer at close; it adds the file's name, size and SHA-256.
            # Raising here aborts the write: nothing is left under the output's name.
            note = dropped_rays(
                self.n_rays, summary.n_rays, output, allow_empty=self.config.allow_empty
            )
            dropped[:] = [] if note is None else [note]
            return self.sidecar_record(output, fmt, summary)

        t_write = time.perf_counter()
        with open_writer(
            output, fmt, metadata=sidecar_record, protect=(img.path,), **self.writer_options(fmt)
        ) as writer:
            for batch in rays:
                writer.write(batch)
                step(len(batch))
        self.timings["write"] = (
            time.perf_counter()
            - t_write
            - self.timings.get("generate", 0.0)
            - self.timings.get("coefficients", 0.0)
        )
        self._post_notes.extend(dropped)
        summary = writer.summary
        sidecar = summary.sidecar
        return ConvertResult(
            path=output,
            sidecar=sidecar,
            format=fmt,
            n_rays=summary.n_rays,
            total_flux=summary.total_flux,
            seed=self.seed,
            rays_per_wavelength=self.rays_per_wavelength,
            seconds=time.perf_counter() - start,
            frame=self.frame,
            notes=self.notes,
        )

    def writer_options(self, fmt: str) -> dict[str, Any]:
        """The writer's options for a file of format ``fmt`` (:func:`~specsource.formats.open_writer`
        keywords besides the path, ``metadata`` and ``protect``)."""
        cfg, img = self.config, self.image
        description = (
            cfg.description or f"specsource {__version__} {cfg.mode}: {Path(img.path).name}"
        )
        options: dict[str, Any] = {"description": description, "units": cfg.units}
        if (
            fmt == "tm25"
        ):  # the TM-25 header records the wavelengths and its text fields the provenance
            options |= {
                "wavelengths_nm": self.wavelengths_nm,
                "data_reference": str(img.path),
                "additional_info": self._options_record(),
            }
        return options

    def _options_record(self) -> dict[str, Any]:
        return self.config.to_dict() | self.region.scene.to_dict() | {"seed": self.seed}

    def sidecar_record(self, output: str | Path, fmt: str, summary: Any) -> dict[str, Any]:
        """The sidecar's record of the file ``output`` whose writer's summary is ``summary``
        (the writer adds the file's name, size and SHA-256)."""
        cfg, img, scene = self.config, self.image, self.region.scene
        return {
            "specsource": __version__,
            "file": Path(output).name,
            "format": fmt,
            "created": _created(),
            "image": {
                "path": str(img.path),
                "width": img.width,
                "height": img.height,
                "format": img.format,
                "bit_depth": img.bit_depth,
                "frame": img.frame,
                "crop": list(cfg.image.crop) if cfg.image.crop else None,
            },
            "mode": cfg.mode,
            "seed": self.seed,
            "options": self._options_record(),
            "scene": scene.to_dict(),
            "target": cfg.target.to_dict(),
            **self.record,
            "n_rays": summary.n_rays,
            "total_flux": summary.total_flux,
            "units": cfg.units,
            "rays_per_wavelength": _wavelength_record(self.rays_per_wavelength, summary),
        }

    def dry_run(self, output: str | Path) -> ConvertResult:
        """What :meth:`write` would report, without drawing a ray (``--dry-run``)."""
        fmt = self.output_format(output)
        return ConvertResult(
            path=Path(output),
            sidecar=None,
            format=fmt,
            n_rays=self.n_rays,
            total_flux=self.expected_flux,
            seed=self.seed,
            rays_per_wavelength=self.rays_per_wavelength,
            frame=self.frame,
            notes=self.notes,
            written=False,
        )


def _created() -> str:
    """The sidecar's ``created`` time: ``SOURCE_DATE_EPOCH`` when set (reproducible files, as
    the TM-25 header), else now; ISO 8601 in UTC."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = datetime.fromtimestamp(int(epoch), UTC) if epoch.isdigit() else datetime.now(UTC)
    return when.isoformat(timespec="seconds")


def _wavelength_record(per_wavelength: dict[float, int], summary: Any) -> dict[str, Any]:
    if per_wavelength:
        return {f"{k:g}": v for k, v in per_wavelength.items()}
    wl = [float(v) for v in summary.wavelengths_nm]
    if getattr(summary, "wavelengths_complete", False):
        return {"distinct_nm": wl}
    return {"min_nm": min(wl) if wl else None, "max_nm": max(wl) if wl else None}
