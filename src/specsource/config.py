"""Job configuration: frozen dataclasses, built from option names (CLI or TOML).

Every option has one spelling, used by the CLI (``--scene-width``), the TOML
file given to ``--config`` (``scene-width = 3000``) and :func:`build_config`; the
options are declared once, in :data:`specsource.options.OPTIONS` (re-exported here).
Precedence: built-in defaults < TOML file < explicit options.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from specsource._validate import choice, integer, number, triple
from specsource.colourspace.options import ColourOptions
from specsource.errors import OptionError
from specsource.geometry import Scene, Target
from specsource.imaging.options import ImageOptions
from specsource.options import MODES, OPTION_NAMES, OPTIONS, Option
from specsource.sampling.options import (
    BudgetOptions,
    Rgb3Options,
    SamplingOptions,
    WavelengthOptions,
)
from specsource.spectra.options import UpsamplingOptions

__all__ = [
    "MODES",
    "OPTIONS",
    "OPTION_NAMES",
    "BudgetOptions",
    "ColourOptions",
    "ConvertConfig",
    "ImageOptions",
    "Option",
    "Rgb3Options",
    "SamplingOptions",
    "SceneSpec",
    "UpsamplingOptions",
    "WavelengthOptions",
    "build_config",
    "load_toml",
]

UNITS = ("radiometric", "photometric")

#: Largest ``--seed``: the job seed is a 128-bit number (fresh seeds are 128 bits of OS entropy).
MAX_SEED = 2**128 - 1

#: Largest ``--chunk-rays``: 64 times the default; a chunk's arrays then take a few GB.
MAX_CHUNK_RAYS = 1 << 24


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
                number(value, name, positive=True)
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
    """Everything :func:`specsource.plan` needs besides the image: one group of options a stage.

    Parameters
    ----------
    mode
        ``"spectral"`` (default) or ``"rgb3"``.
    format
        Output format name, or None to infer it from the output suffix.
    scene, target
        Geometry (:mod:`specsource.geometry`).
    image
        The image stage: layer, crop, downsample.
    colour
        The linearisation stage (spectral mode).
    upsampling
        The upsampling stage (spectral mode).
    budget, wavelengths, sampling
        The spectral sampler: how many rays, which wavelengths, how they are placed.
    rgb3
        Options of the three-colour mode.
    seed
        Seed of the job's random streams, 0 to :data:`MAX_SEED`; None draws one (and
        records it).
    chunk_rays
        Rays generated per chunk, 1 to :data:`MAX_CHUNK_RAYS` (memory bound; output does
        not depend on it).
    units
        ``"radiometric"`` (W) or, in spectral mode, ``"photometric"`` (lm).
    description
        Free text written into file headers.
    allow_empty
        Write a ray file that holds no ray (``--allow-empty``); otherwise planning zero rays
        (or writing none) is an error naming the cause.
    """

    mode: str = "spectral"
    format: str | None = None
    scene: SceneSpec = field(default_factory=SceneSpec)
    target: Target = field(default_factory=Target)
    image: ImageOptions = field(default_factory=ImageOptions)
    colour: ColourOptions = field(default_factory=ColourOptions)
    upsampling: UpsamplingOptions = field(default_factory=UpsamplingOptions)
    budget: BudgetOptions = field(default_factory=BudgetOptions)
    wavelengths: WavelengthOptions = field(default_factory=WavelengthOptions)
    sampling: SamplingOptions = field(default_factory=SamplingOptions)
    rgb3: Rgb3Options = field(default_factory=Rgb3Options)
    seed: int | None = None
    chunk_rays: int = 1 << 18
    units: str = "radiometric"
    description: str = ""
    allow_empty: bool = False

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise OptionError("--mode", f"expected one of {', '.join(MODES)}, got {self.mode!r}")
        if self.seed is not None:
            object.__setattr__(self, "seed", integer(self.seed, "--seed", maximum=MAX_SEED))
        c = integer(self.chunk_rays, "--chunk-rays", minimum=1, maximum=MAX_CHUNK_RAYS, what="rays")
        object.__setattr__(self, "chunk_rays", c)
        object.__setattr__(self, "units", choice(self.units, "--units", UNITS))
        if not isinstance(self.allow_empty, bool):
            raise OptionError("--allow-empty", f"expected true or false, got {self.allow_empty!r}")
        if self.mode == "rgb3" and self.units != "radiometric":
            raise OptionError(
                "--units", "rgb3 mode writes radiometric units only (the manual's flux)"
            )

    @property
    def crop(self) -> tuple[int, int, int, int] | None:
        """``(x, y, w, h)`` of the image stage, or None."""
        return self.image.crop

    def to_dict(self) -> dict[str, Any]:
        """The options as a JSON/TOML-friendly mapping keyed by option name.

        Every option of the job's mode is listed (None where not given), in the order of
        :data:`OPTIONS`; ``continuous`` and ``chunk-rays`` are implied by other keys, and
        ``description`` and ``allow-empty`` change no ray: they are left out;
        ``spectral-units`` and ``ignore-spectra`` are listed only when given.
        """
        out: dict[str, Any] = {}
        for opt in OPTIONS:
            if opt.name in _NOT_RECORDED or self.mode not in opt.modes:
                continue
            if opt.group == "target":  # the shape's own size options only
                out.update(self.target.to_dict())
                continue
            if opt.name == "tolerance" and self.wavelengths.bands != "auto":
                out[opt.name] = None
                continue
            value = getattr(self if opt.group == "top" else getattr(self, opt.group), opt.attr)
            if opt.name in _RECORDED_WHEN_GIVEN and value in (None, False):
                continue
            out[opt.name] = list(value) if isinstance(value, tuple) else value
        return out


_NOT_RECORDED = frozenset({"continuous", "chunk-rays", "description", "allow-empty"})

#: Options recorded only when given: at their defaults they change nothing, and leaving them
#: out keeps the records (TM-25 headers, sidecars) of earlier jobs byte for byte.
_RECORDED_WHEN_GIVEN = frozenset({"spectral-units", "ignore-spectra"})

_GROUPS = {
    "scene": SceneSpec,
    "target": Target,
    "image": ImageOptions,
    "colour": ColourOptions,
    "upsampling": UpsamplingOptions,
    "budget": BudgetOptions,
    "wavelengths": WavelengthOptions,
    "sampling": SamplingOptions,
    "rgb3": Rgb3Options,
}


def _convert(value: Any, opt: Option) -> Any:
    kind, option = opt.kind, f"--{opt.name}"
    if kind == "number" and opt.pytype is float and opt.group == "target":
        return number(value, option)  # a finite float; the geometry checks the rest
    if kind == "triple":
        return triple(value, option)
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
    if not (isinstance(mode, str) and mode.lower() in MODES):
        raise OptionError("--mode", f"expected one of {', '.join(MODES)}, got {mode!r}")
    mode = given["mode"] = mode.lower()
    wrong = sorted(k for k in given if not any(mode in o.modes for o in OPTIONS if o.name == k))
    if wrong:
        owner = "rgb3" if mode == "spectral" else "spectral"
        raise OptionError(
            f"--{wrong[0]}", f"applies to --mode {owner} only (this job is --mode {mode})"
        )
    groups: dict[str, dict[str, Any]] = {name: {} for name in (*_GROUPS, "top")}
    for opt in OPTIONS:
        if opt.name in given and mode in opt.modes:
            groups[opt.group][opt.attr] = _convert(given[opt.name], opt)
    wavelengths = groups["wavelengths"]
    continuous = wavelengths.pop("continuous", None)
    if continuous and wavelengths.get("bands") is not None:
        raise OptionError(
            "--continuous", "give --bands N, --bands auto or --continuous, not two of them"
        )
    if "tolerance" in wavelengths and wavelengths.get("bands") != "auto":
        raise OptionError("--tolerance", "applies to --bands auto only")
    return ConvertConfig(
        **groups["top"],
        **{name: cls(**groups[name]) for name, cls in _GROUPS.items()},
    )


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a ``--config`` TOML file into an option mapping.

    Raises
    ------
    OptionError
        When the file is missing, unreadable, not UTF-8 text or not valid TOML.
    """
    p = Path(path)
    try:
        data_bytes = p.read_bytes()
    except OSError as exc:
        raise OptionError("--config", f"{p}: cannot read ({exc.strerror or exc})") from None
    try:
        text = data_bytes.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise OptionError(
            "--config",
            f"{p}: not a TOML text file (byte 0x{data_bytes[exc.start]:02x} at offset "
            f"{exc.start} is not UTF-8)",
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError("--config", f"{p}: not valid TOML ({exc})") from None
    table = data.get("specsource", data)
    if not isinstance(table, dict):
        raise OptionError("--config", f"{p}: expected a table of options")
    return dict(table)
