"""Output-path safety and the bound sidecar: nothing lost, nothing misleading.

Every test works in ``tmp_path``; none writes to a system path (the device case only
reads the mode of an existing device, or fakes ``os.lstat``).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from raysamples import random_batch

from specsource.errors import OptionError, RayFileError
from specsource.formats import (
    SidecarWarning,
    _files,
    check_output,
    check_sidecar,
    open_writer,
    probe_rays,
    read_rays,
    read_sidecar,
    sidecar,
    sidecar_path,
    write_sidecar,
)
from specsource.formats._files import non_regular_kind


def _write(path: Path, n: int = 3, seed: int = 0, **kwargs: Any) -> None:
    with open_writer(path, **kwargs) as writer:
        writer.write(random_batch(n, seed=seed))


def _tree(directory: Path) -> dict[str, bytes | str]:
    """Every entry of ``directory``: file bytes, or what else it is."""
    out: dict[str, bytes | str] = {}
    for p in sorted(directory.iterdir()):
        kind = non_regular_kind(os.lstat(p).st_mode)
        out[p.name] = p.read_bytes() if kind is None else kind
    return out


# ---------------------------------------------------------------- the output path


def test_a_fifo_is_refused_and_left_alone(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.sdf"
    os.mkfifo(fifo)
    with pytest.raises(OptionError) as err:
        open_writer(fifo)
    assert str(err.value) == (
        f"--output: {fifo} is a FIFO (named pipe); expected a regular file or a new name"
    )
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert _tree(tmp_path) == {"pipe.sdf": "FIFO (named pipe)"}  # no temporary file either


def test_a_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / "d.npy").mkdir()
    with pytest.raises(OptionError, match=r"^--output: .*d\.npy is a directory; expected a"):
        open_writer(tmp_path / "d.npy", metadata={"a": 1})
    assert _tree(tmp_path) == {"d.npy": "directory"}


def test_a_symbolic_link_is_refused_never_written_through(tmp_path: Path) -> None:
    target = tmp_path / "real.sdf"
    target.write_bytes(b"old")
    link = tmp_path / "link.sdf"
    link.symlink_to(target)
    with pytest.raises(OptionError) as err:
        open_writer(link)
    assert str(err.value) == (
        f"--output: {link} is a symbolic link to {target}; expected a regular file or a new "
        "name (give the target itself)"
    )
    dangling = tmp_path / "dangling.sdf"
    dangling.symlink_to(tmp_path / "nowhere.sdf")
    with pytest.raises(OptionError, match="is a symbolic link to"):
        open_writer(dangling)
    assert target.read_bytes() == b"old" and link.is_symlink() and dangling.is_symlink()
    assert not (tmp_path / "nowhere.sdf").exists()
    _write(target)  # the target itself is fine
    assert len(read_rays(link)) == 3


def test_a_device_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert non_regular_kind(stat.S_IFCHR | 0o666) == "character device"
    assert non_regular_kind(stat.S_IFBLK | 0o660) == "block device"
    assert non_regular_kind(stat.S_IFSOCK | 0o755) == "socket"
    assert non_regular_kind(stat.S_IFREG | 0o644) is None
    if os.path.exists("/dev/null"):  # only its mode is read
        assert non_regular_kind(os.lstat("/dev/null").st_mode) == "character device"
    fake = tmp_path / "null"
    real_lstat = os.lstat

    def lstat(path: Any, *args: Any, **kwargs: Any) -> Any:
        if os.fspath(path) == str(fake):
            return os.stat_result((stat.S_IFCHR | 0o666, 0, 0, 1, 0, 0, 0, 0, 0, 0))
        return real_lstat(path, *args, **kwargs)

    monkeypatch.setattr(_files.os, "lstat", lstat)
    with pytest.raises(OptionError, match=r"null is a character device; expected a regular"):
        open_writer(fake, format="zemax")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_a_socket_is_refused(tmp_path: Path) -> None:
    import socket

    path = tmp_path / "s.sdf"
    if len(str(path)) > 100:  # pragma: no cover - AF_UNIX path limit
        pytest.skip("temporary path too long for a socket")
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(path))
        with pytest.raises(OptionError, match=r"s\.sdf is a socket; expected a regular"):
            open_writer(path)


def test_the_input_is_refused_by_path_and_by_inode(tmp_path: Path) -> None:
    image = tmp_path / "same.png"
    image.write_bytes(b"\x89PNG image")
    for output in (image, tmp_path / "." / "same.png", tmp_path / "hard.png"):
        if output.name == "hard.png":
            os.link(image, output)
        with pytest.raises(OptionError) as err:
            open_writer(output, format="zemax", protect=(image,))
        assert str(err.value) == (
            f"--output: {output} is the input file {image}; expected a different output name"
        )
    assert image.read_bytes() == b"\x89PNG image"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hard.png", "same.png"]
    check_output(tmp_path / "other.sdf", protect=(image, None, ""))  # not the input: fine


def test_the_sidecar_must_not_be_the_input_the_output_or_special(tmp_path: Path) -> None:
    out = tmp_path / "a.npy"
    side = sidecar_path(out)
    side.write_text("{}")
    with pytest.raises(OptionError) as err:
        open_writer(out, metadata={"x": 1}, protect=(side,))
    assert str(err.value) == (
        f"--output: {out}: its sidecar {side} is the input file {side}; expected another name"
    )
    side.unlink()
    out.write_bytes(b"old")
    os.link(out, side)
    with pytest.raises(OptionError, match=r"its sidecar .*a\.npy\.json is the output itself"):
        open_writer(out, metadata={"x": 1})
    side.unlink()
    side.mkdir()
    with pytest.raises(OptionError) as err:
        open_writer(out, metadata={"x": 1})
    assert str(err.value) == (
        f"--output: {out}: its sidecar {side} is a directory; expected a regular file or a new name"
    )
    assert _tree(tmp_path) == {"a.npy": b"old", "a.npy.json": "directory"}
    _write(out)  # without metadata no sidecar is written, so none is checked
    assert len(read_rays(out)) == 3


# ---------------------------------------------------------------- the bound sidecar


def test_sidecar_name_fields_and_digest(tmp_path: Path) -> None:
    out = tmp_path / "out.json"  # a ray file called .json: its sidecar is out.json.json
    _write(out, format="npy", metadata={"seed": 5})
    data = out.read_bytes()
    assert data[:6] == b"\x93NUMPY"
    record = json.loads((tmp_path / "out.json.json").read_text())
    assert record == {
        "seed": 5,
        "file": "out.json",
        "file_bytes": len(data),
        "file_sha256": hashlib.sha256(data).hexdigest(),
    }
    assert check_sidecar(out).payload == record and check_sidecar(out).note is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json", "out.json.json"]


def test_a_function_payload_sees_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "f.sdf"
    with open_writer(out, metadata=lambda s: {"n": s.n_rays, "flux": s.total_flux}) as w:
        w.write(random_batch(7, seed=1))
    record = read_sidecar(out)
    assert record is not None and record["n"] == 7
    assert record["flux"] == pytest.approx(w.summary.total_flux)
    assert w.summary.metadata == record and w.summary.sidecar == sidecar_path(out)


def test_a_mismatched_sidecar_is_ignored_with_a_note(tmp_path: Path) -> None:
    out = tmp_path / "m.sdf"
    _write(out, metadata={"seed": 1})
    side = sidecar_path(out)
    original = json.loads(side.read_text())
    _write(out, n=4)  # replaced by a bare write: the old record no longer matches
    found = check_sidecar(out)
    assert found.ignored and found.path == side
    assert found.note == (
        f"{side}: sidecar ignored, it records {original['file_bytes']} bytes but m.sdf has "
        f"{out.stat().st_size} (the ray file was replaced or changed after it was written)"
    )
    with pytest.warns(SidecarWarning, match="sidecar ignored, it records"):
        assert read_sidecar(out) is None
    info = probe_rays(out)
    assert info.metadata is None and info.sidecar == side and info.sidecar_note == found.note

    # same size, other bytes: the digest tells
    _write(out, n=3, seed=9)
    same_size = dict(original, file_bytes=out.stat().st_size)
    side.write_text(json.dumps(same_size))
    assert "its SHA-256 does not match m.sdf" in str(check_sidecar(out).note)
    # renamed pair: the name tells
    os.rename(out, tmp_path / "n.sdf")
    os.rename(side, tmp_path / "n.sdf.json")
    assert "it describes 'm.sdf', not 'n.sdf'" in str(check_sidecar(tmp_path / "n.sdf").note)


def test_the_older_sidecar_name_is_read_when_it_names_the_file(tmp_path: Path) -> None:
    out = tmp_path / "photo.sdf"
    _write(out)
    legacy = tmp_path / "photo.json"
    legacy.write_text(json.dumps({"file": "photo.dat", "seed": 1}))  # another file's record
    assert check_sidecar(out).path is None and read_sidecar(out) is None
    legacy.write_text(json.dumps({"file": "photo.sdf", "seed": 2}))
    found = check_sidecar(out)
    assert found.path == legacy and found.payload == {"file": "photo.sdf", "seed": 2}
    assert found.note == (
        f"{legacy}: an older sidecar without the ray file's size and digest; used unverified"
    )
    write_sidecar(out, {"seed": 3})  # the new name, bound, wins
    assert read_sidecar(out)["seed"] == 3  # type: ignore[index]


# ---------------------------------------------------------------- failures at commit


def _old_output(tmp_path: Path) -> tuple[Path, dict[str, bytes | str]]:
    out = tmp_path / "keep.sdf"
    _write(out, n=5, metadata={"run": "old"})
    return out, _tree(tmp_path)


def test_a_directory_appearing_at_the_sidecar_leaves_the_old_output(tmp_path: Path) -> None:
    out, before = _old_output(tmp_path)
    writer = open_writer(out, metadata={"run": "new"})
    writer.write(random_batch(2, seed=3))
    side = sidecar_path(out)
    side.unlink()
    side.mkdir()
    with pytest.raises(OptionError, match=r"its sidecar .* is a directory"):
        writer.close()
    assert _tree(tmp_path) == {"keep.sdf": before["keep.sdf"], "keep.sdf.json": "directory"}


def test_disk_full_while_writing_the_sidecar_leaves_the_old_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, before = _old_output(tmp_path)
    writer = open_writer(out, metadata={"run": "new"})
    writer.write(random_batch(2, seed=3))
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fh: Any) -> None:
            self.fh = fh

        def write(self, data: bytes) -> int:
            self.fh.write(data[: len(data) // 2])  # half of it gets there
            raise OSError(errno.ENOSPC, "No space left on device")

        def __enter__(self) -> Full:
            return self

        def __exit__(self, *exc: object) -> None:
            self.fh.close()

    monkeypatch.setattr(_files.os, "fdopen", lambda fd, mode: Full(real_fdopen(fd, mode)))
    with pytest.raises(RayFileError, match="cannot finish the file: No space left on device"):
        writer.close()
    monkeypatch.undo()
    assert _tree(tmp_path) == before  # nothing half-written, no temporary file


def test_a_failed_ray_rename_puts_the_old_sidecar_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, before = _old_output(tmp_path)
    writer = open_writer(out, metadata={"run": "new"})
    writer.write(random_batch(2, seed=3))
    real_replace = os.replace

    def replace(src: Any, dst: Any) -> None:
        if Path(dst) == out:
            raise OSError(errno.EIO, "Input/output error")
        real_replace(src, dst)

    monkeypatch.setattr(sidecar.os, "replace", replace)
    with pytest.raises(RayFileError, match="cannot finish the file: Input/output error"):
        writer.close()
    monkeypatch.undo()
    assert _tree(tmp_path) == before
    assert read_sidecar(out)["run"] == "old"  # type: ignore[index]


def test_the_sidecar_is_in_place_before_the_ray_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "order.npy"
    seen: list[str] = []
    real_replace = os.replace

    def replace(src: Any, dst: Any) -> None:
        seen.append(Path(dst).name)
        real_replace(src, dst)

    monkeypatch.setattr(sidecar.os, "replace", replace)
    _write(out, metadata={"a": 1})
    assert seen == ["order.npy.json", "order.npy"]


def test_racing_writers_never_leave_a_pair_that_looks_valid(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "race.sdf"
    real_replace = os.replace
    lock = threading.Lock()
    sidecar_order: list[str] = []
    barrier = threading.Barrier(4)
    forced = [True]

    def replace(src: Any, dst: Any) -> None:
        if not forced[0]:
            time.sleep(np.random.default_rng().uniform(0, 0.01))
            real_replace(src, dst)
            return
        if Path(dst).name.endswith(".json"):
            with lock:
                real_replace(src, dst)
                sidecar_order.append(threading.current_thread().name)
            barrier.wait(timeout=10)
            return
        # the ray files land in the reverse order of the sidecars: the last ray file is
        # the first sidecar's, the last sidecar another run's
        rank = sidecar_order.index(threading.current_thread().name)
        time.sleep(0.05 * (3 - rank))
        real_replace(src, dst)

    monkeypatch.setattr(sidecar.os, "replace", replace)

    def run(i: int) -> None:
        _write(out, n=10 + i, seed=i, metadata={"run": i, "n": 10 + i})

    for forcing in (True, False, False, False):
        forced[0] = forcing
        sidecar_order.clear()
        threads = [threading.Thread(target=run, args=(i,), name=f"w{i}") for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        n_rays = len(read_rays(out))
        found = check_sidecar(out)
        if found.payload is not None:
            assert found.payload["n"] == n_rays  # valid-looking means it is this file's
        else:
            assert "sidecar ignored" in str(found.note)
        if forcing:
            assert found.payload is None  # the pair is from two runs, and it shows
        assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["race.sdf", "race.sdf.json"]


# ---------------------------------------------------------------- reading with --format


def test_probe_strict_format_refuses_another_format(tmp_path: Path) -> None:
    out = tmp_path / "z.sdf"
    _write(out)
    assert probe_rays(out, "tracepro").format == "zemax"  # lenient: the content wins
    assert probe_rays(out, "zemax", strict=True).format == "zemax"
    with pytest.raises(OptionError) as err:
        probe_rays(out, "tracepro", strict=True)
    assert str(err.value) == (
        f"--format: {out} holds zemax rays by its content, not tracepro; expected a tracepro "
        "file (or leave --format out to read it as zemax)"
    )
