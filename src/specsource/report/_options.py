"""Options given by name to the report functions (a subset of :func:`specsource.plan`'s)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from specsource.errors import OptionError

__all__ = ["given_options", "group_options"]


def given_options(
    options: Mapping[str, Any], allowed: tuple[str, ...], function: str
) -> dict[str, Any]:
    """The options that were given, keyed by option name (``white-luminance``).

    Parameters
    ----------
    options
        Keyword arguments: ``white_luminance=250`` or ``{"white-luminance": 250}``; ``None``
        means "not given".
    allowed
        The option names ``function`` takes.
    function
        Its name, for the message.

    Raises
    ------
    OptionError
        For a name not in ``allowed`` (the message lists those that are).
    """
    out: dict[str, Any] = {}
    for key, value in options.items():
        name = str(key).removeprefix("--").replace("_", "-")
        if name not in allowed:
            raise OptionError(
                f"--{name}", f"not an option of {function}; expected one of: {', '.join(allowed)}"
            )
        if value is not None:
            out[name] = value
    return out


def group_options(group: str, *, exclude: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The option names of one :class:`~specsource.config.ConvertConfig` group, in table order.

    Parameters
    ----------
    group
        ``"colour"``, ``"upsampling"``... (:data:`specsource.options.OPTIONS`).
    exclude
        Names to leave out.
    """
    from specsource.options import OPTIONS

    return tuple(o.name for o in OPTIONS if o.group == group and o.name not in exclude)
