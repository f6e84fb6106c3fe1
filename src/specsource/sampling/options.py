"""Options of the sampling stage: ray budget, wavelengths, sampler, and the manual's rgb3 mode.

Each dataclass checks its values on construction (messages name the CLI option).
"""

from __future__ import annotations

from dataclasses import dataclass

from specsource._validate import choice, integer, number, pair, triple
from specsource.errors import OptionError

__all__ = [
    "DEFAULT_WAVELENGTHS_NM",
    "MAX_BANDS",
    "MAX_RAYS",
    "MAX_RAYS_PER_PIXEL",
    "SAMPLERS",
    "BudgetOptions",
    "Rgb3Options",
    "SamplingOptions",
    "WavelengthOptions",
]

#: Dominant wavelengths of the sRGB primaries, nm (red, green, blue).
DEFAULT_WAVELENGTHS_NM = (611.0, 549.0, 464.0)

SAMPLERS = ("stratified", "random")

#: Most uniform bands (``--bands N``).
MAX_BANDS = 2000

#: Most rays a job may ask for (``--rays``): 10^12, tens of terabytes in any format.
MAX_RAYS = 10**12

#: Most rays a pixel may ask for (``--rays-per-pixel`` of either mode, ``--min-rays-per-pixel``):
#: 10^9, so that a count for every pixel of the largest image (2^28 pixels, three channels)
#: still fits a 64-bit integer.
MAX_RAYS_PER_PIXEL = 10**9


@dataclass(frozen=True)
class BudgetOptions:
    """How many rays a spectral job draws and how they are shared among pixels.

    Parameters
    ----------
    rays_per_pixel
        Mean rays per lit pixel (``--rays-per-pixel``; default 10 unless ``rays``), at most
        :data:`MAX_RAYS_PER_PIXEL`.
    rays
        Total rays (``--rays``), instead of ``rays_per_pixel``; 1 to :data:`MAX_RAYS`.
    min_rays_per_pixel
        At least this many rays for every lit pixel, 0 to :data:`MAX_RAYS_PER_PIXEL`.
    """

    rays_per_pixel: float | None = None
    rays: int | None = None
    min_rays_per_pixel: int = 0

    def __post_init__(self) -> None:
        if self.rays is not None and self.rays_per_pixel is not None:
            raise OptionError("--rays", "give --rays or --rays-per-pixel, not both")
        if self.rays is not None:
            n = integer(self.rays, "--rays", minimum=1, maximum=MAX_RAYS, what="rays")
            object.__setattr__(self, "rays", n)
        elif self.rays_per_pixel is not None:
            m = number(
                self.rays_per_pixel, "--rays-per-pixel", positive=True, maximum=MAX_RAYS_PER_PIXEL
            )
            object.__setattr__(self, "rays_per_pixel", m)
        low = integer(
            self.min_rays_per_pixel,
            "--min-rays-per-pixel",
            maximum=MAX_RAYS_PER_PIXEL,
            what="rays",
        )
        object.__setattr__(self, "min_rays_per_pixel", low)

    @property
    def mean_rays_per_pixel(self) -> float | None:
        """``rays_per_pixel`` with its default (10) when no total was given."""
        if self.rays is not None:
            return None
        return 10.0 if self.rays_per_pixel is None else float(self.rays_per_pixel)


@dataclass(frozen=True)
class WavelengthOptions:
    """Which wavelengths the rays carry.

    Parameters
    ----------
    bands
        Number of uniform bands, ``"auto"``, or None for a continuous spectrum.
    tolerance
        ``bands="auto"``: largest relative spectral error allowed.
    range_nm
        Range the rays span, nm, within 360–830.
    """

    bands: int | str | None = None
    tolerance: float = 0.05
    range_nm: tuple[float, float] = (380.0, 780.0)

    def __post_init__(self) -> None:
        if self.bands is not None and not (
            isinstance(self.bands, str) and self.bands.lower() == "auto"
        ):
            nb = integer(self.bands, "--bands", minimum=1, maximum=MAX_BANDS, what="bands")
            object.__setattr__(self, "bands", nb)
        elif isinstance(self.bands, str):
            object.__setattr__(self, "bands", "auto")
        tol = number(self.tolerance, "--tolerance", positive=True)
        if tol >= 1:
            raise OptionError(
                "--tolerance", f"expected a relative error below 1, got {self.tolerance!r}"
            )
        object.__setattr__(self, "tolerance", tol)
        lo, hi = pair(self.range_nm, "--wavelength-range")
        if not (360.0 <= lo < hi <= 830.0):
            raise OptionError(
                "--wavelength-range", f"expected MIN < MAX within 360-830 nm, got {lo:g},{hi:g}"
            )
        object.__setattr__(self, "range_nm", (lo, hi))


@dataclass(frozen=True)
class SamplingOptions:
    """How the spectral sampler places its points.

    Parameters
    ----------
    sampler
        ``"stratified"`` (Latin hypercube per pixel) or ``"random"``.
    """

    sampler: str = "stratified"

    def __post_init__(self) -> None:
        object.__setattr__(self, "sampler", choice(self.sampler, "--sampler", SAMPLERS))


@dataclass(frozen=True)
class Rgb3Options:
    """Three-colour compatibility mode (``DESIGN.md`` §4, the manual's algorithm).

    Parameters
    ----------
    rays_per_pixel
        ``M``, the maximum rays per pixel and channel (a code value of 255 gets ``M``),
        1 to :data:`MAX_RAYS_PER_PIXEL`.
    wavelengths_nm
        Wavelength of the red, green and blue rays, nm.
    weights
        Channel weights ``w_c`` multiplying each channel's flux.
    luminance_scale, luminance_gamma, luminance_offset
        ``k``, ``γ`` and ``L0`` of ``L(C) = k·(C/255)^γ + L0``.
    """

    rays_per_pixel: int = 10
    wavelengths_nm: tuple[float, float, float] = DEFAULT_WAVELENGTHS_NM
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    luminance_scale: float = 1.0
    luminance_gamma: float = 1.0
    luminance_offset: float = 0.0

    def __post_init__(self) -> None:
        m = integer(
            self.rays_per_pixel,
            "--rays-per-pixel",
            minimum=1,
            maximum=MAX_RAYS_PER_PIXEL,
            what="rays",
        )
        object.__setattr__(self, "rays_per_pixel", m)
        wl = triple(self.wavelengths_nm, "--wavelengths-nm")
        if any(not (100.0 <= w <= 20000.0) for w in wl):
            raise OptionError(
                "--wavelengths-nm", f"expected wavelengths in nm between 100 and 20000, got {wl}"
            )
        object.__setattr__(self, "wavelengths_nm", wl)
        w = triple(self.weights, "--weights")
        if any(x < 0 for x in w):
            raise OptionError("--weights", f"expected non-negative weights, got {w}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(
            self, "luminance_scale", number(self.luminance_scale, "--luminance-scale")
        )
        object.__setattr__(
            self,
            "luminance_gamma",
            number(self.luminance_gamma, "--luminance-gamma", positive=True),
        )
        object.__setattr__(
            self, "luminance_offset", number(self.luminance_offset, "--luminance-offset")
        )
