"""Decoded image → linear working-space RGB with every policy explicit: :func:`linearise`.

The input is a decoded :class:`~specsource.imaging.image.Image`: files are read, and
OpenEXR parts chosen, by the decode stage (:func:`~specsource.imaging.decode.read_image`);
nothing here reads a file.  Steps, in order (``DESIGN.md`` §6):

1. pick the layer (OpenEXR channel layers held by the image) and the colour and alpha
   channels;
2. detect the colour space (:func:`~specsource.colourspace.detect.detect_colourspace`);
3. NaN/Inf in float files: ``nan="error"`` (default) refuses the image, saying how
   many pixels and where the first is; ``nan="zero"`` sets them to 0 — counted either way;
4. alpha: premultiplied (associated: OpenEXR, TIFF unless it says otherwise) or
   straight (PNG, GIF, TGA...) per the file's metadata; a premultiplied
   non-linear image is un-premultiplied before decoding;
5. decode the transfer function and convert to the working space (3 x 3 matrix
   with Bradford adaptation; LittleCMS for lookup-table ICC profiles; OCIO for
   OCIO colour space names); grey images become neutral ``(Y, Y, Y)``;
6. absolute scale: PQ and HLG decode to cd/m² and are divided by the white
   luminance (default 203 cd/m², the BT.2408 HDR reference white), so RGB 1.0
   always means ``white_luminance_cd_m2``; ``exposure_ev`` multiplies by 2^EV;
7. the emitted colour is the premultiplied one (colour x alpha, in linear
   light); fully transparent pixels emit nothing;
8. gamut: components below zero after conversion (colours outside the working
   gamut) are counted; ``gamut="clip"`` (default) sets them to 0, ``"error"``
   refuses the image, ``"keep"`` leaves them.  Values above 1 are not out of
   gamut: they are brighter than the reference white (HDR).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from specsource.colourspace import spaces as sp
from specsource.colourspace.detect import Detection, detect_colourspace
from specsource.errors import ImageError, OptionError
from specsource.imaging.image import Image, coverage
from specsource.imaging.layers import select_layer, stored_channel_names

if TYPE_CHECKING:
    from specsource.colourspace.spaces import ColourSpace

__all__ = [
    "DEFAULT_HDR_WHITE_CD_M2",
    "DEFAULT_WHITE_CD_M2",
    "GAMUT_POLICIES",
    "NAN_POLICIES",
    "LinearImage",
    "linearise",
]

#: What RGB 1.0 means for relative (SDR, scene-linear) images, cd/m² (DESIGN §5).
DEFAULT_WHITE_CD_M2 = 100.0

#: Reference white of PQ and HLG content, cd/m² (ITU-R BT.2408).
DEFAULT_HDR_WHITE_CD_M2 = 203.0

NAN_POLICIES = ("error", "zero")
GAMUT_POLICIES = ("clip", "error", "keep")

#: Relative size below which a negative component is rounding noise, not out of gamut.
_NEGATIVE_TOLERANCE = 1e-6

_F32_MAX = float(np.finfo(np.float32).max)


@dataclass(frozen=True, eq=False)
class LinearImage:
    """Linear working-space RGB of one image frame, and how it was obtained.

    Parameters
    ----------
    rgb : (H, W, 3) ndarray of float32
        Emitted linear RGB in the working space, alpha already applied
        (premultiplied): RGB 1.0 is the reference white of luminance
        ``white_luminance_cd_m2``.  Do not multiply by ``alpha`` again.
    alpha : (H, W) ndarray of float32 or None
        Coverage 0–1, when the image has alpha (for information and masks).
    mask : (H, W) ndarray of bool
        Pixels that emit: some component above zero (and alpha above zero).
    detection
        The input colour space and the rule that found it.
    working_space
        Canonical working-space name (``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"``,
        ``"Display P3"``, ``"ACES2065-1"``).
    white_luminance_cd_m2
        Luminance of RGB (1, 1, 1), cd/m².
    exposure_ev
        Exposure applied (RGB was multiplied by ``2**exposure_ev``).
    nan_pixels
        Pixels that held NaN or Inf (set to 0 under ``nan="zero"``).
    negative_pixels
        Pixels with a component below zero after conversion (out of gamut).
    clipped_pixels
        Pixels changed by the gamut policy (negative components set to 0, or
        values beyond float32 range limited).
    transparent_pixels
        Pixels with alpha 0 (they emit nothing).
    alpha_mode
        ``"straight"``, ``"premultiplied"`` or ``None`` (no alpha).
    layer
        The layer used (OpenEXR), ``None`` when the image has none.
    path, frame
        Where the image came from.
    warnings
        Things the user should know (an assumed colour space, NaNs set to zero,
        clipped pixels, ignored channels...), one line each.
    """

    rgb: np.ndarray = field(repr=False)
    alpha: np.ndarray | None = field(repr=False)
    mask: np.ndarray = field(repr=False)
    detection: Detection
    working_space: str
    white_luminance_cd_m2: float
    exposure_ev: float = 0.0
    nan_pixels: int = 0
    negative_pixels: int = 0
    clipped_pixels: int = 0
    transparent_pixels: int = 0
    alpha_mode: str | None = None
    layer: str | None = None
    path: str = "<memory>"
    frame: int = 0
    warnings: list[str] = field(default_factory=list)

    @property
    def height(self) -> int:
        """Rows (pixels)."""
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        """Columns (pixels)."""
        return int(self.rgb.shape[1])

    def working(self) -> ColourSpace:
        """The working space (primaries, white point, matrices)."""
        return sp.working_space(self.working_space)

    def luminance_cd_m2(self) -> np.ndarray:
        """Luminance of each pixel, ``(H, W)`` float32 cd/m² (``Y`` of ``rgb`` x white)."""
        y = self.working().rgb_to_xyz()[1].astype(np.float32)
        return (self.rgb @ y) * np.float32(self.white_luminance_cd_m2)


def _check_options(
    nan: str, gamut: str, white_luminance: float | None, exposure_ev: float
) -> tuple[float | None, float]:
    if nan not in NAN_POLICIES:
        raise OptionError("--nan", f"unknown policy {nan!r}; expected one of error, zero")
    if gamut not in GAMUT_POLICIES:
        raise OptionError("--gamut", f"unknown policy {gamut!r}; expected one of clip, error, keep")
    wl = None
    if white_luminance is not None:
        try:
            wl = float(white_luminance)
        except (TypeError, ValueError):
            wl = math.nan
        if not (math.isfinite(wl) and wl > 0):
            raise OptionError(
                "--white-luminance",
                f"expected a luminance above 0 cd/m², got {white_luminance!r}",
            )
    try:
        ev = float(exposure_ev)
    except (TypeError, ValueError):
        ev = math.nan
    if not (math.isfinite(ev) and -64 <= ev <= 64):
        raise OptionError(
            "--exposure", f"expected an exposure in EV from -64 to 64, got {exposure_ev!r}"
        )
    return wl, ev


def linearise(
    image: Image,
    *,
    colourspace: str | ColourSpace | None = None,
    working_space: str = "sRGB",
    nan: str = "error",
    gamut: str = "clip",
    white_luminance: float | None = None,
    exposure_ev: float = 0.0,
    layer: str | None = None,
) -> LinearImage:
    """Linear working-space RGB of an image, with the colour space detected or given.

    Parameters
    ----------
    image
        A decoded :class:`~specsource.imaging.image.Image`
        (:func:`~specsource.imaging.decode.read_image`).
    colourspace
        Override the detection (``--colourspace``): a name from
        :func:`~specsource.colourspace.spaces.space_names`, ``"gamma G"``,
        ``"linear <space>"``, an OCIO colour space, or a ``ColourSpace``.
    working_space
        ``"sRGB"`` (linear Rec.709 primaries, D65; default), ``"Rec.2020"``,
        ``"ACEScg"``, ``"Display P3"`` or ``"ACES2065-1"``.
    nan
        ``"error"`` (default) or ``"zero"``: what NaN/Inf samples do.
    gamut
        ``"clip"`` (default), ``"error"`` or ``"keep"``: what negative components
        after conversion do.
    white_luminance
        Luminance of RGB 1.0 in cd/m² (``--white-luminance``).  Default: the
        file's ``whiteLuminance`` (OpenEXR) when present, 203 for PQ/HLG, else 100.
    exposure_ev
        Exposure adjustment in EV (``--exposure``): RGB x ``2**exposure_ev``.
    layer
        Channel layer of a layered OpenEXR (``--layer``), chosen among those the
        image holds (:func:`~specsource.imaging.layers.select_layer`); the layer or
        part it was decoded with (``read_image(..., layer=...)``) is accepted too.
        Another part of a multi-part file must be chosen when decoding.

    Returns
    -------
    LinearImage

    Raises
    ------
    OptionError
        A bad option value (the message names the option and lists valid values).
    ImageError
        NaN/Inf under ``nan="error"``, out-of-gamut pixels under
        ``gamut="error"``, a CMYK image without a profile or without its CMYK
        samples (:attr:`~specsource.imaging.image.Image.cmyk`).
    TypeError
        ``image`` is not a decoded :class:`~specsource.imaging.image.Image`.
    """
    if not isinstance(image, Image):
        raise TypeError(
            f"linearise: expected a decoded Image, got {type(image).__name__}; "
            "decode files with specsource.imaging.read_image first"
        )
    wl_option, ev = _check_options(nan, gamut, white_luminance, exposure_ev)
    working = sp.working_space(working_space)
    before = stored_channel_names(image)
    image = select_layer(image, layer)
    notes: list[str] = []
    if image.metadata.get("specsource:layer") is not None or len(before) > image.channels:
        kept = image.metadata.get("specsource:kept_channels")
        dropped = [n for n in before if kept is None or n not in kept]
        if dropped and len(before) > image.channels:
            notes.append(f"channels {', '.join(dropped)} ignored")
    detection = detect_colourspace(image, override=colourspace)
    if detection.assumed:
        notes.append(f"colour space assumed: {detection.name} ({detection.details})")

    colour, alpha, extra = _channels(image)
    extra = [e for e in extra if not any(e in n for n in notes)]
    if extra:
        notes.append(f"channels {', '.join(extra)} ignored")
    grey = colour.shape[2] == 1

    # 3. NaN / Inf
    nan_pixels = 0
    finite = colour.dtype.kind != "f" or (
        np.isfinite(colour).all() and (alpha is None or np.isfinite(alpha).all())
    )
    if not finite:
        bad = ~np.isfinite(colour).all(axis=2)
        if alpha is not None:
            bad |= ~np.isfinite(alpha)
        nan_pixels = int(np.count_nonzero(bad))
        if nan_pixels:
            if nan == "error":
                row, col = (int(v[0]) for v in np.nonzero(bad))
                raise ImageError(
                    image.path,
                    f"{nan_pixels} {'pixels hold' if nan_pixels != 1 else 'pixel holds'} NaN or Inf "
                    f"(first at row {row}, column {col}); pass --nan zero to set them to 0",
                )
            colour = np.where(np.isfinite(colour), colour, 0).astype(np.float32)
            if alpha is not None:
                alpha = np.where(np.isfinite(alpha), alpha, 0).astype(np.float32)
            notes.append(f"{nan_pixels} pixels held NaN or Inf; set to 0 (--nan zero)")

    # 4. alpha
    alpha01 = None
    alpha_mode = None
    if alpha is not None:
        alpha01 = coverage(alpha)
        # OpenImageIO's GIF reader returns the palette colour as stored (a transparent index
        # keeps its colour at alpha 0) without saying so: straight alpha.
        straight = image.metadata.get("oiio:UnassociatedAlpha") or image.format == "gif"
        alpha_mode = "straight" if straight else "premultiplied"

    # 5. decode and convert
    rgb = _convert(image, colour, alpha01, alpha_mode, detection, working, grey, notes)

    # 6. absolute scale and exposure
    white = _white_luminance(image, detection, wl_option)
    if detection.absolute:
        rgb /= np.float32(white)
    if ev != 0.0:
        rgb *= np.float32(2.0**ev)

    # 7. emission: premultiplied, transparent pixels dark
    transparent = 0
    if alpha01 is not None:
        if alpha_mode == "straight" or not _linear_decode(detection):
            rgb *= alpha01[..., None]
        zero = alpha01 <= 0
        transparent = int(np.count_nonzero(zero))
        rgb[zero] = 0.0

    # 8. range and gamut (whole-array checks first: per-pixel work only when needed)
    clipped = 0
    if not np.isfinite(rgb).all():
        over = ~np.isfinite(rgb)
        n_over = int(np.count_nonzero(over[..., 0] | over[..., 1] | over[..., 2]))
        np.clip(rgb, -_F32_MAX, _F32_MAX, out=rgb)
        rgb[np.isnan(rgb)] = 0.0
        clipped += n_over
        notes.append(
            f"{n_over} pixels exceeded the float32 range after conversion; limited to "
            f"{_F32_MAX:.4g}"
        )
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    negative = 0
    negative_mask = None
    if rgb.min() < 0:
        low = np.minimum(np.minimum(r, g), b)
        high = np.maximum(np.maximum(np.abs(r), np.abs(g)), np.abs(b))
        negative_mask = low < -_NEGATIVE_TOLERANCE * np.maximum(high, 1.0)
        negative = int(np.count_nonzero(negative_mask))
    if negative and gamut == "error":
        assert negative_mask is not None
        r0, c0 = (int(v[0]) for v in np.nonzero(negative_mask))
        v = ", ".join(f"{x:.4g}" for x in rgb[r0, c0])
        raise ImageError(
            image.path,
            f"{negative} {'pixels fall' if negative != 1 else 'pixel falls'} outside the {working.name} "
            f"gamut after conversion from {detection.name} (first at row {r0}, column {c0}: "
            f"({v})); pass --gamut clip or keep, or a wider --working-space (Rec.2020, ACEScg)",
        )
    if gamut == "clip":
        if negative_mask is not None:
            np.maximum(rgb, 0.0, out=rgb)
        clipped += negative
        if negative:
            notes.append(
                f"{negative} pixels outside the {working.name} gamut: negative components "
                "clipped to 0 (--gamut clip)"
            )
    elif negative:
        notes.append(
            f"{negative} pixels outside the {working.name} gamut kept with negative "
            "components (--gamut keep)"
        )

    emitting = (r > 0) | (g > 0) | (b > 0)
    if alpha01 is not None:
        emitting &= alpha01 > 0
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    return LinearImage(
        rgb=rgb,
        alpha=alpha01,
        mask=emitting,
        detection=detection,
        working_space=working.name,
        white_luminance_cd_m2=float(white),
        exposure_ev=ev,
        nan_pixels=nan_pixels,
        negative_pixels=negative,
        clipped_pixels=clipped,
        transparent_pixels=transparent,
        alpha_mode=alpha_mode,
        layer=image.metadata.get("specsource:layer"),
        path=image.path,
        frame=image.frame,
        warnings=notes,
    )


def _channels(image: Image) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
    """(colour (H, W, 1 or 3), alpha (H, W) or None, names of ignored channels)."""
    a = image.alpha_index
    idx = [i for i in range(image.channels) if i != a]
    if not idx:
        raise ImageError(image.path, f"no colour channels in {image.channel_names}")
    take = idx[:3] if len(idx) >= 3 else idx[:1]
    extra = [image.channel_names[i] for i in idx if i not in take]
    # a leading run of channels is a view (the usual RGB/RGBA); others are gathered
    k = len(take)
    colour = image.pixels[..., :k] if take == list(range(k)) else image.pixels[..., take]
    alpha = image.pixels[..., a] if a is not None else None
    return colour, alpha, extra


def _linear_decode(detection: Detection) -> bool:
    if detection.method == "ocio":
        return bool(detection.ocio is not None and detection.ocio.linear)
    if detection.method == "lcms":
        return False
    assert detection.space is not None
    return detection.space.transfer.is_linear


def _normalised(colour: np.ndarray) -> np.ndarray:
    if colour.dtype.kind == "f":
        return colour.astype(np.float32, copy=False)
    return colour.astype(np.float32) / np.float32(np.iinfo(colour.dtype).max)


def _unpremultiply(values: np.ndarray, alpha01: np.ndarray) -> np.ndarray:
    a = alpha01[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(a > 0, values / np.where(a > 0, a, 1), 0.0)
    return out.astype(np.float32)


def _convert(
    image: Image,
    colour: np.ndarray,
    alpha01: np.ndarray | None,
    alpha_mode: str | None,
    detection: Detection,
    working: ColourSpace,
    grey: bool,
    notes: list[str],
) -> np.ndarray:
    """Linear working-space RGB (H, W, 3) float32 before scale, alpha and gamut."""
    unpremultiply = alpha_mode == "premultiplied" and not _linear_decode(detection)
    if detection.method == "ocio":
        from specsource.colourspace.ocio import ocio_convert

        values = _normalised(colour)
        if unpremultiply:
            assert alpha01 is not None
            values = _unpremultiply(values, alpha01)
        if grey:
            values = np.repeat(values, 3, axis=2)
        assert detection.ocio is not None
        return ocio_convert(values, detection.ocio, working.name)
    if detection.method == "lcms":
        return _convert_lcms(image, colour, alpha01, unpremultiply, detection, working, notes)
    space = detection.space
    assert space is not None
    transfer = space.transfer
    if colour.dtype.kind == "u" and not unpremultiply:
        maximum = int(np.iinfo(colour.dtype).max)
        n = colour.shape[2]
        grid = np.arange(maximum + 1, dtype=np.float64) / maximum
        lut = transfer.decode_channels(np.repeat(grid[:, None], n, axis=1)).astype(np.float32)
        lin = np.empty(colour.shape, dtype=np.float32)
        for k in range(n):
            np.take(lut[:, k], colour[..., k], out=lin[..., k])
    else:
        values = _normalised(colour)
        if unpremultiply:
            assert alpha01 is not None
            values = _unpremultiply(values, alpha01)
        if transfer.is_linear:
            # the later steps work in place: a copy where ``values`` still aliases the
            # decoded pixels (float32 input), none where a conversion or unpremultiplying
            # made new memory already
            lin = values.copy() if np.may_share_memory(values, colour) else values
        else:
            lin = transfer.decode_channels(values).astype(np.float32)
    if grey:
        lin = np.repeat(lin, 3, axis=2)
    if transfer.kind == "hlg":
        lin = transfer.finish(lin).astype(np.float32)
    if grey:
        return np.ascontiguousarray(lin)
    m = sp.conversion_matrix(space, working)
    if np.array_equal(m, np.eye(3)):
        return np.ascontiguousarray(lin)
    return _apply_matrix(lin, m)


def _apply_matrix(lin: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``lin @ m.T`` for (H, W, 3) float32, channel by channel (faster than matmul with k=3)."""
    out = np.empty(lin.shape, dtype=np.float32)
    m32 = m.astype(np.float32)
    r, g, b = lin[..., 0], lin[..., 1], lin[..., 2]
    tmp = np.empty(lin.shape[:2], dtype=np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(3):
            o = out[..., i]
            np.multiply(r, m32[i, 0], out=tmp)
            np.multiply(g, m32[i, 1], out=o)
            o += tmp
            np.multiply(b, m32[i, 2], out=tmp)
            o += tmp
    return out


def _convert_lcms(
    image: Image,
    colour: np.ndarray,
    alpha01: np.ndarray | None,
    unpremultiply: bool,
    detection: Detection,
    working: ColourSpace,
    notes: list[str],
) -> np.ndarray:
    from specsource.colourspace.icc import ICC_D50, bradford
    from specsource.colourspace.lcms import lcms_to_xyz_d50

    assert detection.icc is not None and detection.icc_bytes is not None
    cs = detection.icc.colour_space
    if cs == "CMYK":
        values = _cmyk_pixels(image)
    else:
        values = _normalised(colour)
        if cs == "RGB" and values.shape[2] == 1:
            values = np.repeat(values, 3, axis=2)
    if unpremultiply:
        assert alpha01 is not None
        values = _unpremultiply(values, alpha01)
    try:
        xyz = lcms_to_xyz_d50(values, detection.icc_bytes, cs)
    except ValueError as exc:
        raise ImageError(image.path, f"embedded ICC profile: {exc}") from None
    notes.append(
        f"ICC lookup-table profile {detection.name!r} converted by LittleCMS at 8-bit "
        "precision (about ΔE 0.5)"
    )
    white_xyz = np.asarray(_xy_to_xyz(working.white))
    cat = bradford(ICC_D50, white_xyz)
    to_rgb = np.linalg.inv(working.rgb_to_xyz()) @ cat
    h, w, _ = xyz.shape
    return (xyz.reshape(-1, 3) @ to_rgb.T).reshape(h, w, 3).astype(np.float32)


def _xy_to_xyz(xy: tuple[float, float]) -> tuple[float, float, float]:
    x, y = xy
    return (x / y, 1.0, (1.0 - x - y) / y)


def _cmyk_pixels(image: Image) -> npt.NDArray[np.float32]:
    """The stored CMYK samples the decoder kept (:attr:`Image.cmyk`), 0–1."""
    if image.cmyk is None:
        reason = image.metadata.get("specsource:cmyk_error")
        raise ImageError(
            image.path,
            str(reason) if reason else "no CMYK samples: decode the file with read_image",
        )
    return image.cmyk.astype(np.float32) / np.float32(255.0)


def _white_luminance(image: Image, detection: Detection, option: float | None) -> float:
    if option is not None:
        return option
    if detection.absolute:
        return DEFAULT_HDR_WHITE_CD_M2
    value: Any = image.metadata.get("whiteLuminance")
    try:
        wl = float(value)
    except (TypeError, ValueError):
        return DEFAULT_WHITE_CD_M2
    return wl if math.isfinite(wl) and wl > 0 else DEFAULT_WHITE_CD_M2
