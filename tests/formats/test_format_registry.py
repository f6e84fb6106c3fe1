"""The format registry, format inference and its error messages."""

from __future__ import annotations

from pathlib import Path

import pytest
from raysamples import random_batch

from specsource.errors import OptionError
from specsource.formats import (
    FORMATS,
    FormatSpec,
    NpyWriter,
    TraceProWriter,
    ZemaxReader,
    ZemaxWriter,
    bytes_per_ray,
    infer_format,
    open_writer,
)

SUFFIXES = {
    "lighttools": ".ray",
    "npy": ".npy",
    "tm25": ".tm25ray",
    "tracepro": ".txt",
    "zemax": ".sdf",
}


def test_registry() -> None:
    assert sorted(FORMATS) == ["lighttools", "npy", "tm25", "tracepro", "zemax"]
    assert FORMATS["zemax"].writer is ZemaxWriter
    assert FORMATS["tracepro"].writer is TraceProWriter
    assert FORMATS["npy"].writer is NpyWriter
    for name, spec in FORMATS.items():
        assert spec.name == spec.writer.format_name == spec.reader.format_name == name


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("a.txt", "tracepro"),
        ("a.TXT", "tracepro"),
        ("a.sdf", "zemax"),
        ("dir/a.SDF", "zemax"),
        ("a.dat", "zemax"),
        ("a.npy", "npy"),
        ("a.tar.npy", "npy"),
    ],
)
def test_infer_from_suffix(path: str, expected: str) -> None:
    assert infer_format(path) == expected
    assert infer_format(Path(path)) == expected


def test_explicit_format_wins() -> None:
    assert infer_format("a.sdf", "tracepro") == "tracepro"
    assert infer_format("a.unknown", "NPY") == "npy"


def test_unknown_suffix_message() -> None:
    with pytest.raises(OptionError) as err:
        infer_format("out/scene.xyz")
    assert err.value.option == "--format"
    assert str(err.value) == (
        "--format: cannot tell the ray-file format of 'out/scene.xyz' from its suffix '.xyz'; "
        "use --format (lighttools, npy, tm25, tracepro, zemax) or one of the suffixes "
        ".dat (zemax), .npy (npy), .ray (lighttools), .sdf (zemax), .tm25ray (tm25), .txt (tracepro)"
    )


def test_no_suffix_message() -> None:
    with pytest.raises(OptionError) as err:
        infer_format("rays")
    assert str(err.value) == (
        "--format: cannot tell the ray-file format of 'rays', which has no suffix; "
        "use --format (lighttools, npy, tm25, tracepro, zemax) or one of the suffixes "
        ".dat (zemax), .npy (npy), .ray (lighttools), .sdf (zemax), .tm25ray (tm25), .txt (tracepro)"
    )


def test_unknown_format_name() -> None:
    with pytest.raises(OptionError) as err:
        infer_format("a.sdf", "speos")
    assert str(err.value) == (
        "--format: unknown format 'speos'; expected one of lighttools, npy, tm25, tracepro, zemax"
    )


def test_open_writer_dispatch(tmp_path: Path) -> None:
    for name, cls in [("a.txt", TraceProWriter), ("a.sdf", ZemaxWriter), ("a.npy", NpyWriter)]:
        writer = open_writer(tmp_path / name)
        assert type(writer) is cls
        writer.abort()
    writer = open_writer(tmp_path / "a.bin", "zemax")
    assert isinstance(writer, ZemaxWriter) and writer.ray_format == 2
    writer.abort()
    writer = open_writer(tmp_path / "a.dat")
    assert isinstance(writer, ZemaxWriter) and writer.ray_format == 0
    writer.abort()
    with pytest.raises(OptionError, match=r"^--format"):
        open_writer(tmp_path / "a.bin")
    assert list(tmp_path.iterdir()) == []


def test_bytes_per_ray_figures() -> None:
    assert {name: bytes_per_ray(name) for name in FORMATS} == {
        "lighttools": 32,
        "npy": 40,
        "tm25": 32,
        "tracepro": 114,
        "zemax": 32,
    }
    assert bytes_per_ray(" TracePro ") == 114
    for name, spec in FORMATS.items():
        assert spec.bytes_per_ray == bytes_per_ray(name)


@pytest.mark.parametrize("name", sorted(SUFFIXES))
def test_bytes_per_ray_matches_what_the_default_writer_writes(tmp_path: Path, name: str) -> None:
    sizes = []
    for n in (0, 50):
        path = tmp_path / f"{n}{SUFFIXES[name]}"
        with open_writer(path, name) as writer:
            writer.write(random_batch(n, wavelengths_nm=(450.0, 650.0)))
        sizes.append(path.stat().st_size)
    assert (sizes[1] - sizes[0]) / 50 == bytes_per_ray(name)


def test_bytes_per_ray_of_an_unknown_format() -> None:
    with pytest.raises(OptionError) as err:
        bytes_per_ray("speos")
    assert str(err.value) == (
        "--format: unknown format 'speos'; expected one of lighttools, npy, tm25, tracepro, zemax"
    )


def test_spec_from_writer() -> None:
    spec = FormatSpec.from_writer(ZemaxWriter, ZemaxReader(), bytes_per_ray=32, description="z")
    assert (spec.name, spec.suffixes, spec.bytes_per_ray) == ("zemax", (".sdf", ".dat"), 32)
    with pytest.raises(ValueError, match="NpyWriter writes 'npy' but ZemaxReader reads 'zemax'"):
        FormatSpec.from_writer(NpyWriter, ZemaxReader(), bytes_per_ray=40, description="")
