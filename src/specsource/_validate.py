"""Option value checks shared by every stage's options (one message per kind of mistake)."""

from __future__ import annotations

import math
import re
from typing import Any

from specsource.errors import OptionError

__all__ = ["MAX_MAGNITUDE", "choice", "integer", "number", "pair", "shown", "triple"]

#: Largest magnitude :func:`number` accepts unless an option sets its own ``maximum``:
#: beyond it products and squares of lengths, luminances and weights stop being
#: meaningful (1e15 mm is a billion kilometres).
MAX_MAGNITUDE = 1e15

_WHOLE = re.compile(r"[+-]?[0-9]+")


def shown(value: Any, width: int = 40) -> str:
    """``repr(value)`` for a message, shortened to ``width`` characters."""
    text = repr(value)
    if len(text) <= width:
        return text
    digits = f" ({len(text)} characters)"
    return text[: max(8, width - len(digits) - 3)] + "..." + digits


def number(
    value: Any,
    option: str,
    *,
    positive: bool = False,
    integer: bool = False,
    maximum: float = MAX_MAGNITUDE,
) -> float:
    """``value`` as a finite float of magnitude at most ``maximum``, or an :class:`OptionError`.

    Parameters
    ----------
    value
        What the user gave (number or text).
    option
        The option's spelling, e.g. ``"--rays"``.
    positive
        Require ``> 0``.
    integer
        Require a whole number (whole numbers beyond 2**53 are not exact as floats: use
        :func:`integer` for counts and seeds).
    maximum
        Largest magnitude accepted (:data:`MAX_MAGNITUDE` by default).
    """
    what = "a positive number" if positive else "a number"
    if isinstance(value, bool):
        raise OptionError(option, f"expected {what}, got {shown(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise OptionError(option, f"expected at most {maximum:g}, got {shown(value)}") from None
    except (TypeError, ValueError):
        raise OptionError(option, f"expected {what}, got {shown(value)}") from None
    if not math.isfinite(v):
        raise OptionError(option, f"expected a finite number, got {shown(value)}")
    if integer and v != int(v):
        raise OptionError(option, f"expected a whole number, got {shown(value)}")
    if positive and v <= 0:
        raise OptionError(option, f"expected a positive number, got {shown(value)}")
    if abs(v) > maximum:
        bound = f"at most {maximum:g}" if positive else f"from {-maximum:g} to {maximum:g}"
        raise OptionError(option, f"expected {bound}, got {shown(value)}")
    return v


def integer(value: Any, option: str, *, minimum: int = 0, maximum: int, what: str = "") -> int:
    """``value`` as an exact int from ``minimum`` to ``maximum``, or an :class:`OptionError`.

    Unlike :func:`number`, a whole number is kept exact however large (a 128-bit seed
    stays the same seed); ``"12"``, ``12.0`` and ``1e3`` are accepted.

    Parameters
    ----------
    value
        What the user gave (int, whole float or text).
    option
        The option's spelling, e.g. ``"--seed"``.
    minimum, maximum
        The range, inclusive.
    what
        The unit named in messages (``"rays"``), or ``""``.
    """
    unit = f" {what}" if what else ""
    low = {0: "a non-negative whole number", 1: "a positive number"}.get(
        minimum, f"a whole number of at least {minimum}"
    )
    if isinstance(value, bool):
        raise OptionError(option, f"expected {low}, got {shown(value)}")
    if isinstance(value, int):
        n = value
    else:
        text = value.strip().replace("_", "") if isinstance(value, str) else ""
        if _WHOLE.fullmatch(text):
            n = int(text)
        else:
            n = int(number(value, option, positive=minimum > 0, integer=True, maximum=math.inf))
    if n < minimum:
        raise OptionError(option, f"expected {low}, got {shown(value)}")
    if n > maximum:
        digits = len(str(n))
        n_text = str(n) if digits <= 20 else f"a {digits}-digit number"
        raise OptionError(option, f"expected at most {maximum}{unit}, got {n_text}")
    return n


def triple(value: Any, option: str) -> tuple[float, float, float]:
    """Three numbers from ``"X,Y,Z"`` text or a sequence."""
    if isinstance(value, str):
        parts = [p for p in value.replace(" ", ",").split(",") if p]
    elif isinstance(value, list | tuple):
        parts = list(value)
    else:
        raise OptionError(option, f"expected three numbers X,Y,Z, got {shown(value)}")
    if len(parts) != 3:
        raise OptionError(option, f"expected three comma-separated numbers, got {shown(value)}")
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
        raise OptionError(
            option, f"expected two comma-separated numbers MIN,MAX, got {shown(value)}"
        )
    lo, hi = (number(p, option) for p in parts)
    return (lo, hi)


def choice(value: Any, option: str, choices: tuple[str, ...]) -> str:
    """``value`` lower-cased if it is one of ``choices``."""
    if not isinstance(value, str) or value.lower() not in choices:
        raise OptionError(option, f"expected one of {', '.join(choices)}, got {shown(value)}")
    return value.lower()
