"""Colour management: detect an image's colour space and linearise it into a working space.

One concern per module:

- :mod:`~specsource.colourspace.detect` — which space, by which rule (``DESIGN.md`` §6);
- :mod:`~specsource.colourspace.icc` — our ICC matrix/TRC reader and writer (v2, v4);
- :mod:`~specsource.colourspace.lcms` — LittleCMS (Pillow) for lookup-table profiles;
- :mod:`~specsource.colourspace.cicp` — ITU-T H.273 code points (video tags, PNG cICP);
- :mod:`~specsource.colourspace.spaces` — named spaces, working spaces (the one alias
  table; those with a spectral model), conversions;
- :mod:`~specsource.colourspace.colorimetry` — CIE L*a*b* and CIEDE2000;
- :mod:`~specsource.colourspace.transfer` — transfer functions (colour-science);
- :mod:`~specsource.colourspace.ocio` — named OCIO spaces via OpenImageIO;
- :mod:`~specsource.colourspace.linearisation` — :func:`linearise` and :class:`LinearImage`.

The PNG colour chunks (``cICP``, ``iCCP``, ``sRGB``, ``cHRM``, ``gAMA``) are read by the
decode stage (:mod:`specsource.imaging.png`) into :attr:`Image.metadata
<specsource.imaging.image.Image.metadata>`; colour management reads them from there.

Names load on first use, so ``import specsource.colourspace`` stays light.
"""

from __future__ import annotations

from specsource._lazy import lazy_exports

__all__ = [
    "WORKING_SPACES",
    "ColourSpace",
    "Detection",
    "LinearImage",
    "detect_colourspace",
    "linearise",
    "lookup_space",
    "space_names",
    "working_space",
]

_LAZY = {
    "WORKING_SPACES": "specsource.colourspace.spaces",
    "ColourSpace": "specsource.colourspace.spaces",
    "Detection": "specsource.colourspace.detect",
    "LinearImage": "specsource.colourspace.linearisation",
    "detect_colourspace": "specsource.colourspace.detect",
    "linearise": "specsource.colourspace.linearisation",
    "lookup_space": "specsource.colourspace.spaces",
    "space_names": "specsource.colourspace.spaces",
    "working_space": "specsource.colourspace.spaces",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
