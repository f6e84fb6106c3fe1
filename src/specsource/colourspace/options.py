"""Options of the linearisation stage: colour space, policies, absolute scale."""

from __future__ import annotations

from dataclasses import dataclass

from specsource._validate import number

__all__ = ["ColourOptions"]


@dataclass(frozen=True)
class ColourOptions:
    """Decoded pixels → linear working-space RGB in cd/m².

    Parameters
    ----------
    colourspace
        Input colour space, overriding detection.
    working_space
        Linear working space of the upsampling.
    nan, gamut
        Policies for NaN/Inf and for out-of-gamut components (checked by
        :func:`specsource.colourspace.linearise`).
    white_luminance
        cd/m² that RGB 1.0 means (default: the file's, else 100).
    exposure
        Exposure adjustment, EV.
    """

    colourspace: str | None = None
    working_space: str = "sRGB"
    nan: str = "error"
    gamut: str = "clip"
    white_luminance: float | None = None
    exposure: float = 0.0

    def __post_init__(self) -> None:
        if self.white_luminance is not None:
            object.__setattr__(
                self,
                "white_luminance",
                number(self.white_luminance, "--white-luminance", positive=True),
            )
        object.__setattr__(self, "exposure", number(self.exposure, "--exposure"))
