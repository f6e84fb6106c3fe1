"""Options of the image stage: which layer is decoded, which pixels are kept."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from specsource._validate import number
from specsource.errors import OptionError
from specsource.imaging.spectral import parse_spectral_units

__all__ = ["ImageOptions"]


def _crop(value: Any) -> tuple[int, int, int, int]:
    parts = (
        [p for p in value.replace(" ", ",").split(",") if p]
        if isinstance(value, str)
        else list(value)
    )
    if len(parts) != 4:
        raise OptionError("--crop", f"expected X,Y,W,H in pixels, got {value!r}")
    x, y, w, h = (int(number(p, "--crop", integer=True)) for p in parts)
    if x < 0 or y < 0 or w <= 0 or h <= 0:
        raise OptionError("--crop", f"expected X,Y >= 0 and W,H > 0, got {value!r}")
    return (x, y, w, h)


@dataclass(frozen=True)
class ImageOptions:
    """The part of the file that becomes the source.

    Parameters
    ----------
    layer
        EXR layer to decode (spectral mode): an RGB layer, or a spectral one (``"S0"``,
        ``"T"``).
    spectral_units
        Units of a spectral image's values (``"W/(m2 sr nm)"``, ``"uW/(cm2 sr nm)"``,
        ``"reflectance"``...), overriding the file's; needed for an ENVI cube that states
        none.  Checked here (:func:`~specsource.imaging.spectral.parse_spectral_units`).
    ignore_spectra
        Use a spectral OpenEXR's RGB channels, not its spectra.
    crop
        ``(x, y, w, h)`` pixels of the image to convert (their place in the scene is kept).
    downsample
        Average ``F × F`` pixel blocks in linear light first (spectral mode).
    """

    layer: str | None = None
    crop: tuple[int, int, int, int] | None = None
    downsample: int = 1
    spectral_units: str | None = None
    ignore_spectra: bool = False

    def __post_init__(self) -> None:
        if self.spectral_units is not None:
            parse_spectral_units(str(self.spectral_units))
            object.__setattr__(self, "spectral_units", str(self.spectral_units))
        if not isinstance(self.ignore_spectra, bool):
            raise OptionError(
                "--ignore-spectra", f"expected true or false, got {self.ignore_spectra!r}"
            )
        if self.crop is not None:
            object.__setattr__(self, "crop", _crop(self.crop))
        d = number(self.downsample, "--downsample", positive=True, integer=True)
        object.__setattr__(self, "downsample", int(d))
