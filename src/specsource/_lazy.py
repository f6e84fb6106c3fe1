"""Lazy package exports: a package names what it exports, its modules load on first use."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, table: Mapping[str, str], names: Sequence[str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of a package with lazy exports.

    Parameters
    ----------
    package
        The package's ``__name__``.
    table
        Exported name → the module that defines it (imported on first access; the value is
        then cached in the package's namespace).
    names
        The package's ``__all__``.

    Returns
    -------
    getattr, dir
        Assign them: ``__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)``.
    """

    def __getattr__(name: str) -> Any:
        if name in table:
            value = getattr(importlib.import_module(table[name]), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__
