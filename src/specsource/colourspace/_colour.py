"""Quiet import of colour-science (its "Matplotlib not available" notice is not ours)."""

from __future__ import annotations

import warnings
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from types import ModuleType

__all__ = ["import_colour", "normalise_name"]


@cache
def import_colour() -> ModuleType:
    """The ``colour`` package, imported without its optional-plotting notice.

    The package's one way to import colour-science: its "Matplotlib not available"
    warning is not ours to show.

    Returns
    -------
    module
        ``colour``.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message=r'.*"Matplotlib" related API features are not available'
        )
        import colour
    return colour


def normalise_name(name: str) -> str:
    """A name as the alias tables hold it: lower case, letters and digits only.

    Parameters
    ----------
    name
        E.g. ``"Adobe RGB (1998)"``.

    Returns
    -------
    str
        E.g. ``"adobergb1998"``.
    """
    return "".join(ch for ch in name.casefold() if ch.isalnum())
