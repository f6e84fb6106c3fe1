"""Named OpenColorIO colour spaces, through OpenImageIO's built-in OCIO.

``--colourspace`` accepts any colour space (or alias, role or colour interop ID)
of the OCIO configuration: ``$OCIO`` when it is set, otherwise the configuration
built into OpenImageIO (``ocio://default``: the ACES 2.0 CG config, 27 spaces).
OpenImageIO silently falls back to a 12-space minimal configuration when a
config cannot be loaded (``research/io_and_optics.md`` §2.3), so the loaded
configuration's name, error and size are checked here before it is used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from specsource.errors import OptionError

__all__ = ["OCIOSpace", "ocio_config", "ocio_convert", "ocio_lookup"]

#: The configuration used when ``$OCIO`` is not set.
DEFAULT_CONFIG = "ocio://default"

#: Our working spaces by their OCIO colour interop IDs.
WORKING_INTEROP = {
    "sRGB": "lin_rec709_scene",
    "Rec.2020": "lin_rec2020_scene",
    "ACEScg": "lin_ap1_scene",
    "Display P3": "lin_p3d65_scene",
    "ACES2065-1": "lin_ap0_scene",
}


@dataclass(frozen=True)
class OCIOSpace:
    """A colour space of the OCIO configuration.

    Parameters
    ----------
    name
        Its name in the configuration.
    config
        Which configuration (``ocio://default`` or the ``$OCIO`` path).
    interop_id
        Its colour interop ID, ``""`` when it has none.
    chromaticities
        Primaries and white (8 numbers: rx ry gx gy bx by wx wy) when OCIO knows them.
    linear
        Whether OCIO says it is scene-linear.
    """

    name: str
    config: str
    interop_id: str = ""
    chromaticities: tuple[float, ...] | None = None
    linear: bool = False


@dataclass(frozen=True)
class _Config:
    source: str
    config: Any
    names: tuple[str, ...]


@cache
def _load(source: str) -> _Config:
    import OpenImageIO as oiio

    try:
        config = oiio.ColorConfig(source)
    except Exception as exc:  # pragma: no cover - the bindings do not raise today
        raise OptionError("--colourspace", f"cannot load OCIO config {source!r}: {exc}") from None
    error = ""
    try:
        error = config.geterror()
    except Exception:  # pragma: no cover - defensive
        error = ""
    try:
        loaded = str(config.configname())
    except Exception:  # pragma: no cover - defensive
        loaded = ""
    names = tuple(config.getColorSpaceNames())
    if error or loaded == "built-in" or len(names) <= 12:
        why = " ".join(str(error).split()) or (
            f"OpenImageIO fell back to its {len(names)}-space built-in minimal config"
        )
        raise OptionError(
            "--colourspace",
            f"OCIO config {source!r} did not load ({why}); named OCIO colour "
            "spaces are unavailable",
        )
    return _Config(source, config, names)


def ocio_config() -> tuple[str, Any, tuple[str, ...]]:
    """The configuration in use: (source, OpenImageIO ColorConfig, colour space names).

    Raises
    ------
    OptionError
        The configuration did not really load (``$OCIO`` wrong, or OpenImageIO fell
        back to its minimal built-in config).
    """
    source = os.environ.get("OCIO", "").strip() or DEFAULT_CONFIG
    cfg = _load(source)
    return cfg.source, cfg.config, cfg.names


def ocio_lookup(name: str) -> OCIOSpace | None:
    """The OCIO colour space called ``name`` (a name, alias, role or interop ID), or ``None``."""
    source, config, names = ocio_config()
    try:
        resolved = str(config.resolve(str(name)))
    except Exception:  # pragma: no cover - defensive
        return None
    if config.getColorSpaceIndex(resolved) < 0:
        lowered = {n.casefold(): n for n in names}
        resolved = lowered.get(str(name).casefold(), "")
        if not resolved:
            return None
    chroma = None
    try:
        c = config.get_chromaticities(resolved)
        if c is not None and len(c) == 8:
            chroma = tuple(float(v) for v in c)
    except Exception:  # pragma: no cover - defensive
        chroma = None
    try:
        interop = str(config.get_color_interop_id(resolved) or "")
    except Exception:  # pragma: no cover - defensive
        interop = ""
    try:
        linear = bool(config.isColorSpaceLinear(resolved))
    except Exception:  # pragma: no cover - defensive
        linear = False
    return OCIOSpace(resolved, source, interop, chroma, linear)


def ocio_names() -> tuple[str, ...]:
    """Names of the configuration's colour spaces."""
    return ocio_config()[2]


def ocio_convert(rgb: np.ndarray, source: OCIOSpace, working: str) -> np.ndarray:
    """Convert ``(H, W, 3)`` float RGB from an OCIO space to a linear working space.

    Parameters
    ----------
    rgb : ndarray
        Pixel values in ``source`` (as stored, not linearised).
    source
        The OCIO colour space.
    working
        Canonical working-space name (``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"``...).

    Returns
    -------
    ndarray
        ``(H, W, 3)`` float32 linear working-space RGB.
    """
    import OpenImageIO as oiio

    src_name, config, _ = ocio_config()
    target = str(config.resolve(WORKING_INTEROP[working]))
    if config.getColorSpaceIndex(target) < 0:
        raise OptionError(
            "--working-space",
            f"the OCIO config {src_name!r} has no colour space for {WORKING_INTEROP[working]!r}",
        )
    pixels = np.ascontiguousarray(rgb, dtype=np.float32)
    buf = oiio.ImageBuf(pixels)
    out = oiio.ImageBufAlgo.colorconvert(
        buf, source.name, target, unpremult=False, colorconfig=src_name
    )
    if out.has_error:
        message = " ".join(str(out.geterror()).split())
        raise OptionError(
            "--colourspace", f"OCIO conversion from {source.name!r} to {target!r} failed: {message}"
        )
    result = out.get_pixels(oiio.FLOAT)
    return np.ascontiguousarray(np.asarray(result, dtype=np.float32).reshape(pixels.shape))
