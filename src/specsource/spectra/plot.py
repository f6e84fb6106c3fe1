"""Plot the recovered spectra of chosen pixels to a PNG (no Matplotlib).

One curve per pixel and method: the curve takes the pixel's display colour
(its RGB as sRGB, darkened where too light to see on white) and each method a
line style (solid, dashed, dotted, dash-dot).  Lines are drawn anti-aliased in
numpy (2× supersampling), text with OpenImageIO's bundled font, and the file
is written by OpenImageIO, atomically (a temporary name, then a rename).
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError, SpecsourceError
from specsource.spectra._cache import atomic_file

__all__ = ["plot_pixel_spectra"]

_STYLES = ((1.0, 0.0), (8.0, 5.0), (2.0, 4.0), (9.0, 4.0, 2.0, 4.0))  # on/off lengths (px)
_SS = 2  # supersampling


def _nice_step(span: float, target: int = 5) -> float:
    raw = span / max(target, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if raw <= m * mag:
            return m * mag
    return 10.0 * mag  # pragma: no cover


def _segment(canvas: np.ndarray, p0, p1, colour: np.ndarray, width: float) -> None:
    h, w = canvas.shape[:2]
    r = width / 2.0 + 1.0
    x0, x1 = sorted((p0[0], p1[0]))
    y0, y1 = sorted((p0[1], p1[1]))
    i0, i1 = max(0, int(y0 - r)), min(h, math.ceil(y1 + r) + 1)
    j0, j1 = max(0, int(x0 - r)), min(w, math.ceil(x1 + r) + 1)
    if i0 >= i1 or j0 >= j1:
        return
    yy, xx = np.mgrid[i0:i1, j0:j1] + 0.5
    d = np.array(p1, float) - np.array(p0, float)
    L2 = float(d @ d)
    if L2 == 0:
        t = np.zeros_like(xx)
    else:
        t = np.clip(((xx - p0[0]) * d[0] + (yy - p0[1]) * d[1]) / L2, 0.0, 1.0)
    dist = np.hypot(xx - (p0[0] + t * d[0]), yy - (p0[1] + t * d[1]))
    cov = np.clip(width / 2.0 + 0.5 - dist, 0.0, 1.0)[..., None]
    region = canvas[i0:i1, j0:j1]
    region *= 1.0 - cov
    region += cov * colour


def _polyline(canvas, pts: np.ndarray, colour, width: float, style) -> None:
    if len(style) == 2 and style[1] == 0.0:
        for a, b in itertools.pairwise(pts):
            _segment(canvas, a, b, colour, width)
        return
    pattern = np.array(style, float) * _SS
    period = pattern.sum()
    bounds = np.cumsum(pattern)
    seg = np.diff(pts, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    s0 = np.concatenate([[0.0], np.cumsum(length)])
    total = s0[-1]
    start = 0.0
    while start < total:
        for k, end in enumerate(bounds):
            a = start + (bounds[k - 1] if k else 0.0)
            b = min(start + end, total)
            if k % 2 == 0 and a < total:
                # points of the polyline between arc lengths a and b
                inner = pts[(s0 > a) & (s0 < b)]
                pa = np.array([np.interp(a, s0, pts[:, 0]), np.interp(a, s0, pts[:, 1])])
                pb = np.array([np.interp(b, s0, pts[:, 0]), np.interp(b, s0, pts[:, 1])])
                piece = np.vstack([pa, inner, pb])
                for p, q in itertools.pairwise(piece):
                    _segment(canvas, p, q, colour, width)
        start += period


def _display_colour(rgb: np.ndarray, colourspace: str) -> np.ndarray:
    from specsource.spectra._colorimetry import colorimetry

    src = colorimetry(colourspace)
    srgb = colorimetry("sRGB")
    lin = srgb.xyz_to_rgb @ (src.rgb_to_xyz @ np.asarray(rgb, float))
    lin = np.clip(lin, 0.0, None)
    m = lin.max()
    lin = lin / m if m > 0 else np.zeros(3)
    enc = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * np.power(lin, 1 / 2.4) - 0.055)
    luma = float(enc @ [0.2126, 0.7152, 0.0722])
    if luma > 0.7:  # too light to see on white
        enc = enc * (0.7 / luma)
    return enc


def plot_pixel_spectra(
    rgb: npt.ArrayLike,
    pixels: Sequence[tuple[int, int]],
    path: str | os.PathLike[str],
    *,
    methods: Sequence[str] = ("jakob2019",),
    colourspace: str = "sRGB",
    mode: str = "emission",
    wavelengths_nm: npt.ArrayLike | None = None,
    normalise: bool = False,
    title: str | None = None,
    size_px: tuple[int, int] = (960, 560),
    method_options: dict[str, dict[str, Any]] | None = None,
    reference: dict[str, tuple[npt.ArrayLike, ...]] | None = None,
    ylabel: str | None = None,
) -> Path:
    """Plot the spectra that methods recover for chosen pixels; write a PNG.

    Parameters
    ----------
    rgb : (H, W, 3) array_like
        Linear RGB image of ``colourspace``.
    pixels
        ``(x, y)`` per pixel: column from the left, row from the top (0-based).
    path
        Output PNG.
    methods
        Registry names; one curve per pixel and method.  A method that cannot
        take the mode (otsu2018 for emission) is plotted in reflectance mode.
    colourspace, mode
        As :func:`specsource.spectra.upsample`.
    wavelengths_nm : (m,) array_like, optional
        Sampling of the curves (nm); default 380–780 nm every 2 nm.
    normalise
        Scale every curve to a peak of 1 (compare shapes of differently bright
        pixels).
    title
        Plot title (default: the method list and mode).
    size_px
        Width and height of the PNG (pixels).
    method_options
        Options per method, e.g. ``{"jakob2019": {"refine": 1}}``.
    reference
        Extra curves, e.g. measured spectra: ``{label: (wavelengths_nm,
        values)}`` drawn solid dark grey, or ``{label: (wavelengths_nm,
        values, rgb)}`` drawn dotted in that RGB's colour.
    ylabel
        Label of the vertical axis (default: "relative spectral radiance" for
        emission, "reflectance" for reflectance); give the units when
        ``method_options`` change them (``white_luminance_cd_m2``, ``illuminant``).

    Returns
    -------
    pathlib.Path
        The written PNG.

    Raises
    ------
    OptionError
        For pixels outside the image, unknown methods or options.
    SpecsourceError
        If the PNG cannot be written (its directory missing...); no file is
        left behind.
    """
    import OpenImageIO as oiio

    from specsource.spectra.upsampling import UPSAMPLE_METHODS, upsample_coefficients

    img = np.asarray(rgb, float)
    if img.ndim != 3 or img.shape[2] != 3:
        raise OptionError("rgb", f"shape {img.shape}; expected an (H, W, 3) image")
    out = Path(path)
    if not out.parent.is_dir():
        raise SpecsourceError(f"{out}: directory {out.parent} does not exist")
    h_img, w_img = img.shape[:2]
    pix = [(int(x), int(y)) for x, y in pixels]
    if not pix:
        raise OptionError("--pixel", "no pixels given; expected at least one X,Y")
    for x, y in pix:
        if not (0 <= x < w_img and 0 <= y < h_img):
            raise OptionError(
                "--pixel",
                f"{x},{y} is outside the {w_img}×{h_img} image (x 0..{w_img - 1}, y 0..{h_img - 1})",
            )
    wl = (
        np.arange(380.0, 781.0, 2.0)
        if wavelengths_nm is None
        else np.asarray(wavelengths_nm, float)
    )
    opts = method_options or {}
    picked = np.array([img[y, x] for x, y in pix])
    curves = []  # (label, values, colour, style)
    if ylabel is None:
        ylabel = {"emission": "relative spectral radiance", "reflectance": "reflectance"}.get(
            mode, mode
        )
    for k, name in enumerate(methods):
        spec = UPSAMPLE_METHODS.get(str(name).lower())
        m_mode = mode if spec is None or mode in spec.modes else spec.modes[0]
        model = upsample_coefficients(
            picked, name, colourspace=colourspace, mode=m_mode, **opts.get(str(name).lower(), {})
        )
        values = model.evaluate(wl)
        for (x, y), v, c in zip(pix, values, picked, strict=True):
            if normalise and v.max() > 0:
                v = v / v.max()
            label = f"({x}, {y}) {name}" + ("" if m_mode == mode else f" [{m_mode}]")
            curves.append((label, v, _display_colour(c, colourspace), _STYLES[k % len(_STYLES)]))

    for label, entry in (reference or {}).items():
        ref_wl, ref_v = entry[0], entry[1]
        v = np.interp(wl, np.asarray(ref_wl, float), np.asarray(ref_v, float))
        if normalise and v.max() > 0:
            v = v / v.max()
        if len(entry) > 2:  # drawn in that RGB's colour, dotted
            colour_ = 0.75 * _display_colour(np.asarray(entry[2], float), colourspace)
            curves.append((str(label), v, colour_, (1.5, 3.0)))
        else:
            curves.append((str(label), v, np.full(3, 0.15), (1.0, 0.0)))

    W, H = int(size_px[0]), int(size_px[1])
    if W < 320 or H < 200:
        raise OptionError("size_px", f"{size_px}; expected at least 320 × 200")
    left, right, top, bottom = 80, 240, 40, 56
    ymax = max(float(np.max(v)) for _, v, _, _ in curves)
    ymax = 1.0 if not np.isfinite(ymax) or ymax <= 0 else ymax
    ystep = _nice_step(ymax)
    ytop = ystep * math.ceil(ymax / ystep * 1.0001)
    x_lo, x_hi = float(wl.min()), float(wl.max())
    if x_hi <= x_lo:
        x_hi = x_lo + 1.0

    def to_px(lam, val):
        px = left + (np.asarray(lam) - x_lo) / (x_hi - x_lo) * (W - left - right)
        py = H - bottom - np.asarray(val) / ytop * (H - top - bottom)
        return px * _SS, py * _SS

    canvas = np.ones((H * _SS, W * _SS, 3))
    grey, black = np.full(3, 0.85), np.zeros(3)
    xstep = _nice_step(x_hi - x_lo, 8)
    xticks = np.arange(math.ceil(x_lo / xstep) * xstep, x_hi + 1e-9, xstep)
    yticks = np.arange(0.0, ytop + 1e-12, ystep)
    for t in xticks:
        _segment(canvas, to_px(t, 0), to_px(t, ytop), grey, 1.0 * _SS)
    for t in yticks:
        _segment(canvas, to_px(x_lo, t), to_px(x_hi, t), grey, 1.0 * _SS)
    frame = [to_px(x_lo, 0), to_px(x_hi, 0), to_px(x_hi, ytop), to_px(x_lo, ytop), to_px(x_lo, 0)]
    _polyline(canvas, np.array(frame), black, 1.5 * _SS, _STYLES[0])
    for _, v, colour, style in curves:
        px, py = to_px(wl, v)
        _polyline(canvas, np.stack([px, py], -1), colour, 2.0 * _SS, style)
    texts = []
    for i, (label, _, colour, style) in enumerate(curves[:24]):
        ly = (top + 14 + 20 * i) * _SS
        lx = (W - right + 16) * _SS
        _polyline(canvas, np.array([[lx, ly], [lx + 36 * _SS, ly]]), colour, 2.0 * _SS, style)
        texts.append((W - right + 60, top + 19 + 20 * i, label, 13))
    if len(curves) > 24:
        texts.append((W - right + 16, top + 19 + 20 * 24, f"... {len(curves) - 24} more", 13))
    image = canvas.reshape(H, _SS, W, _SS, 3).mean(axis=(1, 3)).astype(np.float32)
    for t in xticks:
        px, _ = to_px(t, 0)
        texts.append((int(px / _SS) - 12, H - bottom + 20, f"{t:g}", 13))
    for t in yticks:
        _, py = to_px(x_lo, t)
        texts.append((8, int(py / _SS) + 5, f"{t:.4g}", 13))
    texts.append(((W - right) // 2 - 40, H - 12, "wavelength (nm)", 14))
    texts.append((left, 18, f"{ylabel}" + (" (normalised)" if normalise else ""), 14))
    head = title or f"{', '.join(methods)} - {mode}, {colourspace}"
    texts.append((left + 260, 18, head, 14))

    buf = oiio.ImageBuf(oiio.ImageSpec(W, H, 3, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(0, W, 0, H, 0, 1, 0, 3), image)
    for x, y, text, size in texts:
        if not oiio.ImageBufAlgo.render_text(buf, int(x), int(y), text, size, "", (0.1, 0.1, 0.1)):
            raise SpecsourceError(f"{path}: cannot draw text ({oiio.geterror() or buf.geterror()})")
    png = oiio.ImageBuf(oiio.ImageSpec(W, H, 3, oiio.UINT8))
    oiio.ImageBufAlgo.copy(png, buf, oiio.UINT8)
    # atomically: a temporary name with the same suffix (OpenImageIO picks the format from
    # it), then a rename; nothing is left behind on failure
    with atomic_file(out, ".tmp" + (out.suffix or ".png")) as tmp:
        if not png.write(tmp, oiio.UINT8) or png.has_error:
            raise SpecsourceError(
                f"{out}: cannot write the PNG ({png.geterror() or oiio.geterror()})"
            )
    return out
