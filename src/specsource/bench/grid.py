"""The settings the bench measures: method × mode × sampler × rays per pixel.

A :class:`Setting` is one way to convert the scene.  The grid is the product of

* **method** — every upsampling method of :data:`specsource.spectra.UPSAMPLE_METHODS`, each
  in the interpretation it supports: emission (the default) where it can, else reflectance
  under D65 (``otsu2018`` is reflectance-only);
* **mode** — ``rgb3`` (the manual's three lines: no method and no sampler of its own, its
  rays are independent), ``bands3``, ``bands8``, ``bands16``, ``bands31``, ``bands81``
  (``--bands N``) and ``continuous``;
* **sampler** — ``random`` or ``stratified`` (spectral modes);
* **rays per pixel** — 1, 10, 100 (``--rays-per-pixel``: in rgb3 the manual's *maximum* per
  pixel and channel, in spectral mode the mean over lit pixels).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from specsource.errors import OptionError

__all__ = [
    "BASELINE",
    "FULL_MODES",
    "FULL_RAYS_PER_PIXEL",
    "FULL_SAMPLERS",
    "QUICK",
    "Setting",
    "full_grid",
    "make_grid",
    "method_names",
    "parse_list",
    "parse_mode",
    "quick_grid",
    "select_grid",
]

FULL_MODES = ("rgb3", "bands3", "bands8", "bands16", "bands31", "bands81", "continuous")
FULL_SAMPLERS = ("random", "stratified")
FULL_RAYS_PER_PIXEL = (1, 10, 100)

#: The quick sub-grid (``--quick``): a 24 × 20 pixel scene (patches of 4 pixels).
QUICK: dict[str, Any] = {
    "methods": ("jakob2019",),
    "modes": ("rgb3", "bands8", "continuous"),
    "samplers": FULL_SAMPLERS,
    "rays_per_pixel": (1, 10),
    "patch_px": 4,
    "extra_methods": ("mallett2019", "otsu2018", "smits1999"),  # continuous, stratified, 10
}


def method_names() -> tuple[str, ...]:
    """The upsampling methods, registry order."""
    from specsource.spectra import UPSAMPLE_METHODS

    return tuple(UPSAMPLE_METHODS)


def _interpretation(method: str) -> str:
    from specsource.spectra import UPSAMPLE_METHODS

    modes = UPSAMPLE_METHODS[method].modes
    return "emission" if "emission" in modes else "reflectance"


@dataclass(frozen=True)
class Setting:
    """One conversion setting of the grid.

    Attributes
    ----------
    mode
        ``"rgb3"`` or ``"spectral"``.
    rays_per_pixel
        ``--rays-per-pixel``.
    method
        Upsampling method (None in rgb3).
    bands
        ``--bands N``, or None (continuous, or rgb3).
    sampler
        ``"stratified"`` or ``"random"`` (rgb3: ``"random"``, the manual's sampling).
    interpretation
        ``"emission"`` or ``"reflectance"`` (under D65); None in rgb3.
    """

    mode: str
    rays_per_pixel: int
    method: str | None = None
    bands: int | None = None
    sampler: str = "random"
    interpretation: str | None = None

    def __post_init__(self) -> None:
        if self.mode == "rgb3":
            if self.method is not None or self.bands is not None or self.sampler != "random":
                raise OptionError("--mode", "rgb3 has no method, bands or sampler of its own")
        elif self.mode == "spectral":
            if self.method is None:
                raise OptionError("--method", "a spectral setting needs an upsampling method")
            if self.interpretation is None:
                object.__setattr__(self, "interpretation", _interpretation(self.method))
        else:
            raise OptionError("--mode", f"expected rgb3 or spectral, got {self.mode!r}")

    @property
    def continuous(self) -> bool:
        """A continuous spectrum (spectral mode without bands)."""
        return self.mode == "spectral" and self.bands is None

    @property
    def mode_label(self) -> str:
        """``rgb3``, ``bands8`` or ``continuous``."""
        if self.mode == "rgb3":
            return "rgb3"
        return "continuous" if self.bands is None else f"bands{self.bands}"

    @property
    def key(self) -> str:
        """A file-name-safe identifier, e.g. ``jakob2019-bands8-stratified-10``."""
        if self.mode == "rgb3":
            return f"rgb3-{self.rays_per_pixel}"
        return f"{self.method}-{self.mode_label}-{self.sampler}-{self.rays_per_pixel}"

    @property
    def label(self) -> str:
        """A short human label, e.g. ``jakob2019 bands8 stratified 10``."""
        return self.key.replace("-", " ")

    def convert_options(self) -> dict[str, Any]:
        """The :func:`specsource.convert` options of this setting (geometry excluded)."""
        opts: dict[str, Any] = {"mode": self.mode, "rays_per_pixel": self.rays_per_pixel}
        if self.mode == "spectral":
            opts.update(method=self.method, sampler=self.sampler)
            if self.interpretation != "emission":
                opts["interpretation"] = self.interpretation
            if self.bands is None:
                opts["continuous"] = True
            else:
                opts["bands"] = self.bands
        return opts

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly fields."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Setting:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: data[k] for k in cls.__dataclass_fields__ if k in data})


#: The speed baseline measured in every run: the default conversion (DESIGN §5).
BASELINE = Setting(
    mode="spectral", rays_per_pixel=10, method="jakob2019", bands=None, sampler="stratified"
)


def parse_mode(text: str) -> tuple[str, int | None]:
    """``rgb3`` / ``continuous`` / ``bandsN`` (or ``N``) → ``(mode, bands)``."""
    t = str(text).strip().lower()
    if t == "rgb3":
        return "rgb3", None
    if t == "continuous":
        return "spectral", None
    digits = t.removeprefix("bands")
    if digits.isdigit() and int(digits) >= 1:
        return "spectral", int(digits)
    raise OptionError(
        "--modes", f"expected rgb3, continuous or bandsN (e.g. bands31), got {text!r}"
    )


def parse_list(value: str | Sequence[Any] | None, option: str) -> list[str]:
    """A comma-separated option (or a sequence) → its non-empty items."""
    if value is None:
        return []
    items = value.split(",") if isinstance(value, str) else [str(v) for v in value]
    out = [i.strip() for i in items if i.strip()]
    if not out:
        raise OptionError(option, f"expected a comma-separated list, got {value!r}")
    return out


def make_grid(
    methods: Iterable[str],
    modes: Iterable[str],
    samplers: Iterable[str],
    rays_per_pixel: Iterable[int | str],
) -> list[Setting]:
    """The product of the axes (rgb3 once per ray count), validated.

    Raises
    ------
    OptionError
        For an unknown method, mode, sampler or a bad ray count.
    """
    known = method_names()
    methods = [m.lower() for m in methods]
    for m in methods:
        if m not in known:
            raise OptionError(
                "--methods", f"unknown method {m!r}; expected some of {', '.join(known)}"
            )
    samplers = [s.lower() for s in samplers]
    for s in samplers:
        if s not in FULL_SAMPLERS:
            raise OptionError("--samplers", f"expected random and/or stratified, got {s!r}")
    rays = []
    for r in rays_per_pixel:
        try:
            v = int(str(r))
        except ValueError:
            raise OptionError("--rays-per-pixel", f"expected whole numbers, got {r!r}") from None
        if v < 1:
            raise OptionError("--rays-per-pixel", f"expected positive whole numbers, got {r!r}")
        rays.append(v)
    out: list[Setting] = []
    for mode_text in modes:
        mode, bands = parse_mode(mode_text)
        for r in rays:
            if mode == "rgb3":
                out.append(Setting(mode="rgb3", rays_per_pixel=r))
                continue
            for m in methods:
                for s in samplers:
                    out.append(
                        Setting(mode="spectral", rays_per_pixel=r, method=m, bands=bands, sampler=s)
                    )
    unique = list(dict.fromkeys(out))  # first of each, in order
    if not unique:
        raise OptionError(
            "--modes", "the grid is empty (spectral modes need at least one method and sampler)"
        )
    return unique


def full_grid() -> list[Setting]:
    """Every method × mode × sampler × rays per pixel (rgb3 once per ray count)."""
    return make_grid(method_names(), FULL_MODES, FULL_SAMPLERS, FULL_RAYS_PER_PIXEL)


def quick_grid() -> list[Setting]:
    """The ``--quick`` sub-grid: jakob2019 over rgb3 / 8 bands / continuous, both samplers,
    1 and 10 rays per pixel, plus the other methods once (continuous, stratified, 10)."""
    grid = make_grid(QUICK["methods"], QUICK["modes"], QUICK["samplers"], QUICK["rays_per_pixel"])
    for m in QUICK["extra_methods"]:
        grid.append(Setting(mode="spectral", rays_per_pixel=10, method=m, sampler="stratified"))
    return grid


def select_grid(
    *,
    quick: bool = False,
    methods: str | Sequence[str] | None = None,
    modes: str | Sequence[str] | None = None,
    samplers: str | Sequence[str] | None = None,
    rays_per_pixel: str | Sequence[int | str] | None = None,
) -> list[Setting]:
    """The grid of a command line: the full (or quick) grid, with any axis replaced.

    Each axis is a comma-separated string or a sequence; None keeps the full grid's
    (``quick``: the quick grid's) values.  With ``quick`` and no axis given, the quick
    grid with its extra methods (:func:`quick_grid`).
    """
    if quick and all(a is None for a in (methods, modes, samplers, rays_per_pixel)):
        return quick_grid()
    return make_grid(
        parse_list(methods, "--methods") or (QUICK["methods"] if quick else method_names()),
        parse_list(modes, "--modes") or (QUICK["modes"] if quick else FULL_MODES),
        parse_list(samplers, "--samplers") or FULL_SAMPLERS,
        parse_list(rays_per_pixel, "--rays-per-pixel")
        or (QUICK["rays_per_pixel"] if quick else FULL_RAYS_PER_PIXEL),
    )
