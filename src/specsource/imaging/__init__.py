"""The image stage: files (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR, video) to :class:`Image`.

Decoding (:func:`read_image`, :func:`probe_image`, :func:`read_video_frame`), OpenEXR
layers and parts (:func:`select_layer`), frame ranges, and the part of the picture that
becomes the source (:func:`crop_region`, :func:`downsample`).  This is the first stage of
the pipeline: nothing here imports colour management.
"""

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
from specsource.imaging.region import Crop, crop_region, crop_scene, downsample
from specsource.imaging.video import VideoInfo, probe_video, read_video_frame

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_PIXELS",
    "Crop",
    "Image",
    "ImageInfo",
    "VideoInfo",
    "crop_region",
    "crop_scene",
    "downsample",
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
