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
    "build_config",
    "load_toml",
]

#: Conversion modes.  ``spectral`` arrives with the spectral-mode issue.
MODES = ("rgb3",)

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
        ``"rgb3"``.
    format
        Output format name, or None to infer it from the output suffix.
    scene, target
        Geometry (:mod:`specsource.geometry`).
    rgb3
        Options of the three-colour mode.
    seed
        Seed of the job's random streams; None draws one (and records it).
    chunk_rays
        Rays generated per chunk (memory bound; output does not depend on it).
    units
        ``"radiometric"`` (W).
    description
        Free text written into file headers.
    """

    mode: str = "rgb3"
    format: str | None = None
    scene: SceneSpec = field(default_factory=SceneSpec)
    target: Target = field(default_factory=Target)
    rgb3: Rgb3Options = field(default_factory=Rgb3Options)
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
        if self.units != "radiometric":
            raise OptionError(
                "--units", f"expected radiometric in {self.mode} mode, got {self.units!r}"
            )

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
        out.update(
            {
                "rays-per-pixel": self.rgb3.rays_per_pixel,
                "wavelengths-nm": list(self.rgb3.wavelengths_nm),
                "weights": list(self.rgb3.weights),
                "luminance-scale": self.rgb3.luminance_scale,
                "luminance-gamma": self.rgb3.luminance_gamma,
                "luminance-offset": self.rgb3.luminance_offset,
                "seed": self.seed,
                "units": self.units,
            }
        )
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
    "rays-per-pixel": ("rays_per_pixel", "number"),
    "wavelengths-nm": ("wavelengths_nm", "triple"),
    "weights": ("weights", "triple"),
    "luminance-scale": ("luminance_scale", "number"),
    "luminance-gamma": ("luminance_gamma", "number"),
    "luminance-offset": ("luminance_offset", "number"),
}
_TOP_KEYS = {
    "mode": ("mode", "str"),
    "format": ("format", "str"),
    "seed": ("seed", "number"),
    "chunk-rays": ("chunk_rays", "number"),
    "units": ("units", "str"),
    "description": ("description", "str"),
}

#: Every option name :func:`build_config` and ``--config`` files accept.
OPTION_NAMES = tuple(sorted({*_SCENE_KEYS, *_TARGET_KEYS, *_RGB3_KEYS, *_TOP_KEYS}))


def _convert(value: Any, kind: str, option: str) -> Any:
    if kind == "triple":
        return _triple(value, option)
    if kind == "str":
        if not isinstance(value, str):
            raise OptionError(option, f"expected text, got {value!r}")
        return value
    return value  # numbers are validated by the dataclasses


def build_config(options: Mapping[str, Any]) -> ConvertConfig:
    """Build a :class:`ConvertConfig` from option names (``"scene-width"``...).

    ``None`` values mean "not given".  Unknown names are an error listing the
    valid ones.  A scene given only by its width (or height) gets the other
    side from the image aspect later (see :meth:`ConvertConfig.scene_for`); this
    function then leaves the missing side as None in the ``scene-*`` keys.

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
    groups: dict[str, dict[str, Any]] = {"scene": {}, "target": {}, "rgb3": {}, "top": {}}
    for table, group in (
        (_SCENE_KEYS, "scene"),
        (_TARGET_KEYS, "target"),
        (_RGB3_KEYS, "rgb3"),
        (_TOP_KEYS, "top"),
    ):
        for key, (attr, kind) in table.items():
            if key in given:
                groups[group][attr] = _convert(given[key], kind, f"--{key}")
    return ConvertConfig(
        **groups["top"],
        scene=SceneSpec(**groups["scene"]),
        target=Target(**groups["target"]),
        rgb3=Rgb3Options(**groups["rgb3"]),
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
