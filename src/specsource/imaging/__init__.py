"""Image decoding: files (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR, video) to :class:`Image`."""

from __future__ import annotations

from specsource.imaging.decode import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_PIXELS,
    ImageInfo,
    probe_image,
    read_image,
)
from specsource.imaging.frames import frame_output_path, frame_range, parse_frame_range
from specsource.imaging.image import Image
from specsource.imaging.layers import list_layers, select_layer
from specsource.imaging.video import VideoInfo, probe_video, read_video_frame

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_PIXELS",
    "Image",
    "ImageInfo",
    "VideoInfo",
    "frame_output_path",
    "frame_range",
    "list_layers",
    "parse_frame_range",
    "probe_image",
    "probe_video",
    "read_image",
    "read_video_frame",
    "select_layer",
]
