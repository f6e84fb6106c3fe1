"""The decoded image type every later stage consumes: :class:`Image`."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import ImageError, SpecsourceWarning
from specsource.imaging.spectral import SpectralCube

__all__ = ["Image", "coverage", "spectral_only_error", "stores_cmyk"]


@dataclass(frozen=True, eq=False)
class Image:
    """A decoded image frame, pixels at their stored depth, with its file metadata.

    Parameters
    ----------
    path
        The file it came from (``"<memory>"`` for images built in code).
    format
        OpenImageIO's format name (``"png"``, ``"jpeg"``, ``"bmp"``, ``"gif"``,
        ``"tiff"``, ``"hdr"``, ``"openexr"``...).
    pixels : (H, W, C) ndarray
        Pixel values as stored: ``uint8`` or ``uint16`` code values, or
        ``float32`` for half and float files (half is widened on read).
    channel_names
        One name per channel (``"R", "G", "B", "A"``, or ``"Y"`` for grey).
    bit_depth
        Bits per stored sample: 8, 16 (integer or half) or 32 (float).
    is_float
        Whether the samples are floating point.
    frames
        How many frames (sub-images) the file holds.
    frame
        Which of them this is (0-based).
    metadata
        File attributes as OpenImageIO reports them (``ICCProfile`` bytes,
        ``oiio:ColorSpace``, ``oiio:Gamma``, ``CICP``, ``chromaticities``...).
    cmyk : (H, W, 4) ndarray of uint8, optional
        The stored samples of a CMYK (or YCCK) JPEG, which ``pixels`` hold only as
        OpenImageIO's naive RGB conversion; colour management converts these with
        the file's CMYK ICC profile.  ``None`` for every other image, and where
        they could not be read (``metadata["specsource:cmyk_error"]`` says why).
    spectral : SpectralCube, optional
        The measured spectra of a spectral image (a spectral OpenEXR's ``S0`` or ``T``
        layer, an ENVI cube), read in row strips; ``None`` for RGB images.  ``pixels``
        then hold the file's other channels (an EXR's R, G, B preview) or none at all
        (shape ``(H, W, 0)``: ENVI, or an EXR without a preview).
    """

    path: str
    format: str
    pixels: np.ndarray
    channel_names: tuple[str, ...]
    bit_depth: int
    is_float: bool
    frames: int = 1
    frame: int = 0
    metadata: dict[str, Any] = field(default_factory=dict)
    cmyk: npt.NDArray[np.uint8] | None = field(default=None, repr=False)
    spectral: SpectralCube | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.pixels.ndim != 3:
            raise ValueError(f"Image.pixels: expected (H, W, C), got shape {self.pixels.shape}")
        if len(self.channel_names) != self.pixels.shape[2]:
            raise ValueError(
                f"Image.channel_names: {len(self.channel_names)} names for "
                f"{self.pixels.shape[2]} channels"
            )
        if self.cmyk is not None and self.cmyk.shape != (*self.pixels.shape[:2], 4):
            raise ValueError(
                f"Image.cmyk: expected shape {(*self.pixels.shape[:2], 4)}, got {self.cmyk.shape}"
            )
        cube = self.spectral
        if cube is not None and (cube.height, cube.width) != self.pixels.shape[:2]:
            raise ValueError(
                f"Image.spectral: a {cube.width}x{cube.height} cube for a "
                f"{self.width}x{self.height} image"
            )

    @property
    def height(self) -> int:
        """Rows (pixels)."""
        return int(self.pixels.shape[0])

    @property
    def width(self) -> int:
        """Columns (pixels)."""
        return int(self.pixels.shape[1])

    @property
    def channels(self) -> int:
        """Number of channels."""
        return int(self.pixels.shape[2])

    @property
    def alpha_index(self) -> int | None:
        """Index of the alpha channel, or None."""
        for i, name in enumerate(self.channel_names):
            if name.upper() in ("A", "ALPHA"):
                return i
        return None

    @property
    def is_cmyk(self) -> bool:
        """Whether the file stores CMYK (or YCCK) samples: a CMYK JPEG (see :attr:`cmyk`)."""
        return stores_cmyk(self.metadata)

    def colour_channels(self) -> np.ndarray:
        """The three colour channels ``(H, W, 3)`` at stored depth (grey is replicated)."""
        alpha = self.alpha_index
        idx = [i for i in range(self.channels) if i != alpha]
        if len(idx) >= 3:
            return self.pixels[..., idx[:3]]
        if len(idx) == 1:
            return np.repeat(self.pixels[..., idx[:1]], 3, axis=2)
        if len(idx) == 2:  # e.g. luminance + something: take the first as grey
            return np.repeat(self.pixels[..., idx[:1]], 3, axis=2)
        if self.spectral is not None:
            raise spectral_only_error(self)
        raise ValueError(f"{self.path}: no colour channels in {self.channel_names}")

    def alpha(self) -> np.ndarray | None:
        """Alpha as float in [0, 1], shape ``(H, W)``, or None when the image has none."""
        a = self.alpha_index
        if a is None:
            return None
        return coverage(self.pixels[..., a])

    def code_values_8bit(self) -> np.ndarray:
        """Colour channels as 8-bit code values ``(H, W, 3)`` uint8, as the manual uses them.

        8-bit files are returned as stored.  Other depths become 0-255 with a
        :class:`~specsource.errors.SpecsourceWarning` saying how: 16-bit samples are
        rescaled (``round(C / 257)``), float samples clipped to [0, 1] (the warning counts
        those outside) and scaled (``round(255 * clip(v, 0, 1))``).  NaN and Inf must be
        handled before (the ``--nan`` policy); were any left, NaN would become 0 and ±Inf
        1 or 0.
        """
        rgb = self.colour_channels()
        if rgb.dtype == np.uint8:
            return np.ascontiguousarray(rgb)
        if rgb.dtype == np.uint16:
            warnings.warn(
                f"{self.path}: {self.bit_depth}-bit integer samples rescaled to 8-bit code "
                "values 0-255 for rgb3 mode",
                SpecsourceWarning,
                stacklevel=2,
            )
            return ((rgb.astype(np.uint32) * 2 + 257) // 514).astype(np.uint8)
        v = np.nan_to_num(rgb.astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0)
        outside = int(np.count_nonzero((v < 0.0) | (v > 1.0)))
        clipped = f" ({outside} of {v.size} outside it)" if outside else ""
        warnings.warn(
            f"{self.path}: {self.bit_depth}-bit float samples clipped to [0, 1]{clipped} and "
            "scaled to 8-bit code values 0-255 for rgb3 mode",
            SpecsourceWarning,
            stacklevel=2,
        )
        return np.rint(np.clip(v, 0.0, 1.0) * 255.0).astype(np.uint8)


def spectral_only_error(image: Image) -> ImageError:
    """The error for a spectral image without RGB channels given to an RGB stage.

    Spectral mode converts the measured spectra themselves (no RGB is read); rgb3 mode,
    linearisation and the other RGB stages need R, G, B channels, which such a file lacks.
    """
    cube = image.spectral
    what = cube.describe() if cube is not None else "spectral data"
    return ImageError(
        image.path,
        f"the file holds spectra only ({what}) and no RGB channels, which rgb3 mode and "
        "the RGB stages need; convert it in spectral mode, which uses the spectra",
    )


def stores_cmyk(metadata: Mapping[str, Any]) -> bool:
    """Whether file attributes (:attr:`Image.metadata`) say the samples are CMYK or YCCK."""
    return str(metadata.get("jpeg:ColorSpace", "")).upper() in ("CMYK", "YCCK")


def coverage(values: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
    """Alpha samples as coverage in [0, 1], float32.

    Float samples are clipped to [0, 1]; integer code values are divided by their
    type's maximum (255, 65535).
    """
    if values.dtype.kind == "f":
        return np.clip(values.astype(np.float32), 0.0, 1.0)
    return values.astype(np.float32) / np.float32(np.iinfo(values.dtype).max)
