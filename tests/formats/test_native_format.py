"""Native ``.npy`` ray files and the JSON sidecar."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from raysamples import normalised, random_batch

from specsource.errors import RayFileError
from specsource.formats import (
    SidecarWarning,
    open_writer,
    probe_rays,
    read_rays,
    read_sidecar,
    sidecar_path,
    write_sidecar,
)
from specsource.rays import RAY_DTYPE


def test_plain_numpy_reads_it(tmp_path: Path) -> None:
    path = tmp_path / "rays.npy"
    a, b = random_batch(700, seed=1), random_batch(300, seed=2)
    with open_writer(path) as writer:
        writer.write(a)
        writer.write(b)
    expected = np.concatenate([normalised(a).to_records(), normalised(b).to_records()])
    loaded = np.load(path)
    assert loaded.dtype == RAY_DTYPE
    assert loaded.shape == (1000,)
    np.testing.assert_array_equal(loaded, expected)  # row/col included
    mapped = np.load(path, mmap_mode="r")
    np.testing.assert_array_equal(mapped, expected)
    del mapped
    back = read_rays(path)
    np.testing.assert_array_equal(back.to_records(), expected)


def test_header_is_fixed_and_aligned(tmp_path: Path) -> None:
    with open_writer(tmp_path / "empty.npy"):
        pass
    with open_writer(tmp_path / "three.npy") as writer:
        writer.write(random_batch(3))
    empty = (tmp_path / "empty.npy").read_bytes()
    three = (tmp_path / "three.npy").read_bytes()
    header_len = int.from_bytes(empty[8:10], "little")
    assert empty[:8] == b"\x93NUMPY\x01\x00"
    assert (10 + header_len) % 64 == 0
    assert len(empty) == 10 + header_len
    assert len(three) == 10 + header_len + 3 * 40
    assert b"'shape': (0,)" in empty[: 10 + header_len]
    assert b"'shape': (3,)" in three[: 10 + header_len]
    assert np.load(tmp_path / "empty.npy").shape == (0,)
    info = probe_rays(tmp_path / "three.npy")
    assert (info.format, info.n_rays, info.header["record_bytes"]) == ("npy", 3, 40)


def test_truncated_and_foreign_npy(tmp_path: Path) -> None:
    path = tmp_path / "cut.npy"
    with open_writer(path) as writer:
        writer.write(random_batch(10))
    path.write_bytes(path.read_bytes()[:-7])
    with pytest.raises(
        RayFileError, match=r"cut\.npy: file size 649 does not match 256 \+ 10 × 40"
    ):
        read_rays(path)
    np.save(tmp_path / "plain.npy", np.zeros((4, 8), np.float32))
    with pytest.raises(RayFileError, match=r"plain\.npy: holds a float32 array of shape \(4, 8\)"):
        read_rays(tmp_path / "plain.npy")
    (tmp_path / "magic.npy").write_bytes(b"\x93NUMPY\x07\x00garbage")
    with pytest.raises(RayFileError, match=r"magic\.npy: not a readable \.npy file"):
        read_rays(tmp_path / "magic.npy")


@dataclass
class _Scene:
    width_mm: float
    centre_mm: tuple[float, float, float]


def test_sidecar_round_trip(tmp_path: Path) -> None:
    ray_file = tmp_path / "scene.sdf"
    payload = {
        "version": "0.1.0",
        "seed": np.int64(42),
        "image_size": np.array([150, 100]),
        "scene": _Scene(3000.0, (0.0, 0.0, -10000.0)),
        "source": Path("/data/img.png"),
    }
    written = write_sidecar(ray_file, payload)
    assert written == sidecar_path(ray_file) == tmp_path / "scene.sdf.json"
    assert read_sidecar(ray_file) == {  # no ray file yet: its name only (unverified)
        "version": "0.1.0",
        "seed": 42,
        "image_size": [150, 100],
        "scene": {"width_mm": 3000.0, "centre_mm": [0.0, 0.0, -10000.0]},
        "source": "/data/img.png",
        "file": "scene.sdf",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.sdf.json"]  # no temp left


def test_sidecar_errors(tmp_path: Path) -> None:
    assert read_sidecar(tmp_path / "none.npy") is None
    with pytest.raises(RayFileError, match=r"bad\.npy\.json: sidecar payload is not JSON"):
        write_sidecar(tmp_path / "bad.npy", {"x": object()})
    with pytest.raises(RayFileError, match="not JSON"):
        write_sidecar(tmp_path / "bad.npy", {"x": float("nan")})
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "broken.npy.json").write_text("{not json")
    with pytest.warns(SidecarWarning, match=r"broken\.npy\.json: sidecar ignored, not valid JSON"):
        assert read_sidecar(tmp_path / "broken.npy") is None
    (tmp_path / "list.txt.json").write_text("[1, 2]")
    with pytest.warns(SidecarWarning, match="holds a JSON list, not an object"):
        assert read_sidecar(tmp_path / "list.txt") is None


def test_writer_metadata_goes_to_sidecar_on_close_only(tmp_path: Path) -> None:
    with open_writer(tmp_path / "ok.npy", metadata={"seed": 1}) as writer:
        writer.write(random_batch(2))
    data = (tmp_path / "ok.npy").read_bytes()
    record = {
        "seed": 1,
        "file": "ok.npy",
        "file_bytes": len(data),
        "file_sha256": hashlib.sha256(data).hexdigest(),
    }
    assert json.loads((tmp_path / "ok.npy.json").read_text()) == record
    assert probe_rays(tmp_path / "ok.npy").metadata == record
    assert writer.summary.metadata == record
    assert writer.summary.sidecar == tmp_path / "ok.npy.json"
    with pytest.raises(KeyError), open_writer(tmp_path / "bad.npy", metadata={"seed": 2}) as w:
        w.write(random_batch(2))
        raise KeyError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.npy", "ok.npy.json"]
    with pytest.raises(RayFileError, match="not JSON"):
        open_writer(tmp_path / "x.npy", metadata={"bad": {1, object()}})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.npy", "ok.npy.json"]


def test_probe_takes_units_from_the_sidecar(tmp_path: Path) -> None:
    for name in ("text.txt", "native.npy"):
        with open_writer(tmp_path / name, units="photometric") as writer:
            writer.write(random_batch(2))
        assert probe_rays(tmp_path / name).units == "unknown"
        write_sidecar(tmp_path / name, {"units": "photometric"})
        assert probe_rays(tmp_path / name).units == "photometric"
