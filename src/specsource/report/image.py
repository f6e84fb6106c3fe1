"""What an image holds, and the linear RGB it becomes (``specsource info``).

:func:`image_info` gives the file's size, depth, channels and frames, the detected colour
space with the rule that fired, and the range of the linearised working-space RGB with the
policy counts, as one JSON-friendly mapping whose first keys are :data:`INFO_KEYS`.  The
image is decoded and linearised by a :class:`specsource.job.Job`, as ``convert``'s spectral
mode does it; unlike ``convert``, NaN/Inf samples are counted rather than refused (``nan``
defaults to ``"zero"`` here).

:func:`upsampling_report` (``info --upsampling``) says how many pixels the default spectral
model cannot reach and the worst ΔE00 (issue 4, item 4).  It is opt-in: about 27 s for a
4K image on 2 cores.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from specsource.report._options import given_options, group_options

if TYPE_CHECKING:
    from specsource.colourspace.linearisation import LinearImage
    from specsource.imaging.image import Image
    from specsource.imaging.spectral import SpectralCube

__all__ = ["IMAGE_OPTIONS", "INFO_KEYS", "image_info", "spectral_info", "upsampling_report"]

#: The keys :func:`image_info` (``info --json``) always gives first (issue 3, item 6), in order.
INFO_KEYS = (
    "format",
    "width",
    "height",
    "channels",
    "bit_depth",
    "frames",
    "colourspace",
    "rule",
    "transfer",
    "working_space",
    "linear_min",
    "linear_max",
    "linear_mean",
    "nan_pixels",
    "negative_pixels",
    "clipped_pixels",
)

#: The options :func:`image_info` takes by name (those of the decode and linearise stages).
IMAGE_OPTIONS = ("layer", "spectral-units", "ignore-spectra", *group_options("colour"))

#: The note of a spectral image while measured spectra are not converted to rays.
CONVERTED = "convert uses the measured spectra"


def image_info(
    image: str | Path | Image,
    *,
    frame: int = 0,
    time_s: float | None = None,
    upsampling: bool = False,
    **options: Any,
) -> dict[str, Any]:
    """The facts ``specsource info`` prints, as a JSON-friendly mapping.

    Parameters
    ----------
    image
        Image or video file (or a decoded :class:`~specsource.imaging.image.Image`).
    frame, time_s
        Which frame, or the frame shown ``time_s`` seconds into a video.
    upsampling
        Also check every pixel against the default spectral model and add the key
        ``upsampling`` (see :func:`upsampling_report`; costs seconds per megapixel).
    **options
        Options of the decode and linearise stages, by name as for :func:`specsource.plan`
        (:data:`IMAGE_OPTIONS`): ``layer`` (OpenEXR layer or part, or a spectral layer
        ``S0``/``T``), ``spectral_units``, ``ignore_spectra``, ``colourspace``,
        ``working_space`` (default ``"sRGB"``), ``nan`` (default ``"zero"`` here, so that
        NaNs are counted, not refused), ``gamut``, ``white_luminance``, ``exposure`` (EV).
        ``None`` means the default.

    Returns
    -------
    dict
        :data:`INFO_KEYS` first — ``linear_min``/``linear_max``/``linear_mean`` are
        per-channel (R, G, B) statistics of the emitted working-space RGB — then ``path``,
        ``frame``, ``channel_names``, ``is_float``, ``assumed``, ``primaries``, ``white``,
        ``colourspace_details``, ``white_luminance_cd_m2``, ``exposure_ev``, ``alpha``,
        ``transparent_pixels``, ``emitting_pixels``, ``layer``, ``layers``, ``warnings``,
        and ``video`` (codec, frame rate, time, duration, YUV matrix and range) for video
        files; ``upsampling`` when asked.  The file facts (``channels``, ``layers``...) are
        those of the whole file, the linear ones those of ``layer``.  ``spectral`` is None,
        or for a spectral image (spectral OpenEXR, ENVI cube) the facts of its spectra (see
        :func:`spectral_info`); ``channels`` then counts the file's other channels (an
        EXR's RGB preview; 0 for ENVI) and, without them, the linear keys are None.

    Raises
    ------
    OptionError
        For an option that is not one of :data:`IMAGE_OPTIONS`, or a bad value.
    ImageError
        For an unreadable image, or NaN/Inf under ``nan="error"``.

    Examples
    --------
    >>> info = image_info("data/examples/colorchecker.png")  # doctest: +SKIP
    >>> info["colourspace"], info["width"], info["linear_max"]  # doctest: +SKIP
    """
    from dataclasses import replace

    from specsource.config import build_config
    from specsource.imaging.decode import read_image
    from specsource.imaging.image import Image
    from specsource.imaging.layers import list_layers
    from specsource.job import Job

    given = {"nan": "zero"} | given_options(options, IMAGE_OPTIONS, "image_info")
    layer = given.pop("layer", None)
    config = build_config(given)
    if not isinstance(image, Image):  # with the spectral options the job does not pass yet
        image_options = config.image
        image = read_image(
            image,
            frame=frame,
            time_s=time_s,
            spectral_units=image_options.spectral_units,
            ignore_spectra=image_options.ignore_spectra,
        )
        source: str | Path | Image = str(image.path)
    else:
        source = image
    job = Job(image, config)
    img = job.image  # the whole file: its channels and layers
    layers = list_layers(img)
    cube = img.spectral
    if cube is not None and layer is not None and str(layer) in cube.components:
        img, layer = replace(img, spectral=cube.with_component(str(layer))), None
        job = Job(img, config)
    if layer is not None:  # that layer of the decoded file, linearised
        job = Job(img, build_config(given | {"layer": layer}))
    has_colour = img.spectral is None or any(i != img.alpha_index for i in range(img.channels))
    # the RGB channels' facts: a spectral image's job converts its spectra (no .linear)
    lin = Job(replace(img, spectral=None), job.config).linear if has_colour else None
    notes = list(img.spectral.notes) if img.spectral is not None else []
    if img.spectral is not None:
        notes.append(
            f"{CONVERTED} (--ignore-spectra converts the RGB channels)"
            if has_colour
            else f"{CONVERTED}; the file has no RGB channels"
        )
    if "specsource:spectral_ignored" in img.metadata:
        notes.append(str(img.metadata["specsource:spectral_ignored"]))
    out: dict[str, Any] = _linear_facts(img, lin, config.colour.working_space)
    out.update(
        {
            "path": str(img.path) if source is img else str(source),
            "frame": img.frame,
            "channel_names": list(img.channel_names),
            "is_float": img.is_float,
        }
    )
    out.update(_linear_details(lin))
    out["layers"] = [name for name in layers if name] or None
    out["spectral"] = None if img.spectral is None else spectral_info(img.spectral)
    out["warnings"] = notes + ([] if lin is None else list(lin.warnings))
    md = img.metadata
    if "video:codec" in md:
        out["video"] = {
            "codec": md.get("video:codec"),
            "pix_fmt": md.get("video:pix_fmt"),
            "fps": md.get("video:fps"),
            "time_s": md.get("video:time_s"),
            "duration_s": md.get("video:duration_s"),
            "yuv_matrix": md.get("video:yuv_matrix"),
            "yuv_range": md.get("video:yuv_range"),
            "tags": [
                md.get("video:color_primaries"),
                md.get("video:color_trc"),
                md.get("video:colorspace"),
                md.get("video:color_range"),
            ],
        }
    if upsampling:
        out["upsampling"] = None if lin is None else upsampling_report(lin)
    return out


def _linear_facts(img: Image, lin: LinearImage | None, working_space: str) -> dict[str, Any]:
    """The :data:`INFO_KEYS`, linear ones None without a linearised image."""
    out: dict[str, Any] = {
        "format": img.format,
        "width": img.width,
        "height": img.height,
        "channels": img.channels,
        "bit_depth": img.bit_depth,
        "frames": img.frames,
    }
    if lin is None:
        out.update(dict.fromkeys(INFO_KEYS[len(out) :]))
        out["working_space"] = working_space
        return out
    rgb = lin.rgb.reshape(-1, 3).astype(np.float64)
    det = lin.detection
    out.update(
        {
            "colourspace": det.name,
            "rule": det.rule,
            "transfer": det.transfer,
            "working_space": lin.working_space,
            "linear_min": rgb.min(axis=0).tolist(),
            "linear_max": rgb.max(axis=0).tolist(),
            "linear_mean": rgb.mean(axis=0).tolist(),
            "nan_pixels": lin.nan_pixels,
            "negative_pixels": lin.negative_pixels,
            "clipped_pixels": lin.clipped_pixels,
        }
    )
    return out


def _linear_details(lin: LinearImage | None) -> dict[str, Any]:
    if lin is None:
        keys = "assumed primaries white colourspace_details white_luminance_cd_m2 exposure_ev"
        return dict.fromkeys(f"{keys} alpha transparent_pixels emitting_pixels layer".split())
    det = lin.detection
    return {
        "assumed": det.assumed,
        "primaries": None if det.primaries is None else [list(p) for p in det.primaries],
        "white": None if det.white is None else list(det.white),
        "colourspace_details": det.details,
        "white_luminance_cd_m2": lin.white_luminance_cd_m2,
        "exposure_ev": lin.exposure_ev,
        "alpha": lin.alpha_mode,
        "transparent_pixels": lin.transparent_pixels,
        "emitting_pixels": int(np.count_nonzero(lin.mask)),
        "layer": lin.layer,
    }


def spectral_info(cube: SpectralCube) -> dict[str, Any]:
    """The facts of a spectral image's spectra, as ``info`` reports them (key ``spectral``).

    Parameters
    ----------
    cube
        :attr:`Image.spectral <specsource.imaging.image.Image.spectral>`.

    Returns
    -------
    dict
        ``layout`` (``"fichet2021"``, ``"envi"``), ``component`` (``"S0"``, ``"T"``, ``""``
        for ENVI), ``components`` (every spectral layer of the file), ``quantity``
        (``"radiance"``, ``"reflectance"``), ``count``, ``min_nm``, ``max_nm``,
        ``step_nm`` (None when uneven), ``uneven``, ``units`` (as stated),
        ``units_source`` (``file``, ``option``, ``assumed``), ``scale`` (to
        W·m⁻²·sr⁻¹·nm⁻¹), ``stored_type``, ``value_min``, ``value_max`` (finite values,
        scaled), ``nan_samples``, ``nan_pixels``, ``negative_samples``,
        ``negative_pixels``, ``wavelengths_nm``, ``summary`` (one line).  The value
        statistics read the cube once, strip by strip.
    """
    stats = cube.summary()
    wl = cube.wavelengths_nm
    step = cube.step_nm
    return {
        "layout": cube.layout,
        "component": cube.component,
        "components": list(cube.components),
        "quantity": cube.quantity,
        "count": cube.n_wavelengths,
        "min_nm": float(wl[0]),
        "max_nm": float(wl[-1]),
        "step_nm": step,
        "uneven": step is None and wl.size > 1,
        "units": cube.units,
        "units_source": cube.units_source,
        "scale": cube.scale,
        "stored_type": cube.stored_type,
        "value_min": None if np.isnan(stats.minimum) else stats.minimum,
        "value_max": None if np.isnan(stats.maximum) else stats.maximum,
        "nan_samples": stats.nan_samples,
        "nan_pixels": stats.nan_pixels,
        "negative_samples": stats.negative_samples,
        "negative_pixels": stats.negative_pixels,
        "wavelengths_nm": wl.tolist(),
        "summary": cube.describe(),
    }


def upsampling_report(linear: LinearImage, method: str = "jakob2019") -> dict[str, Any]:
    """How well the default spectral model reaches a linearised image's colours.

    The model is the one ``convert`` uses by default: ``method`` in emission mode in the
    working space, with the gamut check on (also for sRGB, where ``convert`` skips it): the
    report of :func:`~specsource.spectra.upsample_coefficients` (``.report.as_dict()``).

    Parameters
    ----------
    linear
        The linearised image (:attr:`specsource.job.Job.linear`).
    method
        The upsampling method.

    Returns
    -------
    dict
        ``method``, ``colourspace``, ``mode``, ``pixels`` (checked, all pixels),
        ``unreachable_pixels`` (ΔE00 above ``delta_E_threshold``), ``worst_delta_E``
        (ΔE00, colour at ``Y = 1``), ``delta_E_threshold``, ``notes``, ``seconds``.

    Raises
    ------
    OptionError
        If the working space has no spectral model (ACES2065-1).
    """
    from specsource.colourspace.spaces import resolve_colourspace
    from specsource.errors import OptionError
    from specsource.spectra import upsample_coefficients

    try:
        space = resolve_colourspace(linear.working_space)
    except OptionError:
        raise OptionError(
            "--working-space",
            f"{linear.working_space!r} has no spectral model; use sRGB, Rec.2020, ACEScg or "
            "Display P3 with --upsampling",
        ) from None
    rgb = np.where(np.asarray(linear.mask)[..., None], np.asarray(linear.rgb), 0)
    t0 = time.perf_counter()
    model = upsample_coefficients(rgb, method, colourspace=space, mode="emission", check_gamut=True)
    d = model.report.as_dict()
    return {
        "method": d["method"],
        "colourspace": d["colourspace"],
        "mode": d["mode"],
        "pixels": d["n_pixels"],
        "unreachable_pixels": d["n_unreachable"],
        "worst_delta_E": d["worst_delta_E"],
        "delta_E_threshold": d["delta_E_threshold"],
        "notes": d["notes"],
        "seconds": round(time.perf_counter() - t0, 3),
    }
