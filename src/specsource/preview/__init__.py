"""See what a source does: render ray files through an ideal lens or real optical systems.

=====================  ===================================================================
:func:`render`         ray file → irradiance image through a system (:mod:`.renderer`)
:class:`IdealLens`     paraxial ideal lens at the target plane, optionally chromatic
                       (:mod:`.ideal`, NumPy only)
:func:`make_system`    ``"ideal"``, ``"singlet"``, ``"prism"``, ``"triplet"`` or a ``.zmx``
                       file (:mod:`.systems`; real systems need optiland, the ``verify``
                       extra)
:func:`write_png`      8-bit sRGB picture (:mod:`.colour`)
:func:`write_spectral_exr`  per-band irradiance, Fichet 2021 layout (:mod:`.exr`)
:func:`get_glass`      glass dispersion (:mod:`.glass`)
=====================  ===================================================================

Names load on first use, so ``import specsource.preview`` stays light.
"""

from __future__ import annotations

from specsource._lazy import lazy_exports

__all__ = [
    "IdealLens",
    "ImageGrid",
    "MissingDependencyError",
    "OpticalSystem",
    "RenderGeometry",
    "RenderResult",
    "RenderStats",
    "TraceOutput",
    "get_glass",
    "make_system",
    "refractive_index",
    "render",
    "render_ideal",
    "source_grid",
    "write_png",
    "write_render_outputs",
    "write_spectral_exr",
]

_LAZY = {
    "IdealLens": "specsource.preview.ideal",
    "render_ideal": "specsource.preview.renderer",
    "ImageGrid": "specsource.preview.renderer",
    "RenderResult": "specsource.preview.renderer",
    "RenderStats": "specsource.preview.renderer",
    "render": "specsource.preview.renderer",
    "source_grid": "specsource.preview.renderer",
    "MissingDependencyError": "specsource.preview.systems",
    "make_system": "specsource.preview.systems",
    "OpticalSystem": "specsource.preview.base",
    "TraceOutput": "specsource.preview.base",
    "RenderGeometry": "specsource.preview.geometry",
    "get_glass": "specsource.preview.glass",
    "refractive_index": "specsource.preview.glass",
    "write_png": "specsource.preview.colour",
    "write_spectral_exr": "specsource.preview.exr",
    "write_render_outputs": "specsource.preview.output",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
