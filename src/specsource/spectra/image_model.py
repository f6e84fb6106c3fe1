"""The upsampling stage of a job: an image's linear RGB → one spectral model of its pixels."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError
from specsource.spectra.options import UpsamplingOptions

__all__ = ["ImageModel", "upsample_image"]


@dataclass(frozen=True, eq=False)
class ImageModel:
    """The spectra of an image's pixels, as the sampler reads them.

    Attributes
    ----------
    model
        The per-pixel spectral model (``evaluate(wavelengths_nm, index=...)``),
        pixels in row-major order.
    rgb : (H·W, 3) ndarray of float32
        The linear RGB that was upsampled (read-only; the jakob2019 model shares it) (zero where the mask is off; clipped to 1 for
        the reflectance interpretation).
    mask : (H, W) ndarray of bool
        Pixels that emit.
    colourspace
        The working space's canonical name.
    interpretation
        ``"emission"`` or ``"reflectance"``.
    clipped_reflectance
        Reflectance interpretation: pixels with a component above 1 (clipped).
    measured
        For measured spectra (:func:`specsource.spectra.measured.measured_image`): the
        sidecar's record of the file's spectra (grid, units, policies); None when upsampled.
        ``rgb`` is then empty: the spectra are the file's.
    notes
        What the stage decided or had to assume, one line each.
    """

    model: Any
    rgb: np.ndarray
    mask: np.ndarray
    colourspace: str
    interpretation: str
    clipped_reflectance: int = 0
    measured: dict[str, Any] | None = None
    notes: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` pixels."""
        h, w = self.mask.shape
        return int(h), int(w)

    @property
    def report(self) -> dict[str, Any]:
        """The upsampling report (gamut, unreachable colours) as a JSON-friendly mapping."""
        report = getattr(self.model, "report", None)
        return report.as_dict() if report is not None and hasattr(report, "as_dict") else {}


def upsample_image(
    rgb: npt.ArrayLike,
    mask: npt.ArrayLike,
    *,
    working_space: str,
    white_luminance_cd_m2: float,
    options: UpsamplingOptions,
) -> ImageModel:
    """Upsample an image's linear working-space RGB to spectra.

    Parameters
    ----------
    rgb : (H, W, 3) array_like
        Linear working-space RGB (alpha applied), RGB 1.0 = ``white_luminance_cd_m2``.
    mask : (H, W) array_like of bool
        Pixels that emit.
    working_space
        The colour space of ``rgb``.
    white_luminance_cd_m2
        Luminance of RGB (1, 1, 1), cd/m².
    options
        Method, refinement, interpretation and illuminant.

    Returns
    -------
    ImageModel

    Raises
    ------
    OptionError
        ``--working-space`` without a spectral model, or a method/interpretation mismatch.
    """
    from specsource.colourspace.spaces import resolve_colourspace
    from specsource.spectra.upsampling import upsample_coefficients

    mask = np.asarray(mask, bool)
    src = np.asarray(rgb).reshape(-1, 3)
    if (
        src.dtype == np.float32
        and src.flags.c_contiguous
        and options.interpretation != "reflectance"
        and mask.all()
    ):
        flat = src.view()  # nothing to zero or clip: the caller's array, shared read-only
    else:
        flat = np.array(src, np.float32)  # float32: 12 B a pixel
        flat[~mask.reshape(-1)] = 0.0
    clipped = 0
    kwargs: dict[str, Any] = {}
    if options.refine:
        kwargs["refine"] = options.refine
    if options.interpretation == "reflectance":
        over = flat > 1.0
        clipped = int(np.count_nonzero(over.any(axis=1)))
        np.minimum(flat, 1.0, out=flat)
        kwargs["illuminant"] = options.illuminant or "D65"
    try:
        space = resolve_colourspace(working_space)
    except (ValueError, KeyError, OptionError):
        raise OptionError(
            "--working-space",
            f"{working_space!r} has no spectral model; use sRGB, Rec.2020, ACEScg or Display P3",
        ) from None
    flat.flags.writeable = False  # shared with the model, which looks its integrals up in it
    model = upsample_coefficients(
        flat,
        options.method,
        colourspace=space,
        mode=options.interpretation,
        white_luminance_cd_m2=white_luminance_cd_m2,
        **kwargs,
    )
    return ImageModel(
        model=model,
        rgb=flat,
        mask=mask,
        colourspace=space,
        interpretation=options.interpretation,
        clipped_reflectance=clipped,
    )
