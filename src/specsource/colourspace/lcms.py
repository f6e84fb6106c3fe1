"""LittleCMS (through Pillow's ImageCms) for profiles our ICC reader does not evaluate.

Lookup-table profiles (``A2B0``/``A2B1``: many camera, scanner and printer
profiles, CMYK) are converted by LittleCMS to CIE L*a*b* (D50, relative
colorimetric intent), then to XYZ here.  Pillow's ImageCms works on 8-bit images
only: 8-bit pixels are converted directly; 16-bit and float pixels go through a
3-D table of 8-bit device values (every 5th code value, 52³ nodes) with
trilinear interpolation.  Its L*a*b* output is 8-bit too (L* in steps of
100/255, a* and b* in steps of 1), so this path is accurate to about
ΔE 0.5 — good enough for the profiles that need it; matrix/TRC profiles, the
common case, never come here.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

__all__ = ["lcms_to_xyz_d50"]

_GRID_STEP = 5


def _transform(profile: bytes, mode: str) -> Any:
    from PIL import ImageCms

    try:
        src = ImageCms.ImageCmsProfile(io.BytesIO(profile))
    except (OSError, ImageCms.PyCMSError) as exc:
        raise ValueError(f"LittleCMS cannot read the ICC profile: {exc}") from None
    lab = ImageCms.createProfile("LAB", 5000)
    try:
        return ImageCms.buildTransform(
            src,
            lab,
            mode,
            "LAB",
            renderingIntent=ImageCms.Intent.RELATIVE_COLORIMETRIC,
            flags=ImageCms.Flags.HIGHRESPRECALC,
        )
    except ImageCms.PyCMSError as exc:
        raise ValueError(f"LittleCMS cannot use the ICC profile: {exc}") from None


def _apply(transform: Any, codes: np.ndarray, mode: str) -> np.ndarray:
    """8-bit device codes ``(N, C)`` → L*a*b* ``(N, 3)`` float64."""
    from PIL import Image as PILImage

    n = codes.shape[0]
    width = min(n, 4096)
    height = -(-n // width)
    padded = np.zeros((height * width, codes.shape[1]), dtype=np.uint8)
    padded[:n] = codes
    im = PILImage.fromarray(padded.reshape(height, width, codes.shape[1]), mode)
    out = np.asarray(transform.apply(im)).reshape(-1, 3)[:n]
    lab = np.empty((n, 3), dtype=np.float64)
    lab[:, 0] = out[:, 0] * (100.0 / 255.0)
    lab[:, 1:] = out[:, 1:].astype(np.uint8).view(np.int8).astype(np.float64)
    return lab


def _lab_to_xyz_d50(lab: np.ndarray) -> np.ndarray:
    from specsource.colourspace.icc import ICC_D50

    fy = (lab[..., 0] + 16.0) / 116.0
    fx = fy + lab[..., 1] / 500.0
    fz = fy - lab[..., 2] / 200.0
    eps, kappa = 216 / 24389, 24389 / 27

    def inv(f: np.ndarray) -> np.ndarray:
        return np.where(f**3 > eps, f**3, (116.0 * f - 16.0) / kappa)

    xr = inv(fx)
    yr = np.where(lab[..., 0] > kappa * eps, fy**3, lab[..., 0] / kappa)
    zr = inv(fz)
    return np.stack([xr, yr, zr], axis=-1) * ICC_D50


def lcms_to_xyz_d50(values: np.ndarray, profile: bytes, colour_space: str) -> np.ndarray:
    """Device values → CIE XYZ relative to the D50 PCS white, through LittleCMS.

    Parameters
    ----------
    values : ndarray
        ``(H, W, C)`` device values normalised to 0–1 (``C`` = 3 for RGB, 4 for
        CMYK, 1 for grey), any float or integer dtype already scaled.
    profile
        The ICC profile.
    colour_space
        The profile's data colour space: ``"RGB"``, ``"CMYK"`` or ``"GRAY"``.

    Returns
    -------
    ndarray
        ``(H, W, 3)`` XYZ (PCS white ``Y = 1``), float64.

    Raises
    ------
    ValueError
        LittleCMS cannot read or use the profile.
    """
    mode = {"RGB": "RGB", "CMYK": "CMYK", "GRAY": "L"}.get(colour_space)
    if mode is None:
        raise ValueError(f"ICC profiles of colour space {colour_space!r} are not supported")
    channels = {"RGB": 3, "CMYK": 4, "L": 1}[mode]
    v = np.asarray(values, dtype=np.float64)
    h, w = v.shape[:2]
    v = v.reshape(-1, v.shape[-1])[:, :channels]
    transform = _transform(profile, mode)
    codes = np.clip(np.round(v * 255.0), 0, 255)
    exact = np.all(np.abs(v * 255.0 - codes) < 1e-6)
    if exact or channels != 3:
        # 8-bit data (or CMYK/grey): convert the distinct codes directly.
        if channels == 1:
            lab = _apply(transform, codes.astype(np.uint8).reshape(-1, 1)[:, :1], "L")
            return _lab_to_xyz_d50(lab).reshape(h, w, 3)
        uniq, inverse = np.unique(codes.astype(np.uint8), axis=0, return_inverse=True)
        lab = _apply(transform, uniq, mode)
        return _lab_to_xyz_d50(lab)[inverse.reshape(-1)].reshape(h, w, 3)
    # Deeper data: a 3-D table of 8-bit nodes, interpolated trilinearly.
    nodes = np.arange(0, 256, _GRID_STEP, dtype=np.float64)
    grid = np.stack(np.meshgrid(nodes, nodes, nodes, indexing="ij"), axis=-1).reshape(-1, 3)
    table = _lab_to_xyz_d50(_apply(transform, grid.astype(np.uint8), mode))
    n = len(nodes)
    table = table.reshape(n, n, n, 3)
    pos = np.clip(v, 0.0, 1.0) * 255.0 / _GRID_STEP
    i0 = np.minimum(np.floor(pos).astype(np.intp), n - 2)
    f = pos - i0
    out = np.zeros((v.shape[0], 3))
    for dr in (0, 1):
        wr = f[:, 0] if dr else 1 - f[:, 0]
        for dg in (0, 1):
            wg = f[:, 1] if dg else 1 - f[:, 1]
            for db in (0, 1):
                wb = f[:, 2] if db else 1 - f[:, 2]
                out += (wr * wg * wb)[:, None] * table[i0[:, 0] + dr, i0[:, 1] + dg, i0[:, 2] + db]
    return out.reshape(h, w, 3)
