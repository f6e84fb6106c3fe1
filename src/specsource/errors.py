"""Exceptions and warnings of specsource.

Every error carries a one-line message that names the file or option, what was
found and what was expected.  The CLI prints ``str(error)`` and exits with 1
(:class:`SpecsourceError`) or 2 (:class:`OptionError`, a usage error).
"""

from __future__ import annotations

__all__ = [
    "EmptyOutputError",
    "ImageError",
    "OptionError",
    "RayFileError",
    "SpecsourceError",
    "SpecsourceWarning",
]


class SpecsourceError(ValueError):
    """Base class of every error specsource raises on bad input."""


class OptionError(SpecsourceError):
    """An option (CLI flag, TOML key or keyword argument) has a bad value.

    Parameters
    ----------
    option
        The option's name as the user spells it, e.g. ``"--scene-width"``.
    message
        What was found and what was expected.
    """

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        super().__init__(f"{option}: {message}")


class ImageError(SpecsourceError):
    """An image file cannot be read, or breaks a limit.

    Parameters
    ----------
    path
        The file.
    message
        What went wrong.
    """

    def __init__(self, path: object, message: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class RayFileError(SpecsourceError):
    """A ray file cannot be read or written."""

    def __init__(self, path: object, message: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class EmptyOutputError(SpecsourceError):
    """A conversion would write a ray file holding no ray (``--allow-empty`` writes it).

    Parameters
    ----------
    cause
        ``"black"`` (no lit pixel), ``"budget"`` (the budget or the rgb3 flux options give
        no ray) or ``"out-of-reach"`` (no power through the target, or fluxes float32
        cannot hold).
    message
        The one-line message naming the cause.
    """

    def __init__(self, cause: str, message: str) -> None:
        self.cause = cause
        super().__init__(message)


class SpecsourceWarning(UserWarning):
    """Base class of specsource's warnings (rescaled bit depth, assumed colour space...)."""
