"""Options of the upsampling stage: which model turns linear RGB into spectra, and how."""

from __future__ import annotations

from dataclasses import dataclass

from specsource._validate import choice, number
from specsource.errors import OptionError

__all__ = ["INTERPRETATIONS", "UpsamplingOptions"]

#: How the spectral mode reads pixel values.
INTERPRETATIONS = ("emission", "reflectance")


@dataclass(frozen=True)
class UpsamplingOptions:
    """RGB → spectrum.

    Parameters
    ----------
    method
        Upsampling method (a key of ``specsource.spectra.UPSAMPLE_METHODS``).
    refine
        Gauss–Newton refinement steps (``jakob2019`` only).
    interpretation
        ``"emission"`` (RGB is emitted light) or ``"reflectance"`` (lit by ``illuminant``).
    illuminant
        Scene illuminant of the reflectance interpretation (colour-science name).
    """

    method: str = "jakob2019"
    refine: int = 0
    interpretation: str = "emission"
    illuminant: str | None = None

    def __post_init__(self) -> None:
        r = number(self.refine, "--refine", integer=True)
        if r < 0:
            raise OptionError(
                "--refine", f"expected a non-negative whole number, got {self.refine!r}"
            )
        object.__setattr__(self, "refine", int(r))
        object.__setattr__(
            self,
            "interpretation",
            choice(self.interpretation, "--interpretation", INTERPRETATIONS),
        )
        if self.illuminant is not None and self.interpretation != "reflectance":
            raise OptionError("--illuminant", "applies to --interpretation reflectance only")
