"""What an image, a ray file or chosen pixels hold, as JSON-friendly mappings.

The facts the ``info``, ``inspect`` and ``spectra`` commands print, computed here so that
Python callers get the same values (the commands only parse their arguments and print):

- :func:`~specsource.report.image.image_info` — an image file and the linear RGB it becomes
  (``specsource info``);
- :func:`~specsource.report.rays.ray_file_info` — a ray file (``specsource inspect``);
- :func:`~specsource.report.spectra.pixel_spectra` and
  :func:`~specsource.report.spectra.write_spectra` — the spectra chosen pixels become, and
  the plot or the spectral OpenEXR of an image (``specsource spectra``).

Images go through a :class:`specsource.job.Job`: the decoded and linearised image is the
one ``convert``'s spectral mode would use.  Names load on first use.
"""

from __future__ import annotations

from specsource._lazy import lazy_exports

__all__ = [
    "INFO_KEYS",
    "UNITS",
    "image_info",
    "parse_pixel",
    "pixel_spectra",
    "ray_file_info",
    "upsampling_report",
    "wavelength_grid",
    "write_spectra",
]

_LAZY = {
    "INFO_KEYS": "specsource.report.image",
    "image_info": "specsource.report.image",
    "upsampling_report": "specsource.report.image",
    "ray_file_info": "specsource.report.rays",
    "UNITS": "specsource.report.spectra",
    "parse_pixel": "specsource.report.spectra",
    "pixel_spectra": "specsource.report.spectra",
    "wavelength_grid": "specsource.report.spectra",
    "write_spectra": "specsource.report.spectra",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
