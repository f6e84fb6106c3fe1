"""Job configuration: frozen dataclasses, built from option names (CLI or TOML).

Every option has one spelling, used by the CLI (``--scene-width``), the TOML
file given to ``--config`` (``scene-width = 3000``) and :func:`build_config`.
Precedence: built-in defaults < TOML file < explicit options.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from specsource.errors import OptionError
from specsource.geometry import Scene, Target

__all__ = [
    "MODES",
    "OPTION_NAMES",
    "ConvertConfig",
    "Rgb3Options",
    "SceneSpec",
    "SpectralOptions",
    "build_config",
    "load_toml",
]

#: Conversion modes: ``spectral`` (default) and the manual's ``rgb3``.
MODES = ("spectral", "rgb3")

#: How the spectral mode reads pixel values.
INTERPRETATIONS = ("emission", "reflectance")
SAMPLERS = ("stratified", "random")
UNITS = ("radiometric", "photometric")

#: Dominant wavelengths of the sRGB primaries, nm (red, green, blue).
DEFAULT_WAVELENGTHS_NM = (611.0, 549.0, 464.0)


def _number(value: Any, option: str, *, positive: bool = False, integer: bool = False) -> float:
    what = "a positive number" if positive else "a number"
    if isinstance(value, bool):
        raise OptionError(option, f"expected {what}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(option, f"expected {what}, got {value!r}") from None
    if not math.isfinite(v):
        raise OptionError(option, f"expected a finite number, got {value!r}")
    if integer and v != int(v):
        raise OptionError(option, f"expected a whole number, got {value!r}")
    if positive and v <= 0:
        raise OptionError(option, f"expected a positive number, got {value!r}")
    return v


def _triple(value: Any, option: str) -> tuple[float, float, float]:
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", ",").split(",") if p]
    elif isinstance(value, list | tuple):
        parts = list(value)
    else:
        raise OptionError(option, f"expected three numbers X,Y,Z, got {value!r}")
    if len(parts) != 3:
        raise OptionError(option, f"expected three comma-separated numbers, got {value!r}")
    return tuple(_number(p, option) for p in parts)  # type: ignore[return-value]


@dataclass(frozen=True)
class Rgb3Options:
    """Three-colour compatibility mode (``DESIGN.md`` §4, the manual's algorithm).

    Parameters
    ----------
    rays_per_pixel
        ``M``, the maximum rays per pixel and channel (a code value of 255 gets ``M``).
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
        m = _number(self.rays_per_pixel, "--rays-per-pixel", positive=True, integer=True)
        object.__setattr__(self, "rays_per_pixel", int(m))
        wl = _triple(self.wavelengths_nm, "--wavelengths-nm")
        if any(not (100.0 <= w <= 20000.0) for w in wl):
            raise OptionError(
                "--wavelengths-nm", f"expected wavelengths in nm between 100 and 20000, got {wl}"
            )
        object.__setattr__(self, "wavelengths_nm", wl)
        w = _triple(self.weights, "--weights")
        if any(x < 0 for x in w):
            raise OptionError("--weights", f"expected non-negative weights, got {w}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(
            self, "luminance_scale", _number(self.luminance_scale, "--luminance-scale")
        )
        object.__setattr__(
            self,
            "luminance_gamma",
            _number(self.luminance_gamma, "--luminance-gamma", positive=True),
        )
        object.__setattr__(
            self, "luminance_offset", _number(self.luminance_offset, "--luminance-offset")
        )


def _choice(value: Any, option: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value.lower() not in choices:
        raise OptionError(option, f"expected one of {', '.join(choices)}, got {value!r}")
    return value.lower()


def _pair(value: Any, option: str) -> tuple[float, float]:
    parts = [p for p in value.replace(" ", ",").split(",") if p] if isinstance(value, str) else list(value)
    if len(parts) != 2:
        raise OptionError(option, f"expected two comma-separated numbers MIN,MAX, got {value!r}")
    return tuple(_number(p, option) for p in parts)  # type: ignore[return-value]


@dataclass(frozen=True)
class SpectralOptions:
    """Spectral mode (``DESIGN.md`` §5, §6): colour management, upsampling, budget, wavelengths.

    Parameters
    ----------
    rays_per_pixel
        Mean rays per lit pixel (``--rays-per-pixel``; default 10 unless ``rays``).
    rays
        Total rays (``--rays``), instead of ``rays_per_pixel``.
    min_rays_per_pixel
        At least this many rays for every lit pixel.
    bands
        Number of uniform bands, ``"auto"``, or None for a continuous spectrum.
    tolerance
        ``bands="auto"``: largest relative spectral error allowed.
    wavelength_range_nm
        Range the rays span, nm, within 360–830.
    method
        Upsampling method (a key of ``specsource.spectra.UPSAMPLE_METHODS``).
    refine
        Gauss–Newton refinement steps (``jakob2019`` only).
    interpretation
        ``"emission"`` (RGB is emitted light) or ``"reflectance"`` (lit by ``illuminant``).
    illuminant
        Scene illuminant of the reflectance interpretation (colour-science name).
    sampler
        ``"stratified"`` or ``"random"``.
    colourspace
        Input colour space, overriding detection.
    working_space
        Linear working space of the upsampling.
    nan, gamut
        Policies for NaN/Inf and for out-of-gamut components.
    white_luminance
        cd/m² that RGB 1.0 means (default: the file's, else 100).
    exposure
        Exposure adjustment, EV.
    layer
        EXR layer.
    downsample
        Average ``F × F`` pixel blocks first.
    """

    rays_per_pixel: float | None = None
    rays: int | None = None
    min_rays_per_pixel: int = 0
    bands: int | str | None = None
    tolerance: float = 0.05
    wavelength_range_nm: tuple[float, float] = (380.0, 780.0)
    method: str = "jakob2019"
    refine: int = 0
    interpretation: str = "emission"
    illuminant: str | None = None
    sampler: str = "stratified"
    colourspace: str | None = None
    working_space: str = "sRGB"
    nan: str = "error"
    gamut: str = "clip"
    white_luminance: float | None = None
    exposure: float = 0.0
    layer: str | None = None
    downsample: int = 1

    def __post_init__(self) -> None:
        if self.rays is not None and self.rays_per_pixel is not None:
            raise OptionError("--rays", "give --rays or --rays-per-pixel, not both")
        if self.rays is not None:
            object.__setattr__(self, "rays", int(_number(self.rays, "--rays", positive=True, integer=True)))
        elif self.rays_per_pixel is not None:
            object.__setattr__(self, "rays_per_pixel", _number(self.rays_per_pixel, "--rays-per-pixel", positive=True))
        m = _number(self.min_rays_per_pixel, "--min-rays-per-pixel", integer=True)
        if m < 0:
            raise OptionError("--min-rays-per-pixel", f"expected a non-negative whole number, got {self.min_rays_per_pixel!r}")
        object.__setattr__(self, "min_rays_per_pixel", int(m))
        if self.bands is not None and not (isinstance(self.bands, str) and self.bands.lower() == "auto"):
            nb = _number(self.bands, "--bands", positive=True, integer=True)
            if nb > 2000:
                raise OptionError("--bands", f"expected at most 2000 bands, got {self.bands!r}")
            object.__setattr__(self, "bands", int(nb))
        elif isinstance(self.bands, str):
            object.__setattr__(self, "bands", "auto")
        tol = _number(self.tolerance, "--tolerance", positive=True)
        if tol >= 1:
            raise OptionError("--tolerance", f"expected a relative error below 1, got {self.tolerance!r}")
        lo, hi = _pair(self.wavelength_range_nm, "--wavelength-range")
        if not (360.0 <= lo < hi <= 830.0):
            raise OptionError(
                "--wavelength-range", f"expected MIN < MAX within 360-830 nm, got {lo:g},{hi:g}"
            )
        object.__setattr__(self, "wavelength_range_nm", (lo, hi))
        r = _number(self.refine, "--refine", integer=True)
        if r < 0:
            raise OptionError("--refine", f"expected a non-negative whole number, got {self.refine!r}")
        object.__setattr__(self, "refine", int(r))
        object.__setattr__(self, "interpretation", _choice(self.interpretation, "--interpretation", INTERPRETATIONS))
        object.__setattr__(self, "sampler", _choice(self.sampler, "--sampler", SAMPLERS))
        if self.illuminant is not None and self.interpretation != "reflectance":
            raise OptionError("--illuminant", "applies to --interpretation reflectance only")
        if self.white_luminance is not None:
            object.__setattr__(
                self, "white_luminance", _number(self.white_luminance, "--white-luminance", positive=True)
            )
        object.__setattr__(self, "exposure", _number(self.exposure, "--exposure"))
        d = _number(self.downsample, "--downsample", positive=True, integer=True)
        object.__setattr__(self, "downsample", int(d))

    @property
    def mean_rays_per_pixel(self) -> float | None:
        """``rays_per_pixel`` with its default (10) when no total was given."""
        if self.rays is not None:
            return None
        return 10.0 if self.rays_per_pixel is None else float(self.rays_per_pixel)


@dataclass(frozen=True)
class SceneSpec:
    """The scene as the user gave it: a missing width or height follows the image aspect.

    Parameters
    ----------
    width_mm, height_mm
        Scene size, mm.  If only one is given the other makes the pixels square;
        if neither, the width is 3000 mm (the manual's example).
    origin_mm, normal, up
        As :class:`~specsource.geometry.Scene`.
    """

    width_mm: float | None = None
    height_mm: float | None = None
    origin_mm: tuple[float, float, float] = (0.0, 0.0, -10000.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)

    def __post_init__(self) -> None:
        for name, value in (("--scene-width", self.width_mm), ("--scene-height", self.height_mm)):
            if value is not None:
                _number(value, name, positive=True)
        self.resolve(1, 1)  # validates the vectors now, before any image is read

    def resolve(self, width_px: int, height_px: int) -> Scene:
        """The :class:`~specsource.geometry.Scene` for an image of this many pixels."""
        aspect = height_px / width_px
        w, h = self.width_mm, self.height_mm
        if w is None and h is None:
            w = 3000.0
        if h is None:
            h = float(w) * aspect  # type: ignore[arg-type]
        if w is None:
            w = float(h) / aspect
        return Scene(
            width_mm=float(w),
            height_mm=float(h),
            origin_mm=self.origin_mm,
            normal=self.normal,
            up=self.up,
        )


@dataclass(frozen=True)
class ConvertConfig:
    """Everything :func:`specsource.convert` needs besides the image and the output path.

    Parameters
    ----------
    mode
        ``"spectral"`` (default) or ``"rgb3"``.
    format
        Output format name, or None to infer it from the output suffix.
    scene, target
        Geometry (:mod:`specsource.geometry`).
    rgb3
        Options of the three-colour mode.
    spectral
        Options of the spectral mode.
    crop
        ``(x, y, w, h)`` pixels of the image to convert (its place in the scene is kept).
    seed
        Seed of the job's random streams; None draws one (and records it).
    chunk_rays
        Rays generated per chunk (memory bound; output does not depend on it).
    units
        ``"radiometric"`` (W) or, in spectral mode, ``"photometric"`` (lm).
    description
        Free text written into file headers.
    """

    mode: str = "spectral"
    format: str | None = None
    scene: SceneSpec = field(default_factory=SceneSpec)
    target: Target = field(default_factory=Target)
    rgb3: Rgb3Options = field(default_factory=Rgb3Options)
    spectral: SpectralOptions = field(default_factory=SpectralOptions)
    crop: tuple[int, int, int, int] | None = None
    seed: int | None = None
    chunk_rays: int = 1 << 18
    units: str = "radiometric"
    description: str = ""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise OptionError("--mode", f"expected one of {', '.join(MODES)}, got {self.mode!r}")
        if self.seed is not None:
            s = _number(self.seed, "--seed", integer=True)
            if s < 0:
                raise OptionError(
                    "--seed", f"expected a non-negative whole number, got {self.seed!r}"
                )
            object.__setattr__(self, "seed", int(s))
        c = _number(self.chunk_rays, "--chunk-rays", positive=True, integer=True)
        object.__setattr__(self, "chunk_rays", int(c))
        object.__setattr__(self, "units", _choice(self.units, "--units", UNITS))
        if self.mode == "rgb3" and self.units != "radiometric":
            raise OptionError("--units", "rgb3 mode writes radiometric units only (the manual's flux)")
        if self.crop is not None:
            parts = (
                [p for p in self.crop.replace(" ", ",").split(",") if p]
                if isinstance(self.crop, str)
                else list(self.crop)
            )
            if len(parts) != 4:
                raise OptionError("--crop", f"expected X,Y,W,H in pixels, got {self.crop!r}")
            x, y, w, h = (int(_number(p, "--crop", integer=True)) for p in parts)
            if x < 0 or y < 0 or w <= 0 or h <= 0:
                raise OptionError("--crop", f"expected X,Y >= 0 and W,H > 0, got {self.crop!r}")
            object.__setattr__(self, "crop", (x, y, w, h))

    def to_dict(self) -> dict[str, Any]:
        """The options as a JSON/TOML-friendly mapping keyed by option name."""
        out: dict[str, Any] = {"mode": self.mode, "format": self.format}
        out.update(
            {
                "scene-width": self.scene.width_mm,
                "scene-height": self.scene.height_mm,
                "scene-origin": list(self.scene.origin_mm),
                "scene-normal": list(self.scene.normal),
                "scene-up": list(self.scene.up),
            }
        )
        out.update(self.target.to_dict())
        if self.mode == "rgb3":
            out.update(
                {
                    "rays-per-pixel": self.rgb3.rays_per_pixel,
                    "wavelengths-nm": list(self.rgb3.wavelengths_nm),
                    "weights": list(self.rgb3.weights),
                    "luminance-scale": self.rgb3.luminance_scale,
                    "luminance-gamma": self.rgb3.luminance_gamma,
                    "luminance-offset": self.rgb3.luminance_offset,
                }
            )
        else:
            sp = self.spectral
            out.update(
                {
                    "rays-per-pixel": sp.rays_per_pixel,
                    "rays": sp.rays,
                    "min-rays-per-pixel": sp.min_rays_per_pixel,
                    "bands": sp.bands,
                    "tolerance": sp.tolerance if sp.bands == "auto" else None,
                    "wavelength-range": list(sp.wavelength_range_nm),
                    "method": sp.method,
                    "refine": sp.refine,
                    "interpretation": sp.interpretation,
                    "illuminant": sp.illuminant,
                    "sampler": sp.sampler,
                    "colourspace": sp.colourspace,
                    "working-space": sp.working_space,
                    "nan": sp.nan,
                    "gamut": sp.gamut,
                    "white-luminance": sp.white_luminance,
                    "exposure": sp.exposure,
                    "layer": sp.layer,
                    "downsample": sp.downsample,
                }
            )
        out.update({"crop": list(self.crop) if self.crop else None, "seed": self.seed, "units": self.units})
        return out


_SCENE_KEYS = {
    "scene-width": ("width_mm", "number"),
    "scene-height": ("height_mm", "number"),
    "scene-origin": ("origin_mm", "triple"),
    "scene-normal": ("normal", "triple"),
    "scene-up": ("up", "triple"),
}
_TARGET_KEYS = {
    "target": ("shape", "str"),
    "target-center": ("center_mm", "triple"),
    "target-normal": ("normal", "triple"),
    "target-up": ("up", "triple"),
    "target-radius": ("radius_mm", "number"),
    "target-width": ("width_mm", "number"),
    "target-height": ("height_mm", "number"),
}
_RGB3_KEYS = {
    "wavelengths-nm": ("wavelengths_nm", "triple"),
    "weights": ("weights", "triple"),
    "luminance-scale": ("luminance_scale", "number"),
    "luminance-gamma": ("luminance_gamma", "number"),
    "luminance-offset": ("luminance_offset", "number"),
}
_SPECTRAL_KEYS = {
    "rays": ("rays", "number"),
    "min-rays-per-pixel": ("min_rays_per_pixel", "number"),
    "bands": ("bands", "any"),
    "continuous": ("continuous", "bool"),
    "tolerance": ("tolerance", "number"),
    "wavelength-range": ("wavelength_range_nm", "any"),
    "method": ("method", "str"),
    "refine": ("refine", "number"),
    "interpretation": ("interpretation", "str"),
    "illuminant": ("illuminant", "str"),
    "sampler": ("sampler", "str"),
    "colourspace": ("colourspace", "str"),
    "working-space": ("working_space", "str"),
    "nan": ("nan", "str"),
    "gamut": ("gamut", "str"),
    "white-luminance": ("white_luminance", "number"),
    "exposure": ("exposure", "number"),
    "layer": ("layer", "str"),
    "downsample": ("downsample", "number"),
}
_TOP_KEYS = {
    "mode": ("mode", "str"),
    "crop": ("crop", "any"),
    "format": ("format", "str"),
    "seed": ("seed", "number"),
    "chunk-rays": ("chunk_rays", "number"),
    "units": ("units", "str"),
    "description": ("description", "str"),
}

#: Every option name :func:`build_config` and ``--config`` files accept.
OPTION_NAMES = tuple(
    sorted({*_SCENE_KEYS, *_TARGET_KEYS, *_RGB3_KEYS, *_SPECTRAL_KEYS, *_TOP_KEYS, "rays-per-pixel"})
)


def _convert(value: Any, kind: str, option: str) -> Any:
    if kind == "triple":
        return _triple(value, option)
    if kind == "str":
        if not isinstance(value, str):
            raise OptionError(option, f"expected text, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise OptionError(option, f"expected true or false, got {value!r}")
        return value
    return value  # numbers are validated by the dataclasses


def build_config(options: Mapping[str, Any]) -> ConvertConfig:
    """Build a :class:`ConvertConfig` from option names (``"scene-width"``...).

    ``None`` values mean "not given".  Unknown names are an error listing the
    valid ones.  Options of the other mode (``--weights`` with ``--mode
    spectral``, ``--bands`` with ``--mode rgb3``...) are an error.  A scene given
    only by its width (or height) gets the other side from the image aspect
    later (see :meth:`SceneSpec.resolve`).

    Raises
    ------
    OptionError
        For an unknown option or a bad value.
    """
    given = {k.removeprefix("--").replace("_", "-"): v for k, v in options.items() if v is not None}
    unknown = sorted(set(given) - set(OPTION_NAMES))
    if unknown:
        raise OptionError(
            f"--{unknown[0]}", f"unknown option; expected one of: {', '.join(OPTION_NAMES)}"
        )
    mode = given.get("mode", "spectral")
    if isinstance(mode, str) and mode.lower() in MODES:
        mode = mode.lower()
        given["mode"] = mode
        other = _RGB3_KEYS if mode == "spectral" else _SPECTRAL_KEYS
        wrong = sorted(k for k in given if k in other)
        if wrong:
            owner = "rgb3" if mode == "spectral" else "spectral"
            raise OptionError(f"--{wrong[0]}", f"applies to --mode {owner} only (this job is --mode {mode})")
    groups: dict[str, dict[str, Any]] = {"scene": {}, "target": {}, "rgb3": {}, "spectral": {}, "top": {}}
    for table, group in (
        (_SCENE_KEYS, "scene"),
        (_TARGET_KEYS, "target"),
        (_RGB3_KEYS, "rgb3"),
        (_SPECTRAL_KEYS, "spectral"),
        (_TOP_KEYS, "top"),
    ):
        for key, (attr, kind) in table.items():
            if key in given:
                groups[group][attr] = _convert(given[key], kind, f"--{key}")
    if "rays-per-pixel" in given:
        groups["rgb3" if mode == "rgb3" else "spectral"]["rays_per_pixel"] = given["rays-per-pixel"]
    spectral = groups["spectral"]
    continuous = spectral.pop("continuous", None)
    if continuous and spectral.get("bands") is not None:
        raise OptionError("--continuous", "give --bands N, --bands auto or --continuous, not two of them")
    if "tolerance" in spectral and spectral.get("bands") != "auto":
        raise OptionError("--tolerance", "applies to --bands auto only")
    return ConvertConfig(
        **groups["top"],
        scene=SceneSpec(**groups["scene"]),
        target=Target(**groups["target"]),
        rgb3=Rgb3Options(**groups["rgb3"]),
        spectral=SpectralOptions(**spectral),
    )


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a ``--config`` TOML file into an option mapping.

    Raises
    ------
    OptionError
        When the file is missing or not valid TOML.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise OptionError("--config", f"{p}: cannot read ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError("--config", f"{p}: not valid TOML ({exc})") from None
    table = data.get("specsource", data)
    if not isinstance(table, dict):
        raise OptionError("--config", f"{p}: expected a table of options")
    return dict(table)
