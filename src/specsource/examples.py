"""The bundled example: the manual's 150 × 100 picture and its Source Wizard settings.

``specsource demo`` and the bench's ``manual`` baseline both run it, so it lives here,
in the library, rather than in either of them.
"""

from __future__ import annotations

from pathlib import Path

from specsource.errors import SpecsourceError

__all__ = ["EXAMPLE_IMAGE", "MANUAL_SETTINGS", "examples_dir"]

#: The example picture's file name in :func:`examples_dir`.
EXAMPLE_IMAGE = "colorchecker.png"

#: The manual's Source Wizard values for it (TOML, ``specsource convert --config``).
MANUAL_SETTINGS = "manual_example.toml"


def examples_dir() -> Path:
    """The bundled examples folder.

    Returns
    -------
    Path
        ``specsource/data/examples`` inside an installed package, or ``data/examples`` of a
        source checkout; it holds :data:`EXAMPLE_IMAGE` and :data:`MANUAL_SETTINGS`.

    Raises
    ------
    SpecsourceError
        Neither place holds the example picture.
    """
    here = Path(__file__).resolve()
    for candidate in (here.parent / "data" / "examples", here.parents[2] / "data" / "examples"):
        if (candidate / EXAMPLE_IMAGE).is_file():
            return candidate
    raise SpecsourceError(
        "the bundled example data/examples/colorchecker.png is missing from this installation"
    )
