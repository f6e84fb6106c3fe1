"""Determinism as documented (issue 13, item 6; docs/reliability.md).

With the same seed, image, options and version, ``specsource convert`` writes the same bytes
whatever ``--chunk-rays`` and ``SPECSOURCE_THREADS``, at every size: ray counts below, at and
just past a chunk, many chunks, and the issue's 1.5 M rays in chunks of 1000 (slow).  TM-25
headers hold the creation time: ``SOURCE_DATE_EPOCH`` pins it, and the sidecar's ``created``.
"""

from __future__ import annotations

import hashlib
import json
from datetime import UTC, datetime
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "colorchecker.png"

#: A corner of the example (1200 pixels, all lit): planning takes a few milliseconds.
CROP = ["--crop", "0,0,40,30"]

#: kind → the options of a job of that kind (its size is added per case)
KINDS = {
    "continuous": ["--mode", "spectral"],
    "bands": ["--mode", "spectral", "--bands", "8"],
    "random": ["--mode", "spectral", "--bands", "5", "--sampler", "random"],
}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _convert(cli, monkeypatch, out: Path, *args: object, threads: int, chunk: int | None) -> str:
    monkeypatch.setenv("SPECSOURCE_THREADS", str(threads))
    chunking = [] if chunk is None else ["--chunk-rays", chunk]
    r = cli("convert", EXAMPLE, "-o", out, "-q", "--seed", "11", *args, *chunking)
    assert r.code == 0, r.err
    return _sha(out)


def _same_bytes(cli, monkeypatch, tmp_path, args, n_rays, runs) -> None:
    """The file of the default chunk on one thread, then of each ``(threads, chunk)``."""
    reference = _convert(cli, monkeypatch, tmp_path / "ref.sdf", *args, threads=1, chunk=None)
    from specsource import read_rays

    assert len(read_rays(tmp_path / "ref.sdf")) == n_rays
    for threads, chunk in runs:
        got = _convert(
            cli,
            monkeypatch,
            tmp_path / f"t{threads}c{chunk}.sdf",
            *args,
            threads=threads,
            chunk=chunk,
        )
        assert got == reference, (threads, chunk)


#: (kind, rays): one ray, just below, at and just past a chunk of 1000, several chunks.
SIZES = [("continuous", n) for n in (1, 999, 1000, 1001, 4097)] + [
    ("bands", 1), ("bands", 1001), ("bands", 4097), ("random", 1000), ("random", 4097)]  # fmt: skip


def _runs(n: int) -> list[tuple[int, int]]:
    """(threads, chunk) pairs: a chunk of 1000, a prime, one ray short of the file, 4096."""
    runs = [(2, 1000), (1, 97), (2, 97), (2, max(1, n - 1)), (3, 4096)]
    return runs + ([(2, 1)] if n <= 64 else [])


#: The sizes of the default run (a chunk boundary and one past it, each kind); CI runs all.
_DEFAULT_SIZES = {("continuous", 1), ("continuous", 1001), ("bands", 1001), ("random", 1000)}


@pytest.mark.parametrize(
    ("kind", "n"),
    [s if s in _DEFAULT_SIZES else pytest.param(*s, marks=pytest.mark.slow) for s in SIZES],
)
def test_bytes_do_not_depend_on_chunks_or_threads(cli, monkeypatch, tmp_path, kind, n):
    _same_bytes(cli, monkeypatch, tmp_path, [*KINDS[kind], *CROP, "--rays", n], n, _runs(n))


@pytest.mark.parametrize("m", [1, 4])
def test_rgb3_bytes_do_not_depend_on_chunks_or_threads(cli, monkeypatch, tmp_path, m):
    from specsource import plan

    args = ["--mode", "rgb3", "--rays-per-pixel", m, *CROP]
    n = plan(EXAMPLE, mode="rgb3", rays_per_pixel=m, crop=(0, 0, 40, 30), seed=11).n_rays
    assert n > 1000
    _same_bytes(cli, monkeypatch, tmp_path, args, n, _runs(n))


@pytest.mark.slow
def test_150k_rays_in_chunks_of_1000_are_the_default_file(cli, monkeypatch, tmp_path):
    """The issue's case, scaled to the default run (the 1.5 M one is slow)."""
    args = ["--rays", 150_000]
    _same_bytes(cli, monkeypatch, tmp_path, args, 150_000, [(2, 1000), (1, 1000)])


@pytest.mark.slow
def test_1_5_million_rays_in_chunks_of_1000_are_the_default_file(cli, monkeypatch, tmp_path):
    """Issue 13's case: 1.5 M rays, ``--chunk-rays 1000`` against the default, 1 and 2 threads."""
    args = ["--rays", 1_500_000]
    _same_bytes(cli, monkeypatch, tmp_path, args, 1_500_000, [(2, 1000), (1, 1000)])


def test_tm25_and_its_sidecar_honour_source_date_epoch(cli, monkeypatch, tmp_path):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    files = []
    for threads, chunk in ((1, None), (2, 333)):
        out = tmp_path / f"t{threads}.tm25ray"
        _convert(cli, monkeypatch, out, "--rays", 5000, "--bands", 8, threads=threads, chunk=chunk)
        files.append(out)
    a, b = (p.read_bytes() for p in files)
    assert a == b
    assert a[28:56] == b"2023-11-14T22:13:20Z".ljust(28, b"\0")  # the header's creation date
    records = [json.loads(p.with_name(p.name + ".json").read_text()) for p in files]
    assert {r["created"] for r in records} == {"2023-11-14T22:13:20+00:00"}
    assert records[0]["file_sha256"] == records[1]["file_sha256"]


def test_without_source_date_epoch_the_tm25_date_is_now(cli, monkeypatch, tmp_path):
    """What the ``--seed`` help warns about: unpinned, the TM-25 header holds the time."""
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    before = datetime.now(UTC).replace(microsecond=0)
    out = tmp_path / "now.tm25ray"
    _convert(cli, monkeypatch, out, "--rays", 100, threads=1, chunk=None)
    stamped = datetime.strptime(
        out.read_bytes()[28:56].rstrip(b"\0").decode(), "%Y-%m-%dT%H:%M:%SZ"
    )
    assert before <= stamped.replace(tzinfo=UTC) <= datetime.now(UTC)
    created = json.loads(out.with_name("now.tm25ray.json").read_text())["created"]
    assert before <= datetime.fromisoformat(created) <= datetime.now(UTC)


def test_seed_help_says_what_else_to_pin():
    from specsource.options import cli_help

    text = cli_help("seed")
    assert "byte-identical" in text and "SOURCE_DATE_EPOCH" in text
    assert "--chunk-rays" in text and "SPECSOURCE_THREADS" in text
