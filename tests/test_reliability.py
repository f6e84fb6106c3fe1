"""The promises of docs/reliability.md: signals, refusals, one-line messages, warnings.

Signals and memory limits are tested on a real ``python -m specsource`` subprocess; the
messages in-process through :func:`specsource.cli.main.main` (the ``cli`` fixture).
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from specsource.cli.main import MAX_MESSAGE
from specsource.config import MAX_CHUNK_RAYS, MAX_SEED, build_config, load_toml
from specsource.errors import ImageError, OptionError
from specsource.imaging import _checks
from specsource.options import OPTIONS
from specsource.sampling.options import MAX_RAYS, MAX_RAYS_PER_PIXEL

SRC = str(Path(__file__).resolve().parents[1] / "src")


def write_image(path: Path, pixels: np.ndarray, **attributes: object) -> Path:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, "float" if pixels.dtype.kind == "f" else "uint8")
    for key, value in attributes.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


def specsource_process(*args: object, prefix: tuple[str, ...] = ()) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen(
        [*prefix, sys.executable, "-m", "specsource", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def leftovers(folder: Path) -> list[str]:
    return sorted(
        p.name
        for p in folder.iterdir()
        if p.name.endswith(".tmp") or p.name.startswith("specsource-")
    )


# --------------------------------------------------------------------------- signals

_STOPPING = [
    sig if sig == "SIGTERM" else pytest.param(sig, marks=pytest.mark.slow)
    for sig in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
    if hasattr(signal, sig)
]


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("name", _STOPPING)
def test_signal_mid_write_removes_temporaries_and_keeps_the_old_output(tmp_path, name):
    if signal.getsignal(getattr(signal, name)) is signal.SIG_IGN:
        # e.g. SIGHUP under nohup: the command inherits it ignored and keeps it so, by design
        pytest.skip(f"{name} is ignored in this process and its children")
    rng = np.random.default_rng(0)
    image = write_image(tmp_path / "in.png", rng.integers(128, 256, (64, 64, 3)).astype(np.uint8))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "rays.txt"
    out.write_bytes(b"the previous ray file\n")
    proc = specsource_process(
        "convert", image, "-o", out, "--mode", "rgb3", "--rays-per-pixel", "5000", "--seed", "1"
    )
    deadline = time.monotonic() + 120
    while not any(p.name.endswith(".tmp") for p in out_dir.iterdir()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the writer never started"
        time.sleep(0.05)
    time.sleep(0.2)  # well inside the writing loop
    sig = getattr(signal, name)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert err.strip().splitlines()[-1].startswith("specsource: error: "), err
    assert "Traceback" not in err
    assert leftovers(out_dir) == []
    assert out.read_bytes() == b"the previous ray file\n"


def test_exit_codes_are_128_plus_the_signal():
    assert 128 + signal.SIGINT == 130
    assert 128 + signal.SIGTERM == 143
    if hasattr(signal, "SIGHUP"):
        assert 128 + signal.SIGHUP == 129


def test_handlers_are_restored_after_a_command(cli, tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    cli("--version")
    assert {s: signal.getsignal(s) for s in before} == before


# --------------------------------------------------------------------------- memory


@pytest.mark.skipif(shutil.which("prlimit") is None, reason="needs util-linux prlimit")
def test_decoded_size_bomb_is_refused_before_decoding_under_a_memory_limit(tmp_path):
    # 64 KB of PNG that decodes to 8192 x 8192 pixels: about 13 GB for the whole job.
    bomb = write_image(tmp_path / "bomb.png", np.zeros((8192, 8192, 1), np.uint8))
    assert bomb.stat().st_size < 1 << 20
    proc = specsource_process(
        "convert", bomb, "-o", tmp_path / "out.npy", prefix=("prlimit", f"--as={3 << 30}")
    )
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    [line] = err.strip().splitlines()
    assert line.startswith(f"specsource: error: {bomb}: image is 8192x8192")
    assert "address-space limit" in line and "refused before decoding" in line
    assert len(line) <= MAX_MESSAGE
    assert leftovers(tmp_path) == []


def test_memory_estimate_uses_the_stages_bytes_per_pixel(monkeypatch):
    monkeypatch.setattr(_checks, "available_memory", lambda: (10**9, "a test limit"))
    per_pixel = 3 + _checks.JOB_BYTES_PER_PIXEL
    side = int((10**9 / per_pixel) ** 0.5)
    _checks.check_memory("ok.png", side, side, 3, 1)  # fits
    with pytest.raises(ImageError, match=r"needs about .* GB \(195 bytes a pixel\) but 1.00 GB"):
        _checks.check_memory("big.png", side + 10, side + 10, 3, 1)


def test_available_memory_reads_the_limits():
    avail = _checks.available_memory()
    if sys.platform.startswith("linux"):
        assert avail is not None and avail[0] > 0


def test_memory_error_anywhere_is_one_line(cli, monkeypatch, tmp_path):
    import specsource.source

    def boom(*args: object, **kwargs: object) -> None:
        raise MemoryError("Unable to allocate 2.00 GiB for an array with shape (16384, 16384, 2)")

    monkeypatch.setattr(specsource.source, "convert", boom)
    image = write_image(tmp_path / "a.png", np.zeros((4, 4, 3), np.uint8))
    r = cli("convert", image, "-o", tmp_path / "o.npy")
    assert r.code == 1
    [line] = r.err.strip().splitlines()
    assert line.startswith("specsource: error: out of memory: Unable to allocate 2.00 GiB")


def test_unexpected_error_is_one_line_and_verbose_shows_the_traceback(cli, monkeypatch, tmp_path):
    import specsource.source

    def bug(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(specsource.source, "convert", bug)
    image = write_image(tmp_path / "a.png", np.zeros((4, 4, 3), np.uint8))
    r = cli("convert", image, "-o", tmp_path / "o.npy")
    assert r.code == 1
    [line] = r.err.strip().splitlines()
    assert line.startswith("specsource: error: internal error: ZeroDivisionError: division by zero")
    r = cli("--verbose", "convert", image, "-o", tmp_path / "o.npy")
    assert r.code == 1 and "Traceback" in r.err


# --------------------------------------------------------------------------- options


def test_config_on_a_binary_file_is_one_line(cli, tmp_path):
    binary = tmp_path / "config.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(
        OptionError, match=r"--config: .*config.toml: not a TOML text file \(byte 0x80"
    ):
        load_toml(binary)
    image = write_image(tmp_path / "a.png", np.zeros((4, 4, 3), np.uint8))
    r = cli("convert", image, "-o", tmp_path / "o.npy", "--config", binary)
    assert r.code == 2
    [line] = r.err.strip().splitlines()
    assert "config.toml: not a TOML text file" in line


def test_huge_rays_in_toml_and_on_the_command_line(cli, tmp_path):
    image = write_image(tmp_path / "a.png", np.zeros((4, 4, 3), np.uint8))
    toml = tmp_path / "c.toml"
    toml.write_text("rays = 99999999999999999999\n")
    r = cli("convert", image, "-o", tmp_path / "o.npy", "--config", toml)
    assert r.code == 2
    assert (
        r.err.strip()
        == f"specsource: error: --rays: expected at most {MAX_RAYS} rays, got 99999999999999999999"
    )
    r = cli("convert", image, "-o", tmp_path / "o.npy", "--rays", "9223372036854775808")
    assert r.code == 2
    assert f"--rays: expected at most {MAX_RAYS} rays" in r.err
    assert not (tmp_path / "o.npy").exists()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rays": MAX_RAYS + 1}, f"--rays: expected at most {MAX_RAYS} rays"),
        ({"rays-per-pixel": 1e10}, f"--rays-per-pixel: expected at most {MAX_RAYS_PER_PIXEL:g}"),
        (
            {"min-rays-per-pixel": 10**10},
            f"--min-rays-per-pixel: expected at most {MAX_RAYS_PER_PIXEL}",
        ),
        (
            {"mode": "rgb3", "rays-per-pixel": 10**10},
            f"--rays-per-pixel: expected at most {MAX_RAYS_PER_PIXEL}",
        ),
        ({"seed": MAX_SEED + 1}, f"--seed: expected at most {MAX_SEED}"),
        (
            {"chunk-rays": MAX_CHUNK_RAYS + 1},
            f"--chunk-rays: expected at most {MAX_CHUNK_RAYS} rays",
        ),
        ({"target-radius": 10**400}, "--target-radius: expected at most 1e+15"),
        ({"scene-width": 1e300}, "--scene-width: expected at most 1e+15"),
        ({"bands": 10**30}, "--bands: expected at most 2000 bands"),
    ],
)
def test_limits_name_the_option_and_the_maximum(options, message):
    with pytest.raises(OptionError) as err:
        build_config(options)
    assert str(err.value).startswith(message)
    assert len(str(err.value)) < 200


def test_seeds_stay_exact():
    seed = 2**100 + 1  # not exact as a float
    assert build_config({"seed": seed}).seed == seed
    assert build_config({"seed": str(seed)}).seed == seed
    assert build_config({"seed": MAX_SEED}).seed == MAX_SEED


_NUMERIC = [
    opt for opt in OPTIONS if opt.kind in ("number", "triple") or opt.name in ("bands", "crop")
]

_HUGE = st.one_of(
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([2**63, 2**64, 10**20, "1e999", "-1e999", "nan", "9" * 500]),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(opt=st.sampled_from(_NUMERIC), value=_HUGE)
def test_any_number_in_any_option_is_accepted_or_an_option_error(opt, value):
    given_value: object = value
    if opt.kind == "triple":
        given_value = f"{value},1,1"
    elif opt.name == "crop":
        given_value = f"0,0,{value},2"
    options: dict[str, object] = {"mode": opt.modes[0], opt.name: given_value}
    if opt.name == "tolerance":
        options["bands"] = "auto"
    if opt.name in ("target-width", "target-height"):
        options.update({"target": "rectangle", "target-width": 10, "target-height": 10})
        options[opt.name] = given_value
    try:
        build_config(options)
    except OptionError as exc:
        assert str(exc).startswith(f"--{opt.name}") or str(exc).startswith("--")
        assert len(str(exc)) < MAX_MESSAGE


# --------------------------------------------------------------------------- messages


def test_bit_flipped_lzw_tiff_error_is_capped_and_verbose_shows_all(cli, tmp_path):
    rng = np.random.default_rng(1)
    good = write_image(
        tmp_path / "lzw.tif",
        rng.integers(0, 256, (256, 256, 3)).astype(np.uint8),
        compression="lzw",
    )
    data = bytearray(good.read_bytes())
    for i in range(2000, len(data) - 2000, 997):
        data[i] ^= 0xFF
    flipped = tmp_path / "flipped.tif"
    flipped.write_bytes(bytes(data))
    r = cli("convert", flipped, "-o", tmp_path / "o.npy", "--rays", "100")
    assert r.code == 1
    [line] = r.err.strip().splitlines()
    assert line.startswith(f"specsource: error: {flipped}: ")
    assert len(line) <= MAX_MESSAGE
    assert "--verbose shows all" in line
    full = cli("-v", "convert", flipped, "-o", tmp_path / "o.npy", "--rays", "100")
    [long_line] = full.err.strip().splitlines()
    assert len(long_line) > MAX_MESSAGE


def test_warnings_are_one_line_and_quiet_silences_them(cli, tmp_path):
    # rgb3 on float input: specsource warns (the code values are derived from floats).
    image = write_image(tmp_path / "f.exr", np.full((4, 4, 3), 0.5, np.float32))
    r = cli("convert", image, "-o", tmp_path / "o.txt", "--mode", "rgb3", "--seed", "1")
    assert r.code == 0, r.err
    warning_lines = [line for line in r.err.splitlines() if "warning" in line.lower()]
    assert warning_lines and all(line.startswith("warning: ") for line in warning_lines), r.err
    assert "Warning:" not in r.err and ".py:" not in r.err
    r = cli("convert", image, "-o", tmp_path / "o.txt", "--mode", "rgb3", "--seed", "1", "-q")
    assert r.code == 0 and r.err == ""


def test_truncated_gif_warning_is_one_line(cli, tmp_path):
    from PIL import Image as PILImage

    frames = [PILImage.new("RGB", (16, 16), (40 * i, 100, 200)) for i in range(4)]
    gif = tmp_path / "anim.gif"
    frames[0].save(gif, save_all=True, append_images=frames[1:], duration=100)
    data = gif.read_bytes()
    cut = tmp_path / "cut.gif"
    cut.write_bytes(data[: len(data) - 40])
    r = cli("convert", cut, "-o", tmp_path / "o.npy", "--rays", "100", "--seed", "1")
    assert "Traceback" not in r.err and ".py:" not in r.err
    for line in r.err.splitlines():
        assert line.startswith(("warning: ", "note: ", "specsource: error: ", "generating ")), r.err
        assert len(line) <= MAX_MESSAGE


def test_full_disk_names_the_file_and_the_free_space(cli, monkeypatch, tmp_path):
    from specsource.formats.writer import RayWriter

    def full(self: RayWriter, fh: object, batch: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    for cls in {c for c in _subclasses(RayWriter)}:
        if "_write_rays" in vars(cls):
            monkeypatch.setattr(cls, "_write_rays", full)
    image = write_image(tmp_path / "a.png", np.full((4, 4, 3), 200, np.uint8))
    out = tmp_path / "o.sdf"
    r = cli("convert", image, "-o", out, "--rays", "100", "--seed", "1")
    assert r.code == 1
    [line] = [x for x in r.err.splitlines() if x.startswith("specsource: error: ")]
    assert str(out) in line and "No space left on device" in line and "MB free in" in line
    assert not out.exists() and leftovers(tmp_path) == []


def _subclasses(cls: type) -> list[type]:
    found = []
    for sub in cls.__subclasses__():
        found += [sub, *_subclasses(sub)]
    return found
