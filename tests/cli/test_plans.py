"""Honest plans: stage events, estimates against measured time, progress only on a terminal, free space."""

from __future__ import annotations

import json
import shutil
from collections import namedtuple
from pathlib import Path

import pytest

import specsource
from specsource.errors import OptionError
from specsource.job import ConvertPlan, Job, format_bytes

SPECTRAL = [
    ("decode", 0, 1), ("decode", 1, 1),
    ("linearise", 0, 1), ("linearise", 1, 1),
    ("region", 0, 1), ("region", 1, 1),
    ("upsample", 0, 1), ("upsample", 1, 1),
    ("allocate", 0, 1), ("allocate", 1, 1),
]  # fmt: skip
RGB3 = [e for e in SPECTRAL if e[0] not in ("linearise", "upsample")]


@pytest.fixture(autouse=True)
def constant_costs(tmp_path, monkeypatch):
    """Estimates from the module's constants, not from what this machine learned before."""
    import specsource.costs

    monkeypatch.setattr(specsource.costs, "_path", lambda: tmp_path / "costs-v2.json")


@pytest.mark.parametrize(
    ("options", "planning"), [({"rays": 3000}, SPECTRAL), ({"mode": "rgb3"}, RGB3)]
)
def test_the_stage_hook_sees_each_stage_start_and_end_in_order(
    example_png, tmp_path, options, planning
):
    events: list[tuple[str, int, int]] = []
    job = specsource.plan(example_png, seed=1, on_stage=lambda *e: events.append(e), **options)
    assert events == planning
    assert job.n_rays and job.estimate("zemax")  # nothing runs twice
    assert events == planning
    job.write(tmp_path / "a.sdf")
    writing = events[len(planning) :]
    if "upsample" in {s for s, _, _ in planning}:
        # jakob2019's coefficients, deferred by the plan, are looked up before the rays
        assert writing[:2] == [("coefficients", 0, 1), ("coefficients", 1, 1)]
        writing = writing[2:]
    assert writing and {s for s, _, _ in writing} == {"write"}
    assert all(total == 2 * job.n_rays for _, _, total in writing)
    done = [d for _, d, _ in writing]
    assert done == sorted(done) and done[-1] == 2 * job.n_rays


def test_a_decoded_image_has_no_decode_stage(example_png):
    from specsource.imaging import read_image

    events: list[tuple[str, int, int]] = []
    specsource.plan(read_image(example_png), rays=100, on_stage=lambda *e: events.append(e))
    assert events == SPECTRAL[2:]


def test_the_stage_hook_changes_no_byte(example_png, tmp_path):
    a = Job(example_png, rays=5000, bands=8, seed=2).write(tmp_path / "a.sdf")
    b = Job(example_png, rays=5000, bands=8, seed=2, on_stage=lambda *e: None).write(
        tmp_path / "b.sdf"
    )
    assert a.path.read_bytes() == b.path.read_bytes()


@pytest.mark.parametrize(
    ("options", "suffix"),
    [
        ({}, ".sdf"),
        ({"rays": 400_000}, ".sdf"),
        ({"rays": 100_000, "bands": 31}, ".txt"),
        ({"mode": "rgb3"}, ".txt"),
    ],
)
def test_the_printed_estimate_is_close_to_the_real_time_on_the_example(
    example_png, tmp_path, options, suffix
):
    """docs/performance.md aims at 2 ×; a loaded CI machine gets 3 ×."""
    plans: list[ConvertPlan] = []
    out = tmp_path / f"rays{suffix}"
    result = specsource.convert(example_png, out, seed=1, on_plan=plans.append, **options)
    (plan,) = plans
    est, real = plan.estimated_seconds(), result.seconds
    # A sub-second job is printed as "about 0.x s": half a second either way is within reading.
    assert abs(est - real) <= 0.5 or 1 / 3 <= est / real <= 3, (plan, real)
    assert 0.5 <= plan.estimated_bytes / out.stat().st_size <= 2
    assert plan.planning_seconds > 0 and plan.remaining_seconds is not None


def test_progress_only_on_a_terminal_and_never_with_quiet(cli, example_png, tmp_path, monkeypatch):
    import specsource.cli._common as common

    out = tmp_path / "a.sdf"
    piped = cli("convert", example_png, "-o", out, "--rays", "2000", "--seed", "1")
    assert piped.code == 0, piped.err
    assert piped.err.strip().splitlines() == [piped.err.strip()]  # the plan line only
    assert piped.err.startswith("generating 2000 rays; about 0.1 MB, about ")
    assert "\x1b" not in piped.err

    monkeypatch.setattr(common, "interactive", lambda: True)
    quiet = cli("convert", example_png, "-o", out, "--rays", "2000", "--seed", "1", "-q")
    assert quiet.code == 0 and quiet.err == "" and quiet.out == ""
    as_json = cli("convert", example_png, "-o", out, "--rays", "2000", "--seed", "1", "--json")
    assert as_json.err == "" and json.loads(as_json.out)["n_rays"] == 2000

    shown = cli("convert", example_png, "-o", out, "--rays", "2000", "--seed", "1")
    assert shown.code == 0
    for label in ("decoding the image", "linearising", "upsampling spectra", "allocating rays"):
        assert label in shown.err
    assert (
        "generating and writing rays" in shown.err and "2,000/2,000 rays" in shown.err
    )  # rays, not work units
    assert "/?" not in shown.err

    rgb3 = cli("convert", example_png, "-o", out, "--mode", "rgb3", "--seed", "1")
    assert (
        "allocating rays" in rgb3.err
        and "upsampling" not in rgb3.err
        and "linearising" not in rgb3.err
    )


Usage = namedtuple("Usage", "total used free")


def test_refuses_an_output_larger_than_the_free_space(cli, example_png, tmp_path, monkeypatch):
    monkeypatch.setattr(
        shutil, "disk_usage", lambda p: Usage(10**12, 10**12 - 1_100_000, 1_100_000)
    )
    out = tmp_path / "out.sdf"
    r = cli("convert", example_png, "-o", out, "--rays", "100000", "--seed", "1")
    assert r.code != 0
    assert r.err.strip() == (
        f"specsource: error: --output: {out} needs about 3.2 MB but {tmp_path.resolve()} has 1.1 MB free"
    )
    assert list(tmp_path.iterdir()) == []  # no file, no sidecar, no temporary buckets

    dry = cli("convert", example_png, "-o", out, "--rays", "100000", "--seed", "1", "--dry-run")
    assert dry.code == 0
    assert "would generate 100000 rays; about 3.2 MB, about " in dry.err
    assert dry.err.strip().endswith(f"; {tmp_path.resolve()} has 1.1 MB free")
    report = json.loads(
        cli("convert", example_png, "-o", out, "--rays", "100000", "--dry-run", "--json").out
    )
    assert report["free_bytes"] == 1_100_000 and report["estimated_bytes"] == 3_200_000
    assert list(tmp_path.iterdir()) == []

    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(10**12, 0, 10**12))
    assert (
        cli("convert", example_png, "-o", out, "--rays", "100000", "-q").code == 0 and out.exists()
    )


def test_the_space_needed_counts_the_shuffle_buckets():
    big = ConvertPlan(n_rays=10_000_000, rays_per_wavelength={}, format="zemax", estimated_bytes=320_000_000,
                      disk_bytes=400_000_000, free_bytes=350_000_000, directory=Path("/data"))  # fmt: skip
    with pytest.raises(
        OptionError, match=r"^--output: x.sdf needs about 400.0 MB but /data has 350.0 MB free$"
    ):
        big.check_space("x.sdf")
    ConvertPlan(n_rays=1, rays_per_wavelength={}, format="zemax", estimated_bytes=32).check_space(
        "x.sdf"
    )  # unknown: no check


def test_format_bytes():
    assert [format_bytes(n) for n in (12_345, 89_400_000, 3_210_000_000)] == [
        "12 kB",
        "89.4 MB",
        "3.2 GB",
    ]
