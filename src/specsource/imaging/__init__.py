"""Image decoding: files (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR) to :class:`Image`."""

from __future__ import annotations

from specsource.imaging.decode import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_PIXELS,
    ImageInfo,
    probe_image,
    read_image,
)
from specsource.imaging.image import Image

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_PIXELS",
    "Image",
    "ImageInfo",
    "probe_image",
    "read_image",
]
