"""Decode image files into :class:`~specsource.imaging.image.Image` with OpenImageIO.

Still images (PNG, JPEG, BMP, GIF, TIFF, Radiance HDR, OpenEXR, and whatever else the
OpenImageIO wheel reads) are decoded with ``ImageInput`` at their stored depth:
``uint8`` and ``uint16`` stay integer, half and float become ``float32``.

OpenImageIO never raises on a bad file, so every return value and every error
string is checked here (``research/io_and_optics.md`` §2.6):

- the file is checked to exist, be a regular file, be readable and be non-empty;
- ``ImageInput.open`` returning ``None`` is an error;
- the size in the header is checked against a pixel budget and a memory budget
  *before* any pixel is read; a GIF's screen size is checked from the file's first
  bytes even before opening, because OpenImageIO's GIF reader allocates its canvas in
  ``open``; and OpenImageIO's own ``limits:imagesize_MB`` is set from the memory budget
  while the file is opened, as a second line of defence;
- ``read_image`` returning ``None`` is an error even with an empty message, and a
  non-empty error after a successful read (e.g. JPEG's "Premature end of JPEG
  file") means truncated or corrupt data and is rejected;
- ``UnicodeDecodeError`` from error strings and attributes, and ``MemoryError``,
  are caught (OpenImageIO 3.2 hands undecodable header text over as lone surrogates
  rather than raising; those become U+FFFD);
- OpenImageIO's global error message is cleared before and after every call, so one
  failed read never colours the next.

Every failure is an :class:`~specsource.errors.ImageError` with a one-line message
that names the file.
"""

from __future__ import annotations

import math
import os
import re
import struct
import threading
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from specsource.errors import ImageError, OptionError, SpecsourceWarning
from specsource.imaging._checks import (
    EXPECTED_FORMATS,
    VIDEO_SUFFIXES,
    check_budget,
    check_file,
    check_integer,
    check_size,
    check_time,
    is_video,
)
from specsource.imaging.envi import envi_header_for, read_envi
from specsource.imaging.image import Image, stores_cmyk
from specsource.imaging.layers import select_layer
from specsource.imaging.png import read_png_colour
from specsource.imaging.spectral_exr import ExrSpectralLayout, exr_spectral_cube, parse_exr_channels
from specsource.imaging.video import probe_video, read_video_frame

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_PIXELS",
    "ImageInfo",
    "probe_image",
    "read_image",
]

#: Largest image :func:`read_image` decodes by default, in pixels (16384 x 16384).
DEFAULT_MAX_PIXELS: int = 1 << 28

#: Largest decoded pixel array :func:`read_image` allows by default, in bytes (4 GiB).
DEFAULT_MAX_BYTES: int = 1 << 32

_NOT_READABLE = f"not a readable image ({EXPECTED_FORMATS})"

#: OpenImageIO readers that do not read a picture from the file.
_REFUSED_FORMATS = {
    "null": "OpenImageIO's 'null' reader (a blank image, whatever the file holds) is refused",
}

#: Attributes that colour management needs, kept with their native types.
_COLOUR_KEYS = (
    "ICCProfile",
    "oiio:ColorSpace",
    "oiio:Gamma",
    "CICP",
    "chromaticities",
    "colorInteropID",
    "whiteLuminance",
    "oiio:UnassociatedAlpha",
)

#: Longest non-byte array attribute copied into ``metadata`` (longer ones are dropped).
_MAX_ARRAY_ATTRIBUTE = 4096

# OpenImageIO's limits are process-wide attributes: they are changed and restored under
# this lock, which also serialises opening and seeking (the steps that check the limits).
_LIMITS_LOCK = threading.Lock()

_END_OF_SUBIMAGES = re.compile(r"(could not seek to subimage \d+\s*)*")

_OIIO_SIZE_LIMIT = re.compile(r"Uncompressed image size .* exceeds the .* limit", re.IGNORECASE)


@dataclass(frozen=True)
class ImageInfo:
    """What an image file's header says, without decoding its pixels.

    Parameters
    ----------
    path
        The file.
    format
        OpenImageIO's format name (``"png"``, ``"jpeg"``, ``"openexr"``...).
    width, height
        Size of the first frame in pixels.
    channels
        Number of channels of the first frame.
    channel_names
        One name per channel, as :func:`read_image` names them (``"Y"`` for grey,
        ``"A"`` for alpha).
    bit_depth
        Bits per stored sample: 8, 16 (integer or half) or 32 (float).
    is_float
        Whether :func:`read_image` returns floating-point samples.
    frames
        Number of frames (sub-images: GIF frames, TIFF pages, EXR parts).
    metadata
        The first frame's attributes, as in :attr:`Image.metadata`.
    """

    path: str
    format: str
    width: int
    height: int
    channels: int
    channel_names: tuple[str, ...]
    bit_depth: int
    is_float: bool
    frames: int = 1
    metadata: dict[str, Any] = field(default_factory=dict, compare=False)


def read_image(
    path: str | os.PathLike[str],
    *,
    frame: int = 0,
    time_s: float | None = None,
    layer: str | None = None,
    max_pixels: int = DEFAULT_MAX_PIXELS,
    max_bytes: int = DEFAULT_MAX_BYTES,
    spectral_units: str | None = None,
    ignore_spectra: bool = False,
) -> Image:
    """Decode one frame of an image (or video) file at its stored depth.

    Parameters
    ----------
    path
        The image file (PNG 8/16-bit, JPEG, BMP, GIF, TIFF 8/16-bit/half/float,
        Radiance HDR, OpenEXR half/float; other formats OpenImageIO reads work too).
    frame
        Which frame (sub-image) to read, 0-based: a GIF animation frame, a TIFF page,
        an EXR part or a video frame.
    time_s
        Instead of ``frame``: the frame on screen ``time_s`` seconds after the
        start of a video or an animated GIF.
    layer
        For multi-part or layered files (OpenEXR): a part name, or a channel
        layer (``"diffuse"`` for ``diffuse.R``, ``diffuse.G``...); see
        :func:`~specsource.imaging.layers.select_layer`.  The image then holds that
        layer's channels named ``R``, ``G``, ``B`` (or ``Y``) and ``A``.  For a spectral
        OpenEXR, ``"S0"`` (emissive) or ``"T"`` (reflective) chooses the spectral layer.
    max_pixels
        Pixel budget: images whose header claims more than ``max_pixels`` pixels
        (width x height) are refused before any pixel is decoded.
    max_bytes
        Memory budget: images whose decoded array (width x height x channels x
        bytes per sample) would exceed ``max_bytes`` are refused before decoding.
        The spectral channels of a spectral image are read on demand and not counted.
    spectral_units
        ``--spectral-units``: the units of the measured spectra (``"W/(m2 sr nm)"``,
        ``"uW/(cm2 sr nm)"``, ``"reflectance"``...; see
        :func:`~specsource.imaging.spectral.parse_spectral_units`), overriding the file's
        (``emissiveUnits``; an ENVI ``reflectance scale factor`` or ``data units``).
        Needed for an ENVI cube that does not state them.
    ignore_spectra
        ``--ignore-spectra``: decode a spectral OpenEXR as its RGB channels only, without
        :attr:`Image.spectral <specsource.imaging.image.Image.spectral>`.

    Returns
    -------
    Image
        Pixels ``(H, W, C)`` with row 0 at the top of the picture as stored (no
        EXIF/TIFF ``Orientation`` is applied; it is kept in ``metadata``), column 0
        at the left.  ``uint8``/``uint16`` stay integer; half and float become
        ``float32``; other sample types (signed, 32-bit integer, double) become
        ``float32`` in OpenImageIO's normalised [0, 1] convention.  Grey images
        have one channel ``"Y"``; alpha is a channel ``"A"`` and is never
        premultiplied into the colour channels on read (``metadata`` says whether
        the file stores it associated).  GIF palettes are expanded to RGBA.
        Video files (``.mov``, ``.mp4``...) are decoded by
        :func:`~specsource.imaging.video.read_video_frame`.  PNG colour chunks
        are in ``metadata`` as ``png:cICP``, ``png:sRGB``, ``png:cHRM``,
        ``png:gAMA``; stored channel names, where they differ from
        ``channel_names``, as ``specsource:stored_channel_names``.  A CMYK
        JPEG's stored samples are in ``cmyk`` (``pixels`` hold OpenImageIO's
        naive RGB).  With ``layer``, the image holds that layer only (see
        :func:`~specsource.imaging.layers.select_layer`): this is where a layer
        or part is chosen, and what colour management gets.

        Spectral images (``docs/spectral-input.md``): a spectral OpenEXR in the Fichet
        2021 layout (``S0.<λ>nm``, ``T.<λ>nm`` channels) or an ENVI cube (``.hdr`` and its
        data file, through Spectral Python) have their spectra in ``spectral``, a
        :class:`~specsource.imaging.spectral.SpectralCube` read in row strips; ``pixels``
        then hold only the file's other channels (the EXR's R, G, B preview), or none
        (shape ``(H, W, 0)``).

    Raises
    ------
    ImageError
        The file is missing, a directory, unreadable, empty, not an image or
        video, truncated or corrupt, over the pixel or memory budget, or has no
        frame ``frame`` (or none at ``time_s``).  The message is one line and
        names the file.
    OptionError
        Both ``frame`` and ``time_s`` given, or ``layer`` not in the file; bad
        ``spectral_units``.
    """
    p, head = check_file(path)
    frame = _check_frame(p, frame)
    if time_s is not None and frame != 0:
        raise OptionError("--time", "give --frame or --time, not both")
    header = envi_header_for(p, head)
    if header is not None:
        return read_envi(
            p, header, spectral_units=spectral_units, max_pixels=max_pixels,
            frame=None if time_s is None and frame == 0 else frame,
            layer=layer, ignore_spectra=ignore_spectra,
        )  # fmt: skip
    if is_video(p):
        if layer is not None:
            raise OptionError("--layer", f"{p} is a video; layers apply to OpenEXR files")
        return read_video_frame(
            p,
            frame=None if time_s is not None else frame,
            time_s=time_s,
            max_pixels=max_pixels,
            max_bytes=max_bytes,
        )
    if time_s is not None:
        frame = _frame_at_time(p, time_s, max_pixels=max_pixels, max_bytes=max_bytes)
    if layer is not None:
        part = _find_part(p, str(layer), max_pixels=max_pixels, max_bytes=max_bytes)
        if part is not None:
            image = read_image(
                p, frame=part, max_pixels=max_pixels, max_bytes=max_bytes,
                spectral_units=spectral_units, ignore_spectra=ignore_spectra,
            )  # fmt: skip
            return image if image.channels == 0 else select_layer(image, None)
        whole = read_image(
            p, frame=frame, max_pixels=max_pixels, max_bytes=max_bytes,
            spectral_units=spectral_units, ignore_spectra=ignore_spectra,
        )  # fmt: skip
        return select_layer(whole, str(layer))
    max_pixels = check_budget(p, "max_pixels", max_pixels)
    max_bytes = check_budget(p, "max_bytes", max_bytes)
    _check_gif_screen(p, head, max_pixels=max_pixels, max_bytes=max_bytes)

    with _opened(p, max_pixels=max_pixels, max_bytes=max_bytes) as inp:
        with _LIMITS_LOCK, _oiio_limits(max_bytes):
            if frame > 0 and not _seek(inp, frame):
                _input_error(inp)
                frames, message = _count_frames(inp, start=1)
                corrupt = f"; frame {frames} is unreadable: {_clean(message, p)}" if message else ""
                raise ImageError(
                    p,
                    f"frame {frame} requested but the file has {frames} "
                    f"frame{'s' if frames != 1 else ''} (0 to {frames - 1}){corrupt}",
                )
            spec = inp.spec()
            fmt = inp.format_name()
            layout = parse_exr_channels(p, _stored_names(spec)) if fmt == "openexr" else None
            keep = _plain_channels(p, spec, layout, ignore_spectra)
            _check_spec(
                p, spec, max_pixels=max_pixels, max_bytes=max_bytes,
                channels=None if keep is None else len(keep),
            )  # fmt: skip
            early = _input_error(inp)
        if early:
            raise ImageError(p, f"corrupt or truncated image data ({fmt}): {_clean(early, p)}")
        pixels = _read_pixels(p, inp, spec, frame, fmt, keep)
        # Everything from this frame's spec before seeking on to count the frames.
        stored, metadata, names = _header(spec, keep)
        cube = None
        if layout is not None and not ignore_spectra:
            cube = exr_spectral_cube(
                p, spec, layout, frame, metadata, spectral_units=spectral_units
            )
        elif layout is not None:
            metadata["specsource:spectral_ignored"] = (
                f"{len(layout.spectral)} spectral channels ignored (--ignore-spectra)"
            )
        with _LIMITS_LOCK, _oiio_limits(max_bytes):
            frames, frames_error = _count_frames(inp, start=frame + 1, spec=spec)
    _warn_frames(p, frames, frames_error)
    if fmt == "png":
        _add_png_colour(p, metadata)
    cmyk = _cmyk_samples(p, pixels.shape[:2], metadata) if fmt == "jpeg" else None

    return Image(
        path=p,
        format=fmt,
        pixels=pixels,
        channel_names=names,
        bit_depth=_bit_depth(stored),
        is_float=bool(pixels.dtype.kind == "f"),
        frames=frames,
        frame=frame,
        metadata=metadata,
        cmyk=cmyk,
        spectral=cube,
    )


def _plain_channels(
    p: str, spec: Any, layout: ExrSpectralLayout | None, ignore_spectra: bool
) -> list[int] | None:
    """Channels decoded into ``pixels``: all (None), or those of no spectral layer."""
    if layout is None:
        return None
    keep = [i for i in range(int(spec.nchannels)) if i not in layout.spectral]
    if ignore_spectra and not keep:
        raise OptionError(
            "--ignore-spectra", f"{p} holds only spectral channels: no RGB to fall back on"
        )
    return keep


def probe_image(
    path: str | os.PathLike[str],
    *,
    max_pixels: int = DEFAULT_MAX_PIXELS,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> ImageInfo:
    """Read an image file's header: size, channels, depth, frames and attributes.

    No pixel data is decoded, and the size is reported whatever the budget, with two
    exceptions: OpenImageIO decodes GIF frames to find them (so a GIF is checked against
    the budget first, and counting an animation's frames decodes each one), and
    OpenImageIO's own size limit (``limits:imagesize_MB``, set from ``max_bytes`` as in
    :func:`read_image`) refuses headers claiming several times the budget.

    Parameters
    ----------
    path
        The image file.
    max_pixels, max_bytes
        The budget, as in :func:`read_image`, for the two exceptions above.

    Returns
    -------
    ImageInfo
        The first frame's header.

    Raises
    ------
    ImageError
        The file is missing, a directory, unreadable, empty, not an image or a
        video, or its header is corrupt.
    """
    p, head = check_file(path)
    max_pixels = check_budget(p, "max_pixels", max_pixels)
    max_bytes = check_budget(p, "max_bytes", max_bytes)
    if is_video(p):
        return _probe_video(p, max_pixels=max_pixels, max_bytes=max_bytes)
    header = envi_header_for(p, head)
    if header is not None:  # the header is all read_envi reads; the cube is ImageInfo's
        img = read_envi(p, header, spectral_units="reflectance", max_pixels=max_pixels)
        return ImageInfo(
            p, "envi", img.width, img.height, 0, (), img.bit_depth, img.is_float, 1, img.metadata
        )
    _check_gif_screen(p, head, max_pixels=max_pixels, max_bytes=max_bytes)
    with _opened(p, max_pixels=max_pixels, max_bytes=max_bytes) as inp:
        spec = inp.spec()
        fmt = inp.format_name()
        stored, metadata, names = _header(spec)
        width, height, channels = int(spec.width), int(spec.height), int(spec.nchannels)
        is_float = _read_type(spec)[1] != "uint"
        with _LIMITS_LOCK, _oiio_limits(max_bytes):
            frames, frames_error = _count_frames(inp, start=1, spec=spec)
    _warn_frames(p, frames, frames_error)
    if fmt == "png":
        _add_png_colour(p, metadata)
    return ImageInfo(
        path=p,
        format=fmt,
        width=width,
        height=height,
        channels=channels,
        channel_names=names,
        bit_depth=_bit_depth(stored),
        is_float=is_float,
        frames=frames,
        metadata=metadata,
    )


# --------------------------------------------------------------------------- video, time, parts


def _probe_video(p: str, *, max_pixels: int, max_bytes: int) -> ImageInfo:
    v = probe_video(p, max_pixels=max_pixels, max_bytes=max_bytes)
    channels = 4 if v.has_alpha else 3
    names = ("R", "G", "B", "A")[:channels]
    metadata = dict(v.metadata)
    metadata["video:frames"] = v.frames
    return ImageInfo(
        path=p,
        format=os.path.splitext(p)[1].lower().lstrip(".") or "video",
        width=v.width,
        height=v.height,
        channels=channels,
        channel_names=names,
        bit_depth=v.bit_depth,
        is_float=False,
        frames=v.frames,
        metadata=metadata,
    )


def _frame_durations(p: str, *, max_pixels: int, max_bytes: int) -> list[float]:
    """Display time of each frame of an animation, in seconds (GIF ``FramesPerSecond``)."""
    durations: list[float] = []
    with _opened(p, max_pixels=max_pixels, max_bytes=max_bytes) as inp:
        with _LIMITS_LOCK, _oiio_limits(max_bytes):
            n = 0
            while n == 0 or _seek(inp, n):
                fps = inp.spec().getattribute("FramesPerSecond")
                try:
                    num, den = (float(v) for v in fps)
                    durations.append(den / num if num > 0 and den > 0 else 0.0)
                except (TypeError, ValueError):
                    durations.append(float("nan"))
                n += 1
            _input_error(inp)
    return durations


def _frame_at_time(p: str, time_s: float, *, max_pixels: int, max_bytes: int) -> int:
    t = check_time(time_s)
    durations = _frame_durations(p, max_pixels=max_pixels, max_bytes=max_bytes)
    if any(math.isnan(d) for d in durations):
        raise ImageError(
            p, f"--time {t:g} s: the file's frames have no timing (not an animation); use --frame"
        )
    start = 0.0
    for i, d in enumerate(durations):
        if t < start + d:
            return i
        start += d
    raise ImageError(p, f"time {t:g} s requested but the animation lasts {start:g} s")


def _find_part(p: str, name: str, *, max_pixels: int, max_bytes: int) -> int | None:
    """Index of the sub-image (EXR part) called ``name``, or None."""
    with _opened(p, max_pixels=max_pixels, max_bytes=max_bytes) as inp:
        with _LIMITS_LOCK, _oiio_limits(max_bytes):
            n = 0
            while n == 0 or _seek(inp, n):
                spec = inp.spec()
                part = spec.get_string_attribute("oiio:subimagename", "") or (
                    spec.get_string_attribute("name", "")
                )
                if _text(part) == name:
                    return n
                n += 1
                if spec.get_int_attribute("oiio:subimages", 0) in (0, 1) and n == 1:
                    break
            _input_error(inp)
    return None


def _header(
    spec: Any, keep: list[int] | None = None
) -> tuple[Any, dict[str, Any], tuple[str, ...]]:
    """(widest stored sample type, metadata, channel names) of the current sub-image.

    The metadata holds ``specsource:stored_type`` and, where the names read from the
    file differ from ``channel_names``, ``specsource:stored_channel_names``.  With
    ``keep``, the names are those of the channels ``keep`` (a spectral OpenEXR's plain
    channels).
    """
    stored = _stored_type(spec)
    metadata = _metadata(spec)
    metadata["specsource:stored_type"] = str(stored)
    file_names = _stored_names(spec)
    names = _channel_names(spec, file_names)
    if keep is not None:
        alpha = int(spec.alpha_channel)
        file_names = tuple(file_names[i] for i in keep)
        plain = ["A" if i == alpha else file_names[j] for j, i in enumerate(keep)]
        colour = [j for j, i in enumerate(keep) if i != alpha]
        if len(colour) == 1:
            plain[colour[0]] = "Y"
        names = tuple(plain)
    if file_names != names:
        metadata["specsource:stored_channel_names"] = file_names
    return stored, metadata, names


def _add_png_colour(p: str, metadata: dict[str, Any]) -> None:
    """PNG colour chunks OpenImageIO does not report (cHRM, sRGB), read from the file."""
    try:
        chunks = read_png_colour(p)
    except OSError:
        return
    if chunks is None:
        return
    if chunks.cicp is not None:
        metadata["png:cICP"] = chunks.cicp
    if chunks.srgb_intent is not None:
        metadata["png:sRGB"] = chunks.srgb_intent
    if chunks.chrm is not None:
        metadata["png:cHRM"] = chunks.chrm
    if chunks.gama is not None:
        metadata["png:gAMA"] = chunks.gama
    if chunks.icc is not None:
        metadata["png:iCCP_name"] = chunks.icc[1]
        metadata.setdefault("ICCProfile", chunks.icc[0])
    if chunks.max_luminance_cd_m2 is not None:
        metadata["png:cLLI_max_cd_m2"] = chunks.max_luminance_cd_m2
    if chunks.problems:
        metadata["png:problems"] = chunks.problems


def _cmyk_samples(
    p: str, size: tuple[int, ...], metadata: dict[str, Any]
) -> npt.NDArray[np.uint8] | None:
    """The stored samples of a CMYK (or YCCK) JPEG, read with Pillow; None for other JPEGs.

    OpenImageIO hands a CMYK JPEG over as a naive RGB conversion; colour management needs
    the CMYK values themselves.  A failure is not an error here (rgb3 mode never needs
    them): its message is kept as ``specsource:cmyk_error`` for the colour stage.
    """
    if not stores_cmyk(metadata):
        return None
    from PIL import Image as PILImage

    try:
        with PILImage.open(p) as im:
            if im.mode != "CMYK":
                metadata["specsource:cmyk_error"] = (
                    f"expected CMYK data, Pillow reads mode {im.mode}"
                )
                return None
            cmyk = np.asarray(im, dtype=np.uint8)
    except (OSError, PILImage.DecompressionBombError) as exc:
        metadata["specsource:cmyk_error"] = f"cannot re-read the CMYK data: {exc}"
        return None
    if cmyk.shape != (*size, 4):
        metadata["specsource:cmyk_error"] = "CMYK data does not match the decoded image size"
        return None
    return np.ascontiguousarray(cmyk)


# --------------------------------------------------------------------------- checks


def _check_gif_screen(p: str, head: bytes, *, max_pixels: int, max_bytes: int) -> None:
    """Check a GIF's logical screen against the budget before OpenImageIO opens it.

    OpenImageIO's GIF reader allocates the RGBA canvas and decodes the first frame
    inside ``ImageInput.open``, before its spec can be checked: a 4 MB file claiming a
    20000 x 20000 screen makes it allocate 1.5 GB.  The screen size is bytes 6-9.
    """
    if head[:6] not in (b"GIF87a", b"GIF89a") or len(head) < 10:
        return
    w, h = struct.unpack("<HH", head[6:10])
    check_size(p, w, h, 4, 1, max_pixels=max_pixels, max_bytes=max_bytes)


def _check_frame(p: str, frame: int) -> int:
    f = check_integer(p, "frame", frame)
    if f < 0:
        raise ImageError(p, f"frame {f} requested; expected a frame index of 0 or more")
    return f


def _check_spec(
    p: str, spec: Any, *, max_pixels: int, max_bytes: int, channels: int | None = None
) -> None:
    """Refuse what the header describes before a single pixel is read.

    ``channels``: how many of them will be decoded (default: all).
    """
    w, h, c, d = int(spec.width), int(spec.height), int(spec.nchannels), int(spec.depth)
    if spec.deep:
        raise ImageError(p, "deep images are not supported; expected a flat image")
    if d > 1:
        raise ImageError(p, f"volume images (depth {d}) are not supported; expected a 2-D image")
    if w < 1 or h < 1 or c < 1:
        raise ImageError(
            p, f"header claims a {w}x{h} image with {c} channels; expected at least 1x1x1"
        )
    c = c if channels is None else max(1, channels)
    check_size(p, w, h, c, _read_type(spec)[2], max_pixels=max_pixels, max_bytes=max_bytes)


# --------------------------------------------------------------------------- OpenImageIO


class _oiio_limits:
    """Set ``limits:imagesize_MB`` to the memory budget for a while, then restore it.

    Callers hold :data:`_LIMITS_LOCK`.  OpenImageIO counts stored bytes, at most twice
    the decoded ones (a double is decoded to float32), so the limit is set to twice the
    budget and never refuses what :func:`_check_spec` would accept; it matters for the
    readers that allocate while opening (GIF decodes its first frame in ``open``).
    """

    def __init__(self, max_bytes: int) -> None:
        self.mb = max(1, -(-2 * max_bytes // (1 << 20)))
        self.old: int | None = None

    def __enter__(self) -> None:
        import OpenImageIO as oiio

        self.old = oiio.get_int_attribute("limits:imagesize_MB", 0)
        oiio.attribute("limits:imagesize_MB", int(min(self.mb, 2**31 - 1)))

    def __exit__(self, *exc: object) -> None:
        import OpenImageIO as oiio

        if self.old is not None:
            oiio.attribute("limits:imagesize_MB", int(self.old))


class _opened:
    """Context manager: ``ImageInput.open`` with every failure turned into ImageError."""

    def __init__(self, p: str, *, max_pixels: int, max_bytes: int) -> None:
        self.p = p
        self.max_pixels = max_pixels
        self.max_bytes = max_bytes
        self.inp: Any = None

    def __enter__(self) -> Any:
        import OpenImageIO as oiio

        p = self.p
        config = oiio.ImageSpec()
        # Keep stored (unassociated) colour values: PNG, TIFF and GIF would otherwise
        # be premultiplied by alpha on read.
        config.attribute("oiio:UnassociatedAlpha", 1)
        # PFM stores rows bottom-up.  The PNM reader flips them to top-down only when
        # this hint is set (it is off when ImageInput.open gets no config at all, which
        # is why PFM "reads upside down" without one).
        config.attribute("pnm:pfmflip", 1)
        with _LIMITS_LOCK, _oiio_limits(self.max_bytes):
            _global_error()  # clear anything a previous call left behind
            try:
                inp = oiio.ImageInput.open(p, config)
            except MemoryError:
                raise ImageError(p, "out of memory while opening the image") from None
            except (UnicodeDecodeError, RuntimeError) as exc:
                raise ImageError(p, f"{_NOT_READABLE}: {_clean(str(exc), p)}") from None
            message = _global_error()
        if inp is None:
            raise ImageError(p, self._open_failure(message))
        self.inp = inp
        fmt = inp.format_name()
        if fmt in _REFUSED_FORMATS:
            self.__exit__()
            raise ImageError(p, f"{_NOT_READABLE}: {_REFUSED_FORMATS[fmt]}")
        return inp

    def _open_failure(self, message: str) -> str:
        p = self.p
        text = _clean(message, p)
        if _OIIO_SIZE_LIMIT.search(text):
            # OpenImageIO's own limit, which we set from max_bytes, refused the header.
            budget = f"max_pixels={self.max_pixels}, max_bytes={self.max_bytes}"
            detail = text.split(" Possible corrupt input?")[0].split(" If this is a valid")[0]
            return f"image is over the pixel budget ({budget}); refused before decoding: {detail}"
        suffix = os.path.splitext(p)[1].lower()
        if suffix in VIDEO_SUFFIXES:
            return f"video input is not supported yet; expected a still image ({EXPECTED_FORMATS})"
        return f"{_NOT_READABLE}: {text or 'no decoder recognises its contents'}"

    def __exit__(self, *exc: object) -> None:
        if self.inp is not None:
            try:
                self.inp.close()
            except Exception:  # pragma: no cover - closing a reader never matters to us
                pass
            _input_error(self.inp)
            self.inp = None
        _global_error()


def _error_message(geterror: Callable[[], str]) -> str:
    """What ``geterror()`` says (it clears the message); never raises."""
    try:
        return geterror()
    except UnicodeDecodeError as exc:
        return f"(undecodable error message: {exc.reason})"
    except Exception:  # pragma: no cover - defensive
        return ""


def _global_error() -> str:
    """OpenImageIO's global error message, cleared; never raises."""
    import OpenImageIO as oiio

    return _error_message(lambda: oiio.geterror())


def _input_error(inp: Any) -> str:
    """An ImageInput's error message, cleared; never raises."""
    return _error_message(lambda: inp.geterror())


def _text(value: str) -> str:
    """A string that encodes as UTF-8.

    OpenImageIO hands undecodable bytes from a file's header over as lone surrogates
    (``"\\udcff"``), which would make printing or writing them fail later; they become
    U+FFFD here.
    """
    try:
        value.encode("utf-8")
        return value
    except UnicodeEncodeError:
        try:
            return value.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
        except UnicodeEncodeError:
            return value.encode("utf-8", "replace").decode("utf-8")


def _clean(message: str, p: str) -> str:
    """One line, without the file name OpenImageIO repeats (ImageError adds it)."""
    text = _text(message)
    for old, new in (
        (f' ("{p}")', ""),
        (f" ({p})", ""),
        (f'"{p}": ', ""),
        (f' for "{p}"', ""),
        (f'"{p}"', "the file"),
    ):
        text = text.replace(old, new)
    return " ".join(text.split()).strip(" :")


def _seek(inp: Any, frame: int) -> bool:
    try:
        return bool(inp.seek_subimage(frame, 0))
    except MemoryError:
        return False


def _count_frames(inp: Any, *, start: int, spec: Any = None) -> tuple[int, str]:
    """Number of sub-images, seeking forward from ``start`` (the caller is at ``start - 1``).

    Returns the count and, when the seek that ended the count failed with a message
    (a corrupt frame rather than the end of the file), that message.
    """
    if spec is not None:
        claimed = spec.get_int_attribute("oiio:subimages", 0)
        if claimed > 0 and start <= claimed:
            return int(claimed), ""
    n = start
    while _seek(inp, n):
        n += 1
    message = _input_error(inp)
    _global_error()
    if _END_OF_SUBIMAGES.fullmatch(message.strip()):
        message = ""  # TIFF's way of saying there is no further page
    return n, message


def _warn_frames(p: str, frames: int, message: str) -> None:
    if message:
        warnings.warn(
            f"{p}: counted {frames} frame{'s' if frames != 1 else ''}; the next one is "
            f"unreadable: {_clean(message, p)}",
            SpecsourceWarning,
            stacklevel=3,
        )


def _read_type(spec: Any) -> tuple[Any, str, int]:
    """(TypeDesc to request, "uint" or "float", bytes per decoded sample)."""
    import OpenImageIO as oiio

    stored = _stored_types(spec)
    bases = {t.basetype for t in stored}
    if bases == {oiio.UINT8}:
        return oiio.TypeDesc(oiio.UINT8), "uint", 1
    if bases <= {oiio.UINT8, oiio.UINT16}:
        return oiio.TypeDesc(oiio.UINT16), "uint", 2
    return oiio.TypeDesc(oiio.FLOAT), "float", 4


def _stored_types(spec: Any) -> list[Any]:
    formats = list(spec.channelformats)
    return formats if formats else [spec.format]


def _stored_type(spec: Any) -> Any:
    """The widest stored sample type."""
    return max(_stored_types(spec), key=lambda t: t.size())


def _bit_depth(stored: Any) -> int:
    return int(stored.size()) * 8


def _read_pixels(
    p: str, inp: Any, spec: Any, frame: int, fmt: str, keep: list[int] | None = None
) -> np.ndarray:
    """Decode the current sub-image (channels ``keep``, default all), rejecting bad data."""
    if keep is not None:
        if not keep:
            return np.zeros((int(spec.height), int(spec.width), 0), dtype=np.float32)
        runs: list[list[int]] = []
        for i in keep:
            if runs and runs[-1][-1] + 1 == i:
                runs[-1].append(i)
            else:
                runs.append([i])
        parts = [_read_pixels_range(p, inp, spec, frame, fmt, (r[0], r[-1] + 1)) for r in runs]
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=2)
    return _read_pixels_range(p, inp, spec, frame, fmt)


def _read_pixels_range(
    p: str, inp: Any, spec: Any, frame: int, fmt: str, channels: tuple[int, int] | None = None
) -> np.ndarray:
    """Decode channels ``channels`` (begin, end; default all) of the current sub-image."""
    request, _, _ = _read_type(spec)
    chbegin, chend = channels or (0, int(spec.nchannels))
    nch = chend - chbegin
    try:
        pixels = inp.read_image(frame, 0, chbegin, chend, request)
    except MemoryError:
        raise ImageError(
            p,
            f"out of memory decoding a {spec.width}x{spec.height} image with {nch} channels; "
            "lower max_pixels/max_bytes or free memory",
        ) from None
    except (UnicodeDecodeError, RuntimeError) as exc:
        raise ImageError(
            p, f"corrupt or truncated image data ({fmt}): {_clean(str(exc), p)}"
        ) from None
    message = _input_error(inp) or (_global_error() if pixels is None else "")
    if pixels is None:
        raise ImageError(
            p,
            f"corrupt or truncated image data ({fmt}): "
            f"{_clean(message, p) or 'the decoder stopped without saying why'}",
        )
    if message:
        raise ImageError(p, f"corrupt or truncated image data ({fmt}): {_clean(message, p)}")
    arr = np.asarray(pixels)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    expected = (int(spec.height), int(spec.width), nch)
    if arr.shape != expected:
        raise ImageError(
            p, f"decoder returned pixels of shape {arr.shape}; expected {expected} (H, W, C)"
        )
    dtype = {1: np.uint8, 2: np.uint16}.get(arr.itemsize) if arr.dtype.kind == "u" else None
    return np.ascontiguousarray(arr, dtype=dtype or np.float32)


# --------------------------------------------------------------------------- naming, metadata


def _stored_names(spec: Any) -> tuple[str, ...]:
    """The channel names as the file stores them (``C<i>`` where unnamed or undecodable)."""
    names: list[str] = []
    for i in range(int(spec.nchannels)):
        try:
            names.append(_text(str(spec.channel_name(i))) or f"C{i}")
        except UnicodeDecodeError:
            names.append(f"C{i}")
    return tuple(names)


def _channel_names(spec: Any, stored: tuple[str, ...]) -> tuple[str, ...]:
    """The stored names with alpha renamed ``"A"`` and a lone colour channel ``"Y"``."""
    n = int(spec.nchannels)
    alpha = int(spec.alpha_channel)
    names = list(stored)
    if 0 <= alpha < n:
        names[alpha] = "A"
    colour = [i for i in range(n) if i != alpha]
    if len(colour) == 1:
        names[colour[0]] = "Y"
    return tuple(names)


def _attributes(spec: Any) -> Iterator[tuple[str, Any]]:
    try:
        params = list(spec.extra_attribs)
    except UnicodeDecodeError:  # pragma: no cover - defensive
        return
    for param in params:
        try:
            name = _text(str(param.name))
            value = param.value
        except UnicodeDecodeError:
            continue
        except Exception:  # pragma: no cover - an attribute type the bindings cannot convert
            continue
        yield name, value


def _metadata(spec: Any) -> dict[str, Any]:
    """The spec's attributes as plain Python values (``bytes`` for byte arrays)."""
    out: dict[str, Any] = {}
    for name, value in _attributes(spec):
        converted = _plain(value)
        if converted is not None:
            out[name] = converted
    # The colour-management keys first, in a fixed order, wherever they are present.
    ordered = {k: out.pop(k) for k in _COLOUR_KEYS if k in out}
    ordered.update(out)
    x, y, w, h = int(spec.x), int(spec.y), int(spec.width), int(spec.height)
    fx, fy, fw, fh = int(spec.full_x), int(spec.full_y), int(spec.full_width), int(spec.full_height)
    if (x, y, w, h) != (fx, fy, fw, fh):
        ordered["specsource:data_window"] = (x, y, w, h)
        ordered["specsource:display_window"] = (fx, fy, fw, fh)
    return ordered


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype == np.uint8:
            return value.tobytes()
        if value.size > _MAX_ARRAY_ATTRIBUTE:
            return None
        return tuple(value.reshape(-1).tolist())
    if isinstance(value, str):
        return _text(value)
    if isinstance(value, (bytes, bool, int, float)):
        return value
    if isinstance(value, (tuple, list)):
        if len(value) > _MAX_ARRAY_ATTRIBUTE:
            return None
        return tuple(_plain(v) for v in value)
    try:
        return str(value)
    except Exception:  # pragma: no cover - defensive
        return None
