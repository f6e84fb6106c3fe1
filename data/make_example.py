"""Make the bundled example image ``data/examples/colorchecker.png``.

A 150 × 100 pixel (width × height, the manual's example size) picture of the
X-Rite ColorChecker: the 24 patches, 25 × 25 pixels each in a 6 × 4 grid, each
patch's colour computed from colour-science's measured reflectance
(``ColorChecker N Ohta``) under CIE D65, CIE 1931 2°, encoded as 8-bit sRGB.
A thin dark frame (code value 24) separates the patches like the card's black
surround, and the card is lit with a gentle left-to-right falloff (to 80 %) so
that orientation is visible in a round trip.  Nothing is downloaded.

Run from the repository root::

    python data/make_example.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

WIDTH, HEIGHT, PATCH, FRAME = 150, 100, 25, 1
FALLOFF = 0.8
FRAME_CODE = 24


def patch_srgb() -> np.ndarray:
    """The 24 patches as linear sRGB (D65), in card order (row-major, dark skin first).

    XYZ = Σ R(λ)·E(λ)·x̄(λ) / Σ E(λ)·ȳ(λ) on the 5 nm grid 380-780 nm where all three
    tables have samples (no interpolation, no colour-science integration tables).
    """
    import colour

    wl = np.arange(380.0, 781.0, 5.0)
    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"][wl]
    d65 = colour.SDS_ILLUMINANTS["D65"][wl]
    ohta = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    refl = np.array([sd[wl] for sd in ohta.values()])
    xyz = (refl * d65) @ cmf / (d65 @ cmf[:, 1])
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    rgb = colour.XYZ_to_RGB(xyz, "sRGB", white)
    return np.clip(rgb, 0.0, 1.0)


def make_image() -> np.ndarray:
    """The example as ``(100, 150, 3)`` uint8 sRGB code values."""
    import colour

    linear = np.zeros((HEIGHT, WIDTH, 3))
    rgb = patch_srgb()
    for k in range(24):
        r, c = divmod(k, 6)
        linear[r * PATCH : (r + 1) * PATCH, c * PATCH : (c + 1) * PATCH] = rgb[k]
    falloff = np.linspace(1.0, FALLOFF, WIDTH)[None, :, None]
    code = np.rint(colour.cctf_encoding(linear * falloff, "sRGB") * 255.0)
    for k in range(0, HEIGHT, PATCH):
        code[k : k + FRAME, :] = FRAME_CODE
        code[k + PATCH - FRAME : k + PATCH, :] = FRAME_CODE
    for k in range(0, WIDTH, PATCH):
        code[:, k : k + FRAME] = FRAME_CODE
        code[:, k + PATCH - FRAME : k + PATCH] = FRAME_CODE
    return code.astype(np.uint8)


def main(out: Path) -> None:
    import OpenImageIO as oiio

    code = make_image()
    spec = oiio.ImageSpec(WIDTH, HEIGHT, 3, "uint8")
    output = oiio.ImageOutput.create(str(out))
    if output is None or not output.open(str(out), spec):
        raise SystemExit(f"{out}: cannot write ({oiio.geterror()})")
    output.write_image(code)
    output.close()
    print(f"wrote {out} ({WIDTH} x {HEIGHT}), mean code value {code.mean():.1f}")


if __name__ == "__main__":
    main(
        Path(sys.argv[1])
        if len(sys.argv) > 1
        else Path(__file__).parent / "examples" / "colorchecker.png"
    )
