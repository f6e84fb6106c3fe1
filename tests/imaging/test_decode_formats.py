"""read_image / probe_image on good files: round trips, orientation, metadata."""

from __future__ import annotations

import io
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage
from PIL import ImageCms

from specsource.errors import ImageError, SpecsourceWarning
from specsource.imaging import DEFAULT_MAX_PIXELS, Image, ImageInfo, probe_image, read_image

# --------------------------------------------------------------------------- round trips


def test_png_8bit_exact(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.png", gradient)
    im = read_image(path)
    assert isinstance(im, Image)
    assert im.path == str(path)
    assert im.format == "png"
    assert im.pixels.dtype == np.uint8
    assert im.pixels.shape == (48, 64, 3)
    assert im.channel_names == ("R", "G", "B")
    assert (im.bit_depth, im.is_float, im.frames, im.frame) == (8, False, 1, 0)
    np.testing.assert_array_equal(im.pixels, gradient)


def test_png_16bit_exact(tmp_path, write_oiio, gradient):
    values = gradient.astype(np.uint16) * 257 + np.arange(64, dtype=np.uint16)[None, :, None]
    path = write_oiio(tmp_path / "a16.png", values)
    im = read_image(path)
    assert im.pixels.dtype == np.uint16
    assert (im.bit_depth, im.is_float) == (16, False)
    np.testing.assert_array_equal(im.pixels, values)


def test_jpeg_within_a_few_code_values(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.jpg", gradient, Compression="jpeg:98")
    im = read_image(path)
    assert im.format == "jpeg"
    assert im.pixels.dtype == np.uint8
    diff = np.abs(im.pixels.astype(int) - gradient.astype(int))
    assert diff.max() <= 8
    assert diff.mean() < 2


def test_bmp_exact(tmp_path, write_oiio, gradient):
    im = read_image(write_oiio(tmp_path / "a.bmp", gradient))
    assert im.format == "bmp"
    np.testing.assert_array_equal(im.pixels, gradient)


PALETTE = [(255, 0, 0), (0, 200, 0), (10, 20, 250), (255, 255, 255), (17, 34, 51)]


def test_gif_palette_expanded_to_exact_rgb(tmp_path):
    rng = np.random.default_rng(3)
    index = rng.integers(0, len(PALETTE), (20, 30)).astype(np.uint8)
    pil = PILImage.fromarray(index, "P")
    pil.putpalette([c for rgb in PALETTE for c in rgb])
    path = tmp_path / "p.gif"
    pil.save(path, optimize=False)
    im = read_image(path)
    assert im.format == "gif"
    assert im.channel_names == ("R", "G", "B", "A")
    assert im.pixels.dtype == np.uint8
    expected = np.array(PALETTE, dtype=np.uint8)[index]
    np.testing.assert_array_equal(im.colour_channels(), expected)
    np.testing.assert_array_equal(im.pixels[..., 3], 255)


def _animated_gif(path, colours=((255, 0, 0), (0, 255, 0), (0, 0, 255))):
    frames = []
    for colour in colours:
        frame = np.full((16, 20, 3), 255, np.uint8)
        frame[:, :10] = colour  # left half changes, right half stays white
        frames.append(PILImage.fromarray(frame))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)
    return path


def test_animated_gif_frames(tmp_path):
    path = _animated_gif(tmp_path / "anim.gif")
    first = read_image(path)
    assert first.frames == 3
    assert first.frame == 0
    np.testing.assert_array_equal(first.pixels[0, 0, :3], [255, 0, 0])
    third = read_image(path, frame=2)
    assert (third.frames, third.frame) == (3, 2)
    np.testing.assert_array_equal(
        third.pixels[:, :10, :3], np.broadcast_to([0, 0, 255], (16, 10, 3))
    )
    np.testing.assert_array_equal(third.pixels[:, 10:, :3], 255)
    assert probe_image(path).frames == 3


def test_animated_gif_frame_out_of_range(tmp_path):
    path = _animated_gif(tmp_path / "anim.gif")
    with pytest.raises(ImageError) as info:
        read_image(path, frame=5)
    assert str(info.value) == f"{path}: frame 5 requested but the file has 3 frames (0 to 2)"


def test_single_image_frame_out_of_range(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.png", gradient)
    with pytest.raises(ImageError, match=r"frame 1 requested but the file has 1 frame \(0 to 0\)$"):
        read_image(path, frame=1)


def test_gif_with_unreadable_later_frame_warns(tmp_path):
    good = _animated_gif(tmp_path / "anim.gif").read_bytes()
    # Cut the file inside the third frame's image data: frames 0 and 1 stay readable.
    third = good.rfind(b"\x2c\x00\x00")  # last image descriptor
    path = tmp_path / "cut.gif"
    path.write_bytes(good[: third + 14])
    with pytest.warns(SpecsourceWarning, match=r"counted 2 frames; the next one is unreadable: "):
        im = read_image(path)
    assert im.frames == 2
    with pytest.raises(ImageError) as info:
        read_image(path, frame=2)
    assert str(info.value).startswith(
        f"{path}: frame 2 requested but the file has 2 frames (0 to 1); frame 2 is unreadable: "
    )


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "float"])
def test_tiff_round_trip(tmp_path, write_oiio, gradient, dtype):
    if dtype == "uint8":
        values = gradient
    elif dtype == "uint16":
        values = gradient.astype(np.uint16) * 257 + 1
    else:
        values = (gradient.astype(np.float32) - 20.0) / 37.0  # negative and > 1 values too
    im = read_image(write_oiio(tmp_path / "a.tif", values))
    assert im.format == "tiff"
    assert im.pixels.dtype == (np.float32 if dtype == "float" else values.dtype)
    assert im.bit_depth == {"uint8": 8, "uint16": 16, "float": 32}[dtype]
    assert im.is_float == (dtype == "float")
    np.testing.assert_array_equal(im.pixels, values)


def test_tiff_half_widened_to_float32(tmp_path, write_oiio, gradient):
    values = gradient.astype(np.float32) / 64.0  # exact in half
    path = write_oiio(tmp_path / "h.tif", values, "half", **{"tiff:half": 1})
    im = read_image(path)
    assert im.pixels.dtype == np.float32
    assert (im.bit_depth, im.is_float) == (16, True)
    assert im.metadata["specsource:stored_type"] == "half"
    np.testing.assert_array_equal(im.pixels, values)


def test_radiance_hdr_within_rgbe_precision(tmp_path, write_oiio):
    rng = np.random.default_rng(5)
    values = rng.uniform(0.01, 10.0, (12, 16, 3)).astype(np.float32)
    im = read_image(write_oiio(tmp_path / "a.hdr", values))
    assert im.format == "hdr"
    assert im.pixels.dtype == np.float32
    assert im.is_float
    # RGBE shares one exponent and keeps 8 mantissa bits: error below max(rgb) / 128.
    tol = values.max(axis=2, keepdims=True) / 128.0
    assert np.all(np.abs(im.pixels - values) <= tol)


@pytest.mark.parametrize(("fmt", "bits"), [("half", 16), ("float", 32)])
def test_exr_round_trip(tmp_path, write_oiio, fmt, bits):
    rng = np.random.default_rng(7)
    values = rng.uniform(-2.0, 50.0, (10, 14, 4)).astype(np.float32)
    if fmt == "half":
        values = values.astype(np.float16).astype(np.float32)
    im = read_image(write_oiio(tmp_path / "a.exr", values, fmt))
    assert im.format == "openexr"
    assert im.pixels.dtype == np.float32
    assert (im.bit_depth, im.is_float) == (bits, True)
    assert im.channel_names == ("R", "G", "B", "A")
    np.testing.assert_array_equal(im.pixels, values)


def test_grey_png_is_one_channel_y(tmp_path, gradient):
    path = tmp_path / "g.png"
    PILImage.fromarray(gradient[..., 0], "L").save(path)
    im = read_image(path)
    assert im.channel_names == ("Y",)
    assert im.pixels.shape == (48, 64, 1)
    np.testing.assert_array_equal(im.pixels[..., 0], gradient[..., 0])
    np.testing.assert_array_equal(im.colour_channels(), np.repeat(gradient[..., :1], 3, axis=2))


def test_grey_alpha_png(tmp_path, gradient):
    path = tmp_path / "ga.png"
    PILImage.fromarray(gradient[..., :2], "LA").save(path)
    im = read_image(path)
    assert im.channel_names == ("Y", "A")
    np.testing.assert_array_equal(im.pixels, gradient[..., :2])


def test_rgba_png_alpha_exact_and_not_premultiplied(tmp_path, gradient):
    alpha = np.broadcast_to(np.arange(64, dtype=np.uint8)[None, :, None] * 4, (48, 64, 1))
    rgba = np.concatenate([gradient, alpha], axis=2)
    rgba[0, 0, 3] = 0  # a fully transparent pixel keeps its colour
    path = tmp_path / "rgba.png"
    PILImage.fromarray(rgba, "RGBA").save(path)
    im = read_image(path)
    assert im.channel_names == ("R", "G", "B", "A")
    assert im.alpha_index == 3
    np.testing.assert_array_equal(im.pixels, rgba)
    assert im.metadata["oiio:UnassociatedAlpha"] == 1


def test_pathlike_and_str_paths(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.png", gradient)
    np.testing.assert_array_equal(read_image(str(path)).pixels, read_image(path).pixels)


def test_format_detected_from_content_not_suffix(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.jpg", gradient)
    renamed = tmp_path / "really_a_jpeg.png"
    renamed.write_bytes(path.read_bytes())
    assert read_image(renamed).format == "jpeg"


# --------------------------------------------------------------------------- orientation

H, W = 12, 18
TOP_LEFT = (250, 20, 10)
BOTTOM_RIGHT = (10, 240, 30)


def _marked() -> np.ndarray:
    """Black, with a 4 x 4 block of TOP_LEFT at (0, 0) and BOTTOM_RIGHT at the far corner."""
    a = np.zeros((H, W, 3), np.uint8)
    a[:4, :4] = TOP_LEFT
    a[-4:, -4:] = BOTTOM_RIGHT
    return a


def _check_marked(pixels: np.ndarray, tol: float) -> None:
    rgb = pixels[..., :3].astype(np.float64)
    np.testing.assert_allclose(rgb[0, 0], TOP_LEFT, atol=tol)
    np.testing.assert_allclose(rgb[-1, -1], BOTTOM_RIGHT, atol=tol)
    np.testing.assert_allclose(rgb[0, -1], 0, atol=tol)
    np.testing.assert_allclose(rgb[-1, 0], 0, atol=tol)


@pytest.mark.parametrize(
    ("suffix", "tol"), [("png", 0), ("jpg", 12), ("bmp", 0), ("gif", 0), ("tif", 0)]
)
def test_orientation_pillow_written(tmp_path, suffix, tol):
    """Pillow (an independent writer) puts the first row at the top of the file."""
    path = tmp_path / f"m.{suffix}"
    kwargs = {"quality": 98, "subsampling": 0} if suffix == "jpg" else {}
    PILImage.fromarray(_marked()).save(path, **kwargs)
    _check_marked(read_image(path).pixels, tol)


def test_orientation_exr_written_by_openexr(tmp_path):
    import OpenEXR

    rgb = _marked().astype(np.float32) / 255.0
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    path = tmp_path / "m.exr"
    OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb)}).write(str(path))
    _check_marked(read_image(path).pixels * 255.0, 1e-3)


def test_orientation_hdr_hand_made(tmp_path):
    """A flat (uncompressed) RGBE file in the standard ``-Y H +X W`` order: row 0 is the top."""

    def rgbe(c: tuple[int, int, int]) -> bytes:
        if max(c) == 0:
            return b"\0\0\0\0"
        # value v = m / 256 * 2**(e - 128); with e = 128 + 1 - 1 = 128: v = m / 256.
        return bytes([c[0], c[1], c[2], 128])

    rows = b"".join(b"".join(rgbe(tuple(px)) for px in row) for row in _marked())
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {H} +X {W}\n".encode()
    path = tmp_path / "m.hdr"
    path.write_bytes(header + rows)
    im = read_image(path)
    _check_marked(im.pixels * 256.0, 1.0)


def test_orientation_pfm_written_by_pillow(tmp_path):
    """PFM stores rows bottom-up; read_image returns them top-down."""
    grey = np.zeros((H, W), np.float32)
    grey[0, 0] = 1.0
    path = tmp_path / "m.pfm"
    PILImage.fromarray(grey, "F").save(path)
    im = read_image(path)
    assert im.channel_names == ("Y",)
    assert im.pixels[0, 0, 0] == 1.0
    assert im.pixels[-1, 0, 0] == 0.0


def test_exif_orientation_is_recorded_not_applied(tmp_path):
    pil = PILImage.fromarray(_marked())
    exif = pil.getexif()
    exif[0x0112] = 6  # "rotate 90 CW to display"
    path = tmp_path / "rot.jpg"
    pil.save(path, exif=exif.tobytes(), quality=98, subsampling=0)
    im = read_image(path)
    assert im.metadata["Orientation"] == 6
    assert im.pixels.shape[:2] == (H, W)
    _check_marked(im.pixels, 12)


# --------------------------------------------------------------------------- metadata


def _png_with_chunk(kind: bytes, data: bytes) -> bytes:
    buf = io.BytesIO()
    PILImage.new("RGB", (4, 3), (1, 2, 3)).save(buf, "PNG")
    raw = buf.getvalue()
    chunk = struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return raw[:33] + chunk + raw[33:]  # right after IHDR


def test_metadata_icc_profile_bytes(tmp_path):
    icc = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes()
    path = tmp_path / "icc.png"
    PILImage.new("RGB", (4, 3), (9, 8, 7)).save(path, icc_profile=icc)
    meta = read_image(path).metadata
    assert isinstance(meta["ICCProfile"], bytes)
    assert meta["ICCProfile"] == icc
    assert meta["ICCProfile:color_space"] == "RGB"


def test_metadata_png_gamma_and_cicp(tmp_path):
    gama = tmp_path / "gama.png"
    gama.write_bytes(_png_with_chunk(b"gAMA", struct.pack(">I", 45455)))
    meta = read_image(gama).metadata
    assert meta["oiio:Gamma"] == pytest.approx(2.2, abs=1e-4)
    assert meta["oiio:ColorSpace"] == "g22_rec709_scene"
    cicp = tmp_path / "cicp.png"
    cicp.write_bytes(_png_with_chunk(b"cICP", bytes([9, 16, 0, 1])))
    meta = read_image(cicp).metadata
    assert meta["CICP"] == (9, 16, 0, 1)
    assert meta["oiio:ColorSpace"] == "pq_rec2020_display"


def test_metadata_exr_chromaticities(tmp_path, write_oiio):
    import OpenImageIO as oiio

    chroma = (0.713, 0.293, 0.165, 0.83, 0.128, 0.044, 0.32168, 0.33767)
    path = tmp_path / "c.exr"
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(4, 3, 3, "half")
    spec.attribute("chromaticities", oiio.TypeDesc("float[8]"), chroma)
    spec.attribute("oiio:ColorSpace", "lin_ap1_scene")
    assert out.open(str(path), spec)
    assert out.write_image(np.ones((3, 4, 3), np.float32))
    out.close()
    meta = read_image(path).metadata
    assert meta["chromaticities"] == pytest.approx(chroma, abs=1e-6)
    assert meta["colorInteropID"] == "lin_ap1_scene"
    assert list(meta)[:3] == ["oiio:ColorSpace", "chromaticities", "colorInteropID"]


def test_metadata_undecodable_text_becomes_replacement_characters(tmp_path):
    path = tmp_path / "u.tif"
    PILImage.new("RGB", (4, 4), (10, 20, 30)).save(path, tiffinfo={270: "cafe-XYZ"})
    path.write_bytes(path.read_bytes().replace(b"cafe-XYZ", b"caf\xe9\xff\xfeYZ"))
    meta = read_image(path).metadata
    assert meta["ImageDescription"] == "caf\ufffd\ufffd\ufffdYZ"
    meta["ImageDescription"].encode("utf-8")  # printable, writable


# --------------------------------------------------------------------------- probe


def test_probe_image_header_only(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.exr", gradient.astype(np.float32) / 255, "half")
    info = probe_image(path)
    assert isinstance(info, ImageInfo)
    assert info == ImageInfo(
        path=str(path),
        format="openexr",
        width=64,
        height=48,
        channels=3,
        channel_names=("R", "G", "B"),
        bit_depth=16,
        is_float=True,
        frames=1,
    )
    assert info.metadata["compression"]


def test_probe_image_multipage_tiff(tmp_path, gradient):
    path = tmp_path / "pages.tif"
    pages = [PILImage.fromarray(gradient), PILImage.fromarray(gradient[::-1].copy())]
    pages[0].save(path, save_all=True, append_images=pages[1:])
    info = probe_image(path)
    assert (info.format, info.frames, info.bit_depth, info.is_float) == ("tiff", 2, 8, False)
    np.testing.assert_array_equal(read_image(path, frame=1).pixels, gradient[::-1])


def test_probe_matches_read(tmp_path, gradient):
    path = tmp_path / "ga.png"
    PILImage.fromarray(np.stack([gradient[..., 0], gradient[..., 1]], 2), "LA").save(path)
    info, im = probe_image(path), read_image(path)
    assert (info.width, info.height, info.channels) == (im.width, im.height, im.channels)
    assert info.channel_names == im.channel_names
    assert (info.bit_depth, info.is_float, info.frames) == (im.bit_depth, im.is_float, im.frames)


# --------------------------------------------------------------------------- process state


def test_no_oiio_error_leaks_into_the_next_read(tmp_path, write_oiio, gradient):
    import OpenImageIO as oiio

    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png at all")
    good = write_oiio(tmp_path / "good.png", gradient)
    with pytest.raises(ImageError):
        read_image(bad)
    assert oiio.geterror() == ""
    np.testing.assert_array_equal(read_image(good).pixels, gradient)
    assert oiio.geterror() == ""


def test_oiio_size_limit_restored(tmp_path, write_oiio, gradient):
    import OpenImageIO as oiio

    before = oiio.get_int_attribute("limits:imagesize_MB")
    read_image(write_oiio(tmp_path / "a.png", gradient), max_bytes=10**6)
    assert oiio.get_int_attribute("limits:imagesize_MB") == before


def test_concurrent_reads(tmp_path, write_oiio, gradient):
    from concurrent.futures import ThreadPoolExecutor

    import OpenImageIO as oiio

    before = oiio.get_int_attribute("limits:imagesize_MB")
    good = write_oiio(tmp_path / "a.tif", gradient)
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"nope")

    def one(i: int) -> str:
        try:
            read_image(bad if i % 3 == 0 else good, max_bytes=10**6 + i)
        except ImageError as exc:
            return str(exc)
        return "ok"

    with ThreadPoolExecutor(8) as pool:
        results = list(pool.map(one, range(48)))
    assert results.count("ok") == 32
    assert all(r == "ok" or r.endswith("Not a PNG file") for r in results)
    assert oiio.get_int_attribute("limits:imagesize_MB") == before


def test_default_budget():
    assert DEFAULT_MAX_PIXELS == 16384 * 16384


def test_import_does_not_load_openimageio():
    import specsource.imaging

    src = Path(specsource.imaging.__file__).resolve().parents[2]
    code = "import sys, specsource.imaging; assert 'OpenImageIO' not in sys.modules"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]),
    }
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
