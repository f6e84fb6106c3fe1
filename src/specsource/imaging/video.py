"""Video frames (.mov, .mp4, .mkv...) decoded with PyAV into :class:`~specsource.imaging.image.Image`.

OpenImageIO's wheel has no FFmpeg, so video goes through PyAV (FFmpeg inside the
wheel; ``research/io_and_optics.md`` §2.4).  One frame is chosen by index
(``frame``, 0-based) or by time (``time_s``: the frame on screen at that time),
found by seeking to the nearest earlier keyframe and decoding forward.

YUV → RGB uses the stream's own matrix coefficients and range; where the stream
does not say (``unspecified``), the conventions of players are followed and
recorded in the metadata: BT.709 for HD (height 720 or more, or width 1280 or
more), BT.601 below, and limited ("MPEG") range.  8-bit streams come out as
``uint8`` RGB; 10-, 12- and 16-bit ones as ``uint16`` (full 16-bit scale,
``bit_depth`` says the stream's depth); float streams as ``float32``.  The
transfer function (PQ, HLG, BT.709...) is *not* undone here: the stream's colour
tags go into ``metadata`` (``video:color_primaries``, ``video:color_trc``...) and
:func:`~specsource.colourspace.linearisation.linearise` decodes them.
"""

from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from specsource.errors import ImageError, OptionError
from specsource.imaging._checks import (
    VIDEO_SUFFIXES,
    check_budget,
    check_file,
    check_size,
    check_time,
)
from specsource.imaging.image import Image

__all__ = ["VIDEO_SUFFIXES", "VideoInfo", "probe_video", "read_video_frame"]

#: PyAV/FFmpeg matrix codes (AVColorSpace) this module converts with.
_MATRICES = {1: "BT.709", 4: "FCC", 5: "BT.601", 6: "BT.601", 7: "SMPTE 240M", 9: "BT.2020"}
_RANGES = {1: "limited", 2: "full"}


@dataclass(frozen=True)
class VideoInfo:
    """A video stream's header facts.

    Parameters
    ----------
    width, height
        Frame size in pixels.
    frames
        Number of frames.
    fps
        Average frame rate, frames per second.
    duration_s
        Duration in seconds (``frames / fps`` when the container does not say).
    codec
        Decoder name (``"h264"``, ``"hevc"``, ``"prores"``...).
    pix_fmt
        Decoded pixel format (``"yuv420p10le"``...).
    bit_depth
        Bits per component.
    has_alpha
        Whether frames carry alpha.
    metadata
        The stream's colour tags, as in :attr:`Image.metadata`.
    """

    width: int
    height: int
    frames: int
    fps: float
    duration_s: float
    codec: str
    pix_fmt: str
    bit_depth: int
    has_alpha: bool
    metadata: dict[str, Any]


def _av() -> Any:
    try:
        import av
    except ImportError:  # pragma: no cover - av is a dependency
        raise ImageError("<video>", "video input needs PyAV: pip install av") from None
    return av


def _open(p: str) -> Any:
    av = _av()
    try:
        return av.open(p, mode="r", metadata_errors="replace")
    except MemoryError:
        raise ImageError(p, "out of memory while opening the video") from None
    except (av.FFmpegError, OSError, ValueError, UnicodeDecodeError) as exc:
        raise ImageError(p, f"not a readable video: {_message(exc, p)}") from None


def _message(exc: BaseException, p: str) -> str:
    text = " ".join(str(exc).split())
    text = text.replace(f": '{p}'", "").replace(f"'{p}'", "the file")
    return text.split("] ", 1)[-1] if text.startswith("[Errno") else text


def _stream(p: str, container: Any) -> Any:
    if not container.streams.video:
        raise ImageError(p, "the file has no video stream; expected a video or an image")
    st = container.streams.video[0]
    if st.codec_context is None:  # an unknown or corrupt codec id: PyAV opened no decoder
        codec = getattr(getattr(st, "codec", None), "name", None) or "unknown"
        raise ImageError(
            p, f"the video stream's codec ({codec}) cannot be decoded; the file may be corrupt"
        )
    st.thread_type = "AUTO"
    return st


def _fps(st: Any) -> Fraction:
    rate = st.average_rate or st.guessed_rate or st.base_rate
    if not rate or rate <= 0:
        return Fraction(0)
    return Fraction(rate)


def _count_frames(p: str, st: Any) -> int:
    n = int(st.frames or 0)
    if n > 0:
        return n
    av = _av()
    container = _open(p)
    try:
        s = _stream(p, container)
        count = 0
        for packet in container.demux(s):
            if packet.size:
                count += 1
        return count
    except av.FFmpegError as exc:
        raise ImageError(p, f"corrupt video while counting frames: {_message(exc, p)}") from None
    finally:
        container.close()


def _format_bits(fmt: Any) -> tuple[int, bool, bool, bool]:
    """(bits per component, float?, alpha?, grey?) of a PyAV VideoFormat."""
    comps = list(fmt.components)
    bits = max((c.bits for c in comps), default=8)
    name = fmt.name
    is_float = "f32" in name or "f16" in name
    alpha = any(c.is_alpha for c in comps)
    grey = len([c for c in comps if not c.is_alpha]) == 1
    return int(bits), is_float, alpha, grey


def _tags(st: Any, frame: Any | None) -> dict[str, int]:
    """The colour tags (ITU-T H.273 codes), from the frame when it has them, else the stream."""
    cc = st.codec_context

    def pick(name: str, unspecified: int) -> int:
        for src in (frame, cc):
            try:
                v = int(getattr(src, name))
            except (AttributeError, TypeError, ValueError):
                continue
            if v not in (0, 2) or (name == "color_range" and v == 2):
                return v
        return unspecified

    return {
        "video:color_primaries": pick("color_primaries", 2),
        "video:color_trc": pick("color_trc", 2),
        "video:colorspace": pick("colorspace", 2),
        "video:color_range": pick("color_range", 0),
    }


def _header(p: str, container: Any, st: Any) -> dict[str, Any]:
    cc = st.codec_context
    fps = _fps(st)
    md: dict[str, Any] = {
        "video:container": str(container.format.name),
        "video:codec": str(cc.name),
        "video:pix_fmt": str(cc.pix_fmt or ""),
        "video:fps": float(fps),
    }
    if st.duration is not None and st.time_base:
        md["video:duration_s"] = float(st.duration * st.time_base)
    elif container.duration:
        md["video:duration_s"] = container.duration / 1_000_000
    md.update(_tags(st, None))
    return md


def _check_frame_size(p: str, w: int, h: int, max_pixels: int, max_bytes: int) -> None:
    if w < 1 or h < 1:
        raise ImageError(p, f"video stream claims a {w}x{h} frame; expected at least 1x1")
    check_size(p, w, h, 4, 4, max_pixels=max_pixels, max_bytes=max_bytes)


def probe_video(
    path: str | os.PathLike[str], *, max_pixels: int = 1 << 28, max_bytes: int = 1 << 32
) -> VideoInfo:
    """A video's size, frame count and rate, codec, depth and colour tags (no decoding).

    Raises
    ------
    ImageError
        The file is not a readable video or has no video stream.
    """
    p, _ = check_file(path)
    container = _open(p)
    try:
        st = _stream(p, container)
        cc = st.codec_context
        md = _header(p, container, st)
        av = _av()
        try:
            fmt = av.VideoFormat(cc.pix_fmt) if cc.pix_fmt else None
        except (ValueError, av.FFmpegError):
            fmt = None
        bits, _, alpha, _ = _format_bits(fmt) if fmt is not None else (8, False, False, False)
        frames = _count_frames(p, st)
        fps = float(_fps(st))
        duration = md.get("video:duration_s") or (frames / fps if fps else 0.0)
        return VideoInfo(
            width=int(cc.width),
            height=int(cc.height),
            frames=frames,
            fps=fps,
            duration_s=float(duration),
            codec=str(cc.name),
            pix_fmt=str(cc.pix_fmt or ""),
            bit_depth=bits,
            has_alpha=alpha,
            metadata=md,
        )
    finally:
        container.close()


def read_video_frame(
    path: str | os.PathLike[str],
    *,
    frame: int | None = None,
    time_s: float | None = None,
    max_pixels: int = 1 << 28,
    max_bytes: int = 1 << 32,
) -> Image:
    """Decode one frame of a video as RGB at the stream's depth.

    Parameters
    ----------
    path
        The video file (.mov, .mp4, .mkv..., any codec FFmpeg decodes).
    frame
        Frame index, 0-based (default 0 unless ``time_s`` is given).  Frame ``k``
        is the one presented at ``k / fps`` seconds after the stream's start.
    time_s
        Time in seconds from the start: the frame on screen then.
    max_pixels, max_bytes
        Budget checked against the stream's frame size before decoding.

    Returns
    -------
    Image
        ``(H, W, 3)`` RGB (``uint8`` for 8-bit streams, ``uint16`` for deeper
        ones, ``float32`` for float streams; a fourth channel ``"A"`` for streams
        with alpha, straight), ``format`` the file's suffix (``"mov"``, ``"mp4"``),
        ``frames`` the stream's frame count, ``frame`` the index decoded, and
        ``metadata`` holding ``video:codec``, ``video:pix_fmt``, ``video:fps``,
        ``video:time_s``, the colour tags (``video:color_primaries``,
        ``video:color_trc``, ``video:colorspace``, ``video:color_range``: ITU-T
        H.273 codes, 2 = unspecified) and the matrix and range used for YUV → RGB
        (``video:yuv_matrix``, ``video:yuv_range``).

    Raises
    ------
    ImageError
        Not a readable video, no video stream, over budget, the frame or time is
        out of range, or the data is corrupt.
    OptionError
        Both ``frame`` and ``time_s`` are given, or one of them is not a number.
    """
    p, _ = check_file(path)
    index, seconds = _check_selection(frame, time_s)
    max_pixels = check_budget(p, "max_pixels", max_pixels)
    max_bytes = check_budget(p, "max_bytes", max_bytes)
    av = _av()
    container = _open(p)
    try:
        st = _stream(p, container)
        cc = st.codec_context
        _check_frame_size(p, int(cc.width), int(cc.height), max_pixels, max_bytes)
        md = _header(p, container, st)
        fps = _fps(st)
        frames = _count_frames(p, st)
        if seconds is not None:
            duration = md.get("video:duration_s") or (frames / fps if fps else 0.0)
            if seconds > duration + 1e-9 or (frames and fps and seconds * fps >= frames):
                raise ImageError(
                    p, f"time {seconds:g} s requested but the video lasts {float(duration):g} s"
                )
        elif index >= frames:
            raise ImageError(
                p,
                f"frame {index} requested but the video has {frames} frame"
                f"{'s' if frames != 1 else ''} (0 to {frames - 1})",
            )
        try:
            vf, found = _decode_at(container, st, fps, index, seconds)
        except MemoryError:
            raise ImageError(p, "out of memory decoding the video frame") from None
        except av.FFmpegError as exc:
            raise ImageError(p, f"corrupt video data: {_message(exc, p)}") from None
        if vf is None:
            what = f"time {seconds:g} s" if seconds is not None else f"frame {index}"
            raise ImageError(p, f"could not decode {what}: the stream ended before it")
        pixels, bits, is_float, conv = _to_rgb(p, vf)
        md.update(_tags(st, vf))
        md.update(conv)
        md["video:time_s"] = _frame_time(vf, st)
        md["video:pix_fmt"] = str(vf.format.name)
    finally:
        container.close()
    names = ("R", "G", "B", "A")[: pixels.shape[2]] if pixels.shape[2] != 1 else ("Y",)
    if pixels.shape[2] == 2:
        names = ("Y", "A")
    if "A" in names:
        md["oiio:UnassociatedAlpha"] = 1
    return Image(
        path=p,
        format=os.path.splitext(p)[1].lower().lstrip(".") or "video",
        pixels=pixels,
        channel_names=names,
        bit_depth=bits,
        is_float=is_float,
        frames=max(frames, found + 1),
        frame=found,
        metadata=md,
    )


def _check_selection(frame: int | None, time_s: float | None) -> tuple[int, float | None]:
    if frame is not None and time_s is not None:
        raise OptionError("--time", "give --frame or --time, not both")
    if time_s is not None:
        return 0, check_time(time_s)
    if frame is None:
        return 0, None
    try:
        f = operator.index(frame)
    except TypeError:
        raise OptionError("--frame", f"expected a frame index (integer), got {frame!r}") from None
    if f < 0:
        raise OptionError("--frame", f"expected a frame index of 0 or more, got {f}")
    return f, None


def _frame_time(vf: Any, st: Any) -> float:
    if vf.pts is None or not st.time_base:
        return float(vf.time or 0.0)
    start = st.start_time or 0
    return float((vf.pts - start) * st.time_base)


def _decode_at(
    container: Any, st: Any, fps: Fraction, index: int, seconds: float | None
) -> tuple[Any, int]:
    """Seek near the target and decode forward; (frame, its index) or (None, -1)."""
    target_s = seconds if seconds is not None else (float(index / fps) if fps else 0.0)
    tb = st.time_base
    start = st.start_time or 0
    if target_s > 0 and tb:
        container.seek(int(start + target_s / tb), stream=st, backward=True, any_frame=False)
    previous = None
    previous_index = -1
    for n, vf in enumerate(container.decode(st)):
        t = _frame_time(vf, st) if vf.pts is not None else (n / float(fps) if fps else n)
        k = round(t * float(fps)) if fps else n
        if seconds is None:
            if k == index:
                return vf, k
            if k > index:
                return (previous, previous_index) if previous is not None else (None, -1)
        else:
            if t > seconds + 1e-9:
                return (previous, previous_index) if previous is not None else (vf, k)
        previous, previous_index = vf, k
    if seconds is not None and previous is not None:
        return previous, previous_index
    return None, -1


def _to_rgb(p: str, vf: Any) -> tuple[np.ndarray, int, bool, dict[str, Any]]:
    from av.video.reformatter import ColorRange, Interpolation

    fmt = vf.format
    bits, is_float, alpha, grey = _format_bits(fmt)
    conv: dict[str, Any] = {}
    if is_float:
        out = "grayf32le" if grey and not alpha else ("gbrapf32le" if alpha else "gbrpf32le")
    elif grey:
        out = "gray" if bits <= 8 else "gray16le"
    elif bits <= 8:
        out = "rgba" if alpha else "rgb24"
    else:
        out = "rgba64le" if alpha else "rgb48le"
    kwargs: dict[str, Any] = {
        "format": out,
        "interpolation": Interpolation.BILINEAR | Interpolation.ACCURATE_RND,
    }
    if not fmt.is_rgb and not grey:
        matrix = int(vf.colorspace or 2)
        assumed_matrix = matrix not in _MATRICES
        if assumed_matrix:
            hd = vf.height >= 720 or vf.width >= 1280
            matrix = 1 if hd else 5
        matrix = 5 if matrix == 6 else matrix
        rng = int(vf.color_range or 0)
        assumed_range = rng not in _RANGES
        if assumed_range:
            rng = 1
        kwargs.update(
            src_colorspace=matrix,
            src_color_range=ColorRange(rng),
            dst_color_range=ColorRange.JPEG,
        )
        conv["video:yuv_matrix"] = _MATRICES[matrix] + (" (assumed)" if assumed_matrix else "")
        conv["video:yuv_range"] = _RANGES[rng] + (" (assumed)" if assumed_range else "")
    arr = np.asarray(vf.reformat(**kwargs).to_ndarray())
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if is_float:
        arr = arr.astype(np.float32, copy=False)
    elif arr.dtype not in (np.uint8, np.uint16):
        arr = arr.astype(np.uint16)
    return np.ascontiguousarray(arr), bits, is_float, conv
