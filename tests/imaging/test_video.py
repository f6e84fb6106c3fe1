"""Video frames through PyAV (videos encoded by the tests), animated GIF timing, frame ranges."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from specsource.errors import ImageError, OptionError
from specsource.imaging.decode import probe_image, read_image
from specsource.imaging.frames import frame_output_path, frame_range, parse_frame_range

av = pytest.importorskip("av")

FRAMES = 12
W, H = 64, 48


def _colour():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r'.*"Matplotlib" related API')
        import colour
    return colour


def _levels(i: int) -> np.ndarray:
    """R'G'B' code values (0-1) of frame ``i``: a flat colour that changes every frame."""
    return np.array([0.1 + 0.06 * i, 0.5, 0.25])


def _encode(path: Path, codec: str, pix_fmt: str, tags: tuple[int, int, int, int] | None,
            options: dict[str, str]) -> Path:  # fmt: skip
    from av.video.reformatter import ColorRange, Colorspace

    container = av.open(str(path), "w")
    stream = container.add_stream(codec, rate=24)
    stream.width, stream.height, stream.pix_fmt = W, H, pix_fmt
    stream.options = options
    matrix = Colorspace.ITU601
    if tags is not None:
        cc = stream.codec_context
        cc.color_primaries, cc.color_trc, cc.colorspace, cc.color_range = tags
        matrix = {1: Colorspace.ITU709, 9: Colorspace.BT2020}[tags[2]]
    for i in range(FRAMES):
        rgb = np.empty((H, W, 3), np.uint16)
        rgb[:] = np.round(_levels(i) * 65535).astype(np.uint16)
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb48le")
        frame = frame.reformat(
            format=pix_fmt, dst_colorspace=matrix, dst_color_range=ColorRange.MPEG
        )
        frame.pts = i
        for packet in stream.encode(frame):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    return path


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("video")
    return {
        "h264": _encode(d / "sdr.mp4", "libx264", "yuv420p", (1, 1, 1, 1),
                        {"qp": "0", "preset": "ultrafast"}),
        "untagged": _encode(d / "plain.mov", "libx264", "yuv420p", None,
                            {"qp": "0", "preset": "ultrafast"}),
        "hevc_pq": _encode(d / "hdr10.mov", "libx265", "yuv420p10le", (9, 16, 9, 1),
                           {"x265-params": "log-level=none:lossless=1"}),
    }  # fmt: skip


def test_probe_video(videos):
    info = probe_image(videos["hevc_pq"])
    assert (info.format, info.width, info.height, info.frames, info.bit_depth) == (
        "mov", W, H, FRAMES, 10)  # fmt: skip
    assert info.metadata["video:codec"] == "hevc"
    assert [info.metadata[f"video:{k}"] for k in ("color_primaries", "color_trc", "colorspace",
                                                   "color_range")] == [9, 16, 9, 1]  # fmt: skip


@pytest.mark.parametrize("index", [0, 5, FRAMES - 1])
def test_frame_by_index_8bit(videos, index):
    im = read_image(videos["h264"], frame=index)
    assert (im.frame, im.frames, im.pixels.dtype, im.bit_depth, im.channel_names) == (
        index, FRAMES, np.uint8, 8, ("R", "G", "B"))  # fmt: skip
    assert im.metadata["video:yuv_matrix"] == "BT.709"
    np.testing.assert_allclose(im.pixels.mean(axis=(0, 1)) / 255, _levels(index), atol=2.5 / 255)


def test_frame_by_time(videos):
    im = read_image(videos["h264"], time_s=0.25)  # frames at k/24 s: 0.25 s shows frame 6
    assert im.frame == 6 and im.metadata["video:time_s"] == pytest.approx(0.25)
    assert read_image(videos["h264"], time_s=0.26).frame == 6
    assert read_image(videos["h264"], time_s=0.0).frame == 0


def test_hevc_10bit_pq_decodes_with_the_stream_matrix(videos):
    im = read_image(videos["hevc_pq"], frame=7)
    assert im.pixels.dtype == np.uint16 and im.bit_depth == 10
    assert im.metadata["video:yuv_matrix"] == "BT.2020"
    assert im.metadata["video:yuv_range"] == "limited"
    np.testing.assert_allclose(im.pixels.mean(axis=(0, 1)) / 65535, _levels(7), atol=1.5e-3)


def test_hevc_pq_linearises_with_st2084(videos):
    from specsource.colourspace.linearisation import linearise

    im = read_image(videos["hevc_pq"], frame=3)
    lin = linearise(im, gamut="keep")
    d = lin.detection
    assert (d.rule, d.name, d.transfer) == ("video", "Rec.2100 PQ", "PQ (SMPTE ST 2084)")
    c = _colour()
    # the decoded code values, through colour-science's PQ EOTF and BT.2020 → sRGB
    nits = c.models.eotf_ST2084(im.pixels / 65535.0)
    expected = c.RGB_to_RGB(nits / 203.0, "ITU-R BT.2020", "sRGB", "Bradford")
    np.testing.assert_allclose(lin.rgb, expected, rtol=1e-5, atol=1e-5)
    # and close to the source colour
    source = c.RGB_to_RGB(c.models.eotf_ST2084(_levels(3)) / 203.0, "ITU-R BT.2020", "sRGB",
                          "Bradford")  # fmt: skip
    np.testing.assert_allclose(lin.rgb.mean(axis=(0, 1)), source, rtol=0.02, atol=0.01)


def test_untagged_video_assumes_rec709(videos):
    from specsource.colourspace.linearisation import linearise

    im = read_image(videos["untagged"], frame=2)
    # SD without a matrix tag: BT.601 (as encoded), limited range, both assumed and recorded
    assert im.metadata["video:yuv_matrix"] == "BT.601 (assumed)"
    assert im.metadata["video:yuv_range"] == "limited (assumed)"
    np.testing.assert_allclose(im.pixels.mean(axis=(0, 1)) / 255, _levels(2), atol=2.5 / 255)
    d = linearise(im).detection
    assert (d.rule, d.name, d.assumed) == ("assumed", "Rec.709", True)
    assert "video without colour tags: Rec.709 assumed" in d.details


def test_video_errors(videos, tmp_path):
    with pytest.raises(
        ImageError, match=r"frame 12 requested but the video has 12 frames \(0 to 11\)$"
    ):
        read_image(videos["h264"], frame=FRAMES)
    with pytest.raises(ImageError, match=r"time 9 s requested but the video lasts 0\.5 s$"):
        read_image(videos["h264"], time_s=9)
    with pytest.raises(OptionError, match=r"^--time: give --frame or --time, not both$"):
        read_image(videos["h264"], frame=2, time_s=0.1)
    with pytest.raises(OptionError, match=r"^--layer: "):
        read_image(videos["h264"], layer="diffuse")
    truncated = tmp_path / "cut.mp4"
    truncated.write_bytes(videos["h264"].read_bytes()[:300])
    with pytest.raises(ImageError) as info:
        read_image(truncated)
    assert "\n" not in str(info.value)


def test_video_pixel_budget(videos):
    with pytest.raises(ImageError, match=r"over the pixel budget of 100 pixels"):
        read_image(videos["h264"], max_pixels=100)


def test_frame_range_on_video(videos):
    assert frame_range(videos["h264"], "2:5") == [2, 3, 4]
    assert frame_range(videos["h264"], "-3:") == [9, 10, 11]
    assert frame_range(videos["h264"], "::4") == [0, 4, 8]
    assert frame_range(videos["h264"], "7") == [7]


# --------------------------------------------------------------------------- GIF, ranges, names


@pytest.fixture
def gif(tmp_path) -> Path:
    from PIL import Image as PILImage

    frames = [PILImage.fromarray(np.full((8, 8, 3), 40 * i, np.uint8)) for i in range(5)]
    path = tmp_path / "anim.gif"
    frames[0].save(path, save_all=True, append_images=frames[1:],
                   duration=[100, 200, 300, 400, 500], loop=0)  # fmt: skip
    return path


@pytest.mark.parametrize(("t", "frame"), [(0.0, 0), (0.099, 0), (0.1, 1), (0.55, 2), (1.4, 4)])
def test_gif_frame_by_time(gif, t, frame):
    im = read_image(gif, time_s=t)
    assert im.frame == frame and im.pixels[0, 0, 0] == 40 * frame


def test_gif_time_past_end_and_stills(gif, tmp_path):
    with pytest.raises(ImageError, match=r"time 2 s requested but the animation lasts 1\.5 s$"):
        read_image(gif, time_s=2)
    from PIL import Image as PILImage

    still = tmp_path / "s.png"
    PILImage.fromarray(np.zeros((2, 2, 3), np.uint8)).save(still)
    with pytest.raises(
        ImageError, match=r"frames have no timing \(not an animation\); use --frame$"
    ):
        read_image(still, time_s=0.5)
    assert frame_range(gif, "1:3") == [1, 2]


@pytest.mark.parametrize(
    ("spec", "expected"),
    [("0:3", [0, 1, 2]), (":2", [0, 1]), ("8:", [8, 9]), (":", list(range(10))),
     ("1:9:3", [1, 4, 7]), ("-1", [9]), (" 2 : 4 ", [2, 3])],
)  # fmt: skip
def test_parse_frame_range(spec, expected):
    assert parse_frame_range(spec, 10) == expected


@pytest.mark.parametrize(
    ("spec", "message"),
    [("a:b", "--frames: expected A:B (frames A to B-1, 0-based), A:B:STEP, A:, :B or N; got 'a:b'"),
     ("5:2", "--frames: '5:2' selects no frame; the file has 10 frames (0 to 9)"),
     ("1:5:0", "--frames: step must not be 0 in '1:5:0'"),
     ("12", "--frames: frame 12 is out of range; the file has 10 frames (0 to 9)")],
)  # fmt: skip
def test_parse_frame_range_errors(spec, message):
    with pytest.raises(OptionError) as info:
        parse_frame_range(spec, 10)
    assert str(info.value) == message


def test_frame_output_path():
    assert frame_output_path("out.sdf", 7, 100) == Path("out_0007.sdf")
    assert frame_output_path("dir/out.sdf", 12345, 20000) == Path("dir/out_12345.sdf")
    assert frame_output_path("shot_%03d.txt", 7, 10) == Path("shot_007.txt")
    assert frame_output_path("o_{frame:05d}.npy", 7, 10) == Path("o_00007.npy")
    assert frame_output_path("noext", 1, 2) == Path("noext_0001")


def test_info_on_hdr10_video(videos):
    from specsource.report.image import INFO_KEYS, image_info

    info = image_info(videos["hevc_pq"], time_s=0.1)
    assert list(info)[: len(INFO_KEYS)] == list(INFO_KEYS)
    assert (info["format"], info["frames"], info["frame"], info["bit_depth"]) == ("mov", 12, 2, 10)
    assert (info["colourspace"], info["rule"], info["transfer"]) == (
        "Rec.2100 PQ",
        "video",
        "PQ (SMPTE ST 2084)",
    )
    assert info["white_luminance_cd_m2"] == 203.0
    assert info["video"]["codec"] == "hevc" and info["video"]["tags"] == [9, 16, 9, 1]
