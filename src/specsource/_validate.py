"""Option value checks shared by every stage's options (one message per kind of mistake)."""

from __future__ import annotations

import math
from typing import Any

from specsource.errors import OptionError

__all__ = ["choice", "number", "pair", "triple"]


def number(value: Any, option: str, *, positive: bool = False, integer: bool = False) -> float:
    """``value`` as a finite float, or an :class:`OptionError` naming ``option``.

    Parameters
    ----------
    value
        What the user gave (number or text).
    option
        The option's spelling, e.g. ``"--rays"``.
    positive
        Require ``> 0``.
    integer
        Require a whole number.
    """
    what = "a positive number" if positive else "a number"
    if isinstance(value, bool):
        raise OptionError(option, f"expected {what}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise OptionError(option, f"expected {what}, got {value!r}") from None
    if not math.isfinite(v):
        raise OptionError(option, f"expected a finite number, got {value!r}")
    if integer and v != int(v):
        raise OptionError(option, f"expected a whole number, got {value!r}")
    if positive and v <= 0:
        raise OptionError(option, f"expected a positive number, got {value!r}")
    return v


def triple(value: Any, option: str) -> tuple[float, float, float]:
    """Three numbers from ``"X,Y,Z"`` text or a sequence."""
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", ",").split(",") if p]
    elif isinstance(value, list | tuple):
        parts = list(value)
    else:
        raise OptionError(option, f"expected three numbers X,Y,Z, got {value!r}")
    if len(parts) != 3:
        raise OptionError(option, f"expected three comma-separated numbers, got {value!r}")
    x, y, z = (number(p, option) for p in parts)
    return (x, y, z)


def pair(value: Any, option: str) -> tuple[float, float]:
    """Two numbers from ``"MIN,MAX"`` text or a sequence."""
    parts = (
        [p for p in value.replace(" ", ",").split(",") if p]
        if isinstance(value, str)
        else list(value)
    )
    if len(parts) != 2:
        raise OptionError(option, f"expected two comma-separated numbers MIN,MAX, got {value!r}")
    lo, hi = (number(p, option) for p in parts)
    return (lo, hi)


def choice(value: Any, option: str, choices: tuple[str, ...]) -> str:
    """``value`` lower-cased if it is one of ``choices``."""
    if not isinstance(value, str) or value.lower() not in choices:
        raise OptionError(option, f"expected one of {', '.join(choices)}, got {value!r}")
    return value.lower()
