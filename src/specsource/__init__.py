"""specsource: images to ray source files (TracePro, Zemax OpticStudio, native .npy).

The top level is light: heavy modules load on first use of a name.
"""

from __future__ import annotations

from specsource._lazy import lazy_exports
from specsource._version import __version__

__all__ = [
    "UPSAMPLE_METHODS",
    "ConvertConfig",
    "Image",
    "Job",
    "RayBatch",
    "Scene",
    "Target",
    "__version__",
    "convert",
    "image_info",
    "linearise",
    "pixel_spectra",
    "plan",
    "ray_file_info",
    "read_image",
    "read_rays",
    "upsample",
    "upsample_coefficients",
    "write_spectra",
]

_LAZY = {
    "ConvertConfig": "specsource.config",
    "Image": "specsource.imaging.image",
    "Job": "specsource.job",
    "RayBatch": "specsource.rays",
    "Scene": "specsource.geometry",
    "Target": "specsource.geometry",
    "UPSAMPLE_METHODS": "specsource.spectra",
    "convert": "specsource.source",
    "image_info": "specsource.report.image",
    "linearise": "specsource.colourspace",
    "pixel_spectra": "specsource.report.spectra",
    "plan": "specsource.job",
    "ray_file_info": "specsource.report.rays",
    "read_image": "specsource.imaging.decode",
    "read_rays": "specsource.formats",
    "upsample": "specsource.spectra",
    "upsample_coefficients": "specsource.spectra",
    "write_spectra": "specsource.report.spectra",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
