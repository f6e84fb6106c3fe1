"""read_image / probe_image on bad input: every failure is a one-line ImageError naming the file."""

from __future__ import annotations

import io
import os
import resource
import struct
import time
import tracemalloc
import zlib

import numpy as np
import pytest
from PIL import Image as PILImage

from specsource.errors import ImageError
from specsource.imaging import probe_image, read_image

NOT_READABLE = "not a readable image (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR): "


def _error(path, **kwargs) -> str:
    """The message of the ImageError that read_image raises; checks its form."""
    with pytest.raises(ImageError) as info:
        read_image(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message
    assert message.startswith(f"{path}: ")
    assert info.value.path == str(path)
    return message[len(f"{path}: ") :]


def _random_png_bytes(size: int = 96) -> bytes:
    rng = np.random.default_rng(11)
    buf = io.BytesIO()
    PILImage.fromarray(rng.integers(0, 256, (size, size, 3), dtype=np.uint8)).save(buf, "PNG")
    return buf.getvalue()


def _random_jpeg_bytes(size: int = 128) -> bytes:
    rng = np.random.default_rng(12)
    buf = io.BytesIO()
    PILImage.fromarray(rng.integers(0, 256, (size, size, 3), dtype=np.uint8)).save(buf, "JPEG")
    return buf.getvalue()


# --------------------------------------------------------------------------- not files


def test_missing_file(tmp_path):
    assert _error(tmp_path / "nope.png") == "no such file; expected an image file"


def test_directory(tmp_path):
    d = tmp_path / "looks_like.png"
    d.mkdir()
    assert _error(d) == "is a directory; expected an image file"
    with pytest.raises(ImageError, match=r"is a directory; expected an image file$"):
        probe_image(d)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a non-root POSIX user")
def test_unreadable_file(tmp_path):
    path = tmp_path / "secret.png"
    path.write_bytes(_random_png_bytes())
    path.chmod(0)
    try:
        assert _error(path) == "cannot read the file: Permission denied"
    finally:
        path.chmod(0o600)


@pytest.mark.parametrize("suffix", ["png", "jpg", "tif", "exr", "bmp", "gif", "hdr", "xyz"])
def test_zero_byte_file(tmp_path, suffix):
    path = tmp_path / f"empty.{suffix}"
    path.write_bytes(b"")
    expected = "empty file (0 bytes); expected an image (PNG, JPEG, BMP, GIF, TIFF, HDR, EXR)"
    assert _error(path) == expected
    with pytest.raises(ImageError, match=r"empty file \(0 bytes\)"):
        probe_image(path)


def test_unreadable_file_simulated(tmp_path, monkeypatch):
    from specsource.imaging import _checks

    path = tmp_path / "secret.png"
    path.write_bytes(_random_png_bytes())

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(_checks, "open", denied, raising=False)
    assert _error(path) == "cannot read the file: Permission denied"


# --------------------------------------------------------------------------- not images


def test_random_bytes_named_png(tmp_path):
    path = tmp_path / "noise.png"
    path.write_bytes(np.random.default_rng(1).integers(0, 256, 2000, dtype=np.uint8).tobytes())
    assert _error(path) == NOT_READABLE + "Not a PNG file"


def test_text_named_png(tmp_path):
    path = tmp_path / "notes.png"
    path.write_text("hello\nthis is not an image\n")
    assert _error(path) == NOT_READABLE + "Not a PNG file"
    with pytest.raises(ImageError, match=r"Not a PNG file$"):
        probe_image(path)


@pytest.mark.parametrize(
    ("suffix", "reason"),
    [
        ("jpg", "the file is not a JPEG file, magic number doesn't match"),
        ("tif", "Could not open file: Not a TIFF or MDI file, bad magic number"),
        ("exr", "EXR Error: EXR_ERR_FILE_BAD_HEADER File is not an OpenEXR file"),
        ("gif", "Data is not in GIF format"),
    ],
)
def test_random_bytes_other_suffixes(tmp_path, suffix, reason):
    path = tmp_path / f"noise.{suffix}"
    path.write_bytes(np.random.default_rng(1).integers(0, 256, 2000, dtype=np.uint8).tobytes())
    assert _error(path).startswith(NOT_READABLE + reason)


def test_unknown_suffix(tmp_path):
    path = tmp_path / "data.xyz"
    path.write_text("some text\n")
    assert _error(path) == NOT_READABLE + (
        "OpenImageIO could not find a format reader. "
        "Is it a file format that OpenImageIO doesn't know about?"
    )


def test_null_reader_refused(tmp_path):
    """OpenImageIO's 'null' reader makes a blank 1024x1024 image out of any *.null file."""
    path = tmp_path / "x.null"
    path.write_bytes(b"whatever")
    assert _error(path) == NOT_READABLE + (
        "OpenImageIO's 'null' reader (a blank image, whatever the file holds) is refused"
    )


@pytest.mark.parametrize("suffix", ["mov", "mp4"])
def test_corrupt_video_is_one_line_error(tmp_path, suffix):
    path = tmp_path / f"clip.{suffix}"
    path.write_bytes(b"\x00\x00\x00\x18ftypqt  " + bytes(64))
    message = _error(path)
    assert message.startswith("not a readable video: ")
    assert "\n" not in message


# --------------------------------------------------------------------------- truncated data


def test_truncated_png(tmp_path):
    data = _random_png_bytes()
    path = tmp_path / "half.png"
    path.write_bytes(data[: len(data) // 2])
    message = _error(path)
    assert message.startswith("corrupt or truncated image data (png): ")
    assert "hit end of file" in message


def test_truncated_png_header(tmp_path):
    data = _random_png_bytes()
    path = tmp_path / "head.png"
    path.write_bytes(data[:20])  # signature and part of IHDR
    assert _error(path).startswith(NOT_READABLE)


def test_truncated_jpeg_premature_end(tmp_path):
    data = _random_jpeg_bytes()
    path = tmp_path / "half.jpg"
    path.write_bytes(data[: len(data) // 2])
    assert _error(path) == (
        "corrupt or truncated image data (jpeg): JPEG error: Premature end of JPEG file"
    )


def test_truncated_exr(tmp_path, write_oiio):
    rng = np.random.default_rng(2)
    path = write_oiio(tmp_path / "a.exr", rng.random((64, 64, 3), dtype=np.float32), "float")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    assert _error(path).startswith("corrupt or truncated image data (openexr): ")


# --------------------------------------------------------------------------- budgets


def test_png_header_claiming_100000_squared(tmp_path, png_bytes):
    """A 100000 x 100000 IHDR in a tiny file is refused from the header alone."""
    path = tmp_path / "bomb.png"
    path.write_bytes(png_bytes(100_000, 100_000, zlib.compress(bytes(1000))))
    peak_rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        message = _error(path)
        elapsed = time.perf_counter() - t0
        _, traced_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert message.startswith(
        "image is over the pixel budget (max_pixels=268435456, max_bytes=4294967296); "
        "refused before decoding: Uncompressed image size 28610.2 MB exceeds the 8192 MB limit."
    )
    assert "100000x100000" in message
    assert elapsed < 2.0
    assert traced_peak < 10 * 2**20  # no numpy array was allocated
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_rss_kb < 200 * 1024


def test_zlib_bomb_refused_by_pixel_budget(tmp_path, png_bytes):
    """A real 17000 x 17000 grey PNG of zeros (~0.3 MB): within OIIO's limits, over ours."""
    side = 17_000
    z = zlib.compressobj(9)
    row = bytes(side + 1)  # filter byte + zeros
    idat = b"".join(z.compress(row * 1000) for _ in range(side // 1000)) + z.flush()
    path = tmp_path / "zeros.png"
    path.write_bytes(png_bytes(side, side, idat, colour_type=0))
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        message = _error(path)
        elapsed = time.perf_counter() - t0
        _, traced_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert message == (
        "image is 17000x17000 = 289000000 pixels, over the pixel budget of 268435456 pixels "
        "(max_pixels); refused before decoding"
    )
    assert elapsed < 2.0
    assert traced_peak < 10 * 2**20
    info = probe_image(path)  # the header alone is fine to look at
    assert (info.width, info.height, info.channel_names) == (side, side, ("Y",))


def _gif_screen(width: int, height: int, padding: int) -> bytes:
    """A GIF with a width x height logical screen, one 1x1 frame and a padding comment."""
    gif = b"GIF89a" + struct.pack("<HHBBB", width, height, 0x80, 0, 0) + b"\0\0\0\xff\xff\xff"
    gif += b"\x21\xfe" + (b"\xff" + b"x" * 255) * (padding // 256) + b"\x00"
    gif += b"\x2c" + struct.pack("<HHHHB", 0, 0, 1, 1, 0) + b"\x02\x02\x44\x01\x00\x3b"
    return gif


def test_gif_screen_refused_before_opening(tmp_path):
    """OIIO allocates a GIF's canvas in open(); a 4 MB file claiming 20000 x 20000 would
    cost 1.5 GB there, so the screen size is checked from the file's first bytes."""
    path = tmp_path / "screen.gif"
    path.write_bytes(_gif_screen(20_000, 20_000, 4_000_000))
    peak_rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    expected = (
        "image is 20000x20000 = 400000000 pixels, over the pixel budget of 268435456 pixels "
        "(max_pixels); refused before decoding"
    )
    assert _error(path) == expected
    with pytest.raises(ImageError) as info:
        probe_image(path)
    assert str(info.value) == f"{path}: {expected}"
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_rss_kb < 500 * 1024


def test_small_gif_screen_reads(tmp_path):
    path = tmp_path / "small.gif"
    path.write_bytes(_gif_screen(40, 30, 1000))
    im = read_image(path)
    assert (im.width, im.height, im.channel_names) == (40, 30, ("R", "G", "B", "A"))
    assert _error(path, max_bytes=40 * 30 * 4 - 1).startswith("image is 40x30 with 4 channels")


def test_max_pixels_refuses_a_good_image(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.png", gradient)
    assert _error(path, max_pixels=3000) == (
        "image is 64x48 = 3072 pixels, over the pixel budget of 3000 pixels (max_pixels); "
        "refused before decoding"
    )
    assert read_image(path, max_pixels=3072).pixels.shape == (48, 64, 3)


def test_max_bytes_refuses_a_good_image(tmp_path, write_oiio, gradient):
    path = write_oiio(tmp_path / "a.exr", gradient.astype(np.float32), "half")
    # half is decoded to float32: 64 * 48 * 3 * 4 bytes
    assert _error(path, max_bytes=36863) == (
        "image is 64x48 with 3 channels = 36864 bytes decoded, over the memory budget of "
        "36863 bytes (max_bytes); refused before decoding"
    )
    assert read_image(path, max_bytes=36864).pixels.dtype == np.float32


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"frame": -1}, "frame -1 requested; expected a frame index of 0 or more"),
        ({"frame": 1.5}, "frame must be an integer, got 1.5"),
        ({"max_pixels": 0}, "max_pixels must be at least 1, got 0"),
        ({"max_bytes": "big"}, "max_bytes must be an integer, got 'big'"),
    ],
)
def test_bad_arguments(tmp_path, write_oiio, gradient, kwargs, expected):
    path = write_oiio(tmp_path / "a.png", gradient)
    assert _error(path, **kwargs) == expected


# --------------------------------------------------------------------------- OIIO misbehaving


class _FakeInput:
    """Wraps a real ImageInput; replaces read_image and what geterror says after it."""

    def __init__(self, real, read_image, error_after_read: str) -> None:
        self._real = real
        self._read_image = read_image
        self._error_after_read = error_after_read
        self._error = ""

    def read_image(self, *args):
        self._error = self._error_after_read
        return self._read_image(*args)

    def geterror(self, clear: bool = True) -> str:
        error, real = self._error, self._real.geterror(clear)
        if clear:
            self._error = ""
        return error or real

    def __getattr__(self, name):
        return getattr(self._real, name)


def _patch_open(monkeypatch, read_image, error_after_read: str = "") -> None:
    import OpenImageIO as oiio

    real_class = oiio.ImageInput

    class FakeImageInput:
        @staticmethod
        def open(*args):
            real = real_class.open(*args)
            return None if real is None else _FakeInput(real, read_image, error_after_read)

    monkeypatch.setattr(oiio, "ImageInput", FakeImageInput)


def test_read_returning_none_without_message(tmp_path, write_oiio, gradient, monkeypatch):
    path = write_oiio(tmp_path / "a.tif", gradient)
    _patch_open(monkeypatch, lambda *args: None)
    assert _error(path) == (
        "corrupt or truncated image data (tiff): the decoder stopped without saying why"
    )


def test_read_with_error_after_success(tmp_path, write_oiio, gradient, monkeypatch):
    """Pixels plus an error message means partial data: rejected, message on one line."""
    path = write_oiio(tmp_path / "a.tif", gradient)
    _patch_open(
        monkeypatch,
        lambda *args: np.zeros((48, 64, 3), np.uint8),
        "Some scanline chunks were\nmissing or corrupted",
    )
    assert _error(path) == (
        "corrupt or truncated image data (tiff): Some scanline chunks were missing or corrupted"
    )


def test_memory_error_while_reading(tmp_path, write_oiio, gradient, monkeypatch):
    path = write_oiio(tmp_path / "a.png", gradient)

    def read(*args):
        raise MemoryError("std::bad_alloc")

    _patch_open(monkeypatch, read)
    assert _error(path) == (
        "out of memory decoding a 64x48 image with 3 channels; "
        "lower max_pixels/max_bytes or free memory"
    )


def test_undecodable_global_error_message(tmp_path, monkeypatch):
    import OpenImageIO as oiio

    def geterror(clear: bool = True) -> str:
        raise UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte")

    monkeypatch.setattr(oiio, "geterror", geterror)
    path = tmp_path / "noise.png"
    path.write_bytes(b"\x01\x02\x03 not an image")
    assert _error(path) == NOT_READABLE + "(undecodable error message: invalid start byte)"


def test_open_failure_without_message(tmp_path, monkeypatch):
    import OpenImageIO as oiio

    monkeypatch.setattr(oiio, "geterror", lambda clear=True: "")
    path = tmp_path / "noise.png"
    path.write_bytes(b"\x01\x02\x03 not an image")
    assert _error(path) == NOT_READABLE + "no decoder recognises its contents"


def test_multi_line_oiio_messages_are_collapsed(tmp_path):
    data = _random_png_bytes()
    path = tmp_path / "cut.png"
    path.write_bytes(data[:40])
    message = _error(path)  # libpng's messages span lines; ours do not
    assert "  " not in message
