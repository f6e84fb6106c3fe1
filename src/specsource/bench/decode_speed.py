"""Decode + linearise throughput against OpenImageIO's bare read of the same file.

:func:`benchmark_decoding` writes a 4K (3840 x 2160) 8-bit PNG with an Adobe RGB ICC
profile, a 4K half-float OpenEXR and a 1080p H.264 video into a folder and measures, for
each, megapixels per second of OpenImageIO's (or PyAV's) bare decode and of
:func:`~specsource.imaging.decode.read_image` +
:func:`~specsource.colourspace.linearisation.linearise`, in the same run.
``benchmarks/bench_decode.py`` prints the table.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.bench.timing import best_time

__all__ = ["benchmark_decoding"]


def _write(path: Path, pixels: npt.NDArray[Any], fmt: str, icc: bytes | None = None) -> Path:
    import OpenImageIO as oiio

    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise OSError(f"{path}: OpenImageIO cannot write this format: {oiio.geterror()}")
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    if icc is not None:
        spec.attribute(
            "ICCProfile", oiio.TypeDesc(f"uint8[{len(icc)}]"), np.frombuffer(icc, np.uint8)
        )
    out.open(str(path), spec)
    out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


def _video(path: Path, w: int, h: int, frames: int) -> Path:
    import av

    container = av.open(str(path), "w")
    st = container.add_stream("libx264", rate=24)
    st.width, st.height, st.pix_fmt = w, h, "yuv420p"
    st.options = {"preset": "ultrafast"}
    cc = st.codec_context
    cc.color_primaries, cc.color_trc, cc.colorspace, cc.color_range = 1, 1, 1, 1
    y, x = np.mgrid[0:h, 0:w]
    for i in range(frames):
        rgb = np.stack([(x + i) % 256, (y * 2) % 256, (x + y) % 256], axis=-1).astype(np.uint8)
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
        frame.pts = i
        for p in st.encode(frame):
            container.mux(p)
    for p in st.encode():
        container.mux(p)
    container.close()
    return path


def benchmark_decoding(folder: str | Path, repeat: int = 3) -> list[dict[str, Any]]:
    """Time bare decodes and ``read_image`` + ``linearise``; one row per file.

    Parameters
    ----------
    folder
        Where the three test files are written (about 60 MB).
    repeat
        Best of this many runs per measurement.

    Returns
    -------
    list of dict
        ``file``, ``megapixels``, ``bare_mpx_s`` (OpenImageIO ``read_image`` or PyAV
        ``to_ndarray``), ``specsource_mpx_s`` (decode + linearise) and ``ratio``.
    """
    import OpenImageIO as oiio

    from specsource.colourspace import icc
    from specsource.colourspace import spaces as sp
    from specsource.colourspace.linearisation import linearise
    from specsource.imaging.decode import read_image

    d = Path(folder)
    rng = np.random.default_rng(0)
    w, h = 3840, 2160
    adobe = sp.lookup_space("Adobe RGB (1998)")
    assert adobe is not None
    profile = icc.build_profile(adobe.primaries, adobe.white, adobe.transfer, description="Adobe")
    y, x = np.mgrid[0:h, 0:w]
    px = np.stack([x % 256, y % 256, (x // 16 + y // 16) % 256], axis=-1).astype(np.uint8)
    png = _write(d / "bench_4k.png", px, "uint8", profile)
    exr = _write(d / "bench_4k.exr", rng.random((h, w, 3), dtype=np.float32) * 4, "half")
    mov = _video(d / "bench_1080p.mp4", 1920, 1080, 6)

    def bare_oiio(path: Path) -> None:
        inp = oiio.ImageInput.open(str(path))
        if inp is None:
            raise OSError(f"{path}: OpenImageIO cannot read it: {oiio.geterror()}")
        inp.read_image(oiio.UNKNOWN)
        inp.close()

    def bare_av(path: Path) -> None:
        import av

        with av.open(str(path)) as c:
            for f in c.decode(video=0):
                f.to_ndarray(format="rgb24")
                break

    def ours(path: Path) -> None:
        linearise(read_image(path))

    rows = []
    for path, bare, mpx in ((png, bare_oiio, w * h / 1e6), (exr, bare_oiio, w * h / 1e6),
                            (mov, bare_av, 1920 * 1080 / 1e6)):  # fmt: skip
        t_bare = best_time(partial(bare, path), repeat)
        t_ours = best_time(partial(ours, path), repeat)
        rows.append({
            "file": path.name,
            "megapixels": round(mpx, 3),
            "bare_mpx_s": round(mpx / t_bare, 1),
            "specsource_mpx_s": round(mpx / t_ours, 1),
            "ratio": round(t_ours / t_bare, 2),
        })  # fmt: skip
    return rows
