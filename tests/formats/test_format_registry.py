"""The format registry, format inference and its error messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from specsource.errors import OptionError
from specsource.formats import (
    FORMATS,
    FormatSpec,
    NpyWriter,
    TraceProWriter,
    ZemaxReader,
    ZemaxWriter,
    infer_format,
    open_writer,
)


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


def test_spec_from_writer() -> None:
    spec = FormatSpec.from_writer(ZemaxWriter, ZemaxReader(), description="z")
    assert (spec.name, spec.suffixes, spec.description) == ("zemax", (".sdf", ".dat"), "z")
    with pytest.raises(ValueError, match="NpyWriter writes 'npy' but ZemaxReader reads 'zemax'"):
        FormatSpec.from_writer(NpyWriter, ZemaxReader(), description="")
