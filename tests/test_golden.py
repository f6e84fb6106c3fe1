"""Byte identity across refactors: fixed-seed outputs of every writing command, as sha256.

The hashes were taken before the staged-pipeline refactor (issue 10) and retaken when ray
generation became partition-free (counter-based random numbers and a Feistel file order) and
when the per-pixel model became float32 with table-based pixel power, and again when the
file order and the strata became mixed-radix Feistel networks and a spectral ray's five
jitters came from one hash, and when the basis methods' spectra stopped going through BLAS
(docs/changelog.md); a
change that alters any of them changes what users get for a fixed seed and must say so in
docs/changelog.md.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples"

#: name → (arguments after ``convert IMAGE -o OUT``, output suffix)
CONVERT_CASES: dict[str, tuple[list[str], str]] = {
    "rgb3-tracepro": (["--config", str(EXAMPLE / "manual_example.toml")], ".txt"),
    "rgb3-zemax": (["--mode", "rgb3", "--rays-per-pixel", "2", "--seed", "3"], ".sdf"),
    "rgb3-npy": (
        ["--mode", "rgb3", "--rays-per-pixel", "2", "--seed", "3", "--crop", "10,5,60,40"],
        ".npy",
    ),
    "spectral-continuous-zemax": (["--rays", "20000", "--seed", "4"], ".sdf"),
    "spectral-bands-tm25": (["--rays", "20000", "--bands", "8", "--seed", "5"], ".tm25ray"),
    "spectral-auto-lighttools": (
        ["--rays", "20000", "--bands", "auto", "--seed", "6", "--sampler", "random"],
        ".ray",
    ),
    "spectral-reflectance-npy": (
        [
            "--rays-per-pixel",
            "2",
            "--seed",
            "7",
            "--interpretation",
            "reflectance",
            "--illuminant",
            "A",
            "--method",
            "smits1999",
            "--downsample",
            "2",
        ],
        ".npy",
    ),
    "spectral-photometric-tracepro": (
        ["--rays", "5000", "--seed", "8", "--units", "photometric", "--method", "mallett2019"],
        ".txt",
    ),
    "spectral-otsu-rect-zemax": (
        [
            "--rays",
            "5000",
            "--seed",
            "9",
            "--method",
            "otsu2018",
            "--interpretation",
            "reflectance",
            "--target",
            "rectangle",
            "--target-width",
            "40",
            "--target-height",
            "30",
            "--bands",
            "3",
        ],
        ".sdf",
    ),
}

GOLDEN: dict[str, str] = {
    "rgb3-npy": "d083ad84ddd9b7c5de550e0c9e4a7580828091c346bf3a344051b7f715864431",
    "rgb3-tracepro": "31f5382b892d61501782bfe42b145cf038716be15e4a68fb08a264fdca9d258c",
    "rgb3-zemax": "5ce5b0134719b5fdc92c451adac7e1ed76bd1627b0f2ec2a9b6542f56d817816",
    "spectra-exr": "e91eacc187ad4ee0be43f51968e20eb34923dad3e03a4333c32e5de618a46665",
    "spectral-auto-lighttools": "11a2eeb2c312d3fa411c2d6e89d6e4fb6601421268425becf3b569eeecbafedc",
    "spectral-bands-tm25": "51f406cce702c301cb935c20f7bcc99e36b9e0deed08feddc713e6a9758164ef",
    "spectral-continuous-zemax": "fe29276a1f72699e5fd04a0de4a6b4984cb40095a8dd673679ae25db27846867",
    "spectral-otsu-rect-zemax": "67dc4a285166aa62abd8bb6646f7f949f96798543384632b8b43e6af75a0d770",
    "spectral-photometric-tracepro": "c28db4f648edfceb8860d16cc4df149402947e4283de23be4fc718b3247d5c2d",
    "spectral-reflectance-npy": "07e9423df9e7026a96f9d9076211c50017d92056da003db0f316a1cb27ab16eb",
}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", sorted(CONVERT_CASES))
def test_convert_bytes_unchanged(name, cli, tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    monkeypatch.chdir(EXAMPLE.parents[1])  # TM-25 records the image path as given
    example_png = "data/examples/colorchecker.png"
    args, suffix = CONVERT_CASES[name]
    out = tmp_path / f"out{suffix}"
    r = cli("convert", example_png, "-o", out, "-q", *args)
    assert r.code == 0, r.err
    assert _sha(out) == GOLDEN[name], _sha(out)


def test_spectral_exr_bytes_unchanged(cli, tmp_path, example_png):
    out = tmp_path / "cube.exr"
    r = cli("spectra", example_png, "--exr", out, "--step", "10", "-q")
    assert r.code == 0, r.err
    assert _sha(out) == GOLDEN["spectra-exr"]


def test_plan_then_write_equals_convert(tmp_path, monkeypatch):
    """``specsource.plan(...).write(out)`` is ``convert``: same bytes, same record."""
    import json

    import specsource

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    monkeypatch.chdir(EXAMPLE.parents[1])
    image = "data/examples/colorchecker.png"
    job = specsource.plan(image, rays=20000, bands=8, seed=5)
    assert job.n_rays == 20000
    assert job.estimate("tm25").estimated_bytes == 20000 * 32
    stages = set(job.timings)
    assert {"decode", "linearise", "region", "upsample", "allocate"} <= stages
    assert job.model is not None and job.linear is not None
    a = job.write(tmp_path / "a.tm25ray")
    b = specsource.convert(image, tmp_path / "b.tm25ray", rays=20000, bands=8, seed=5)
    assert (
        _sha(tmp_path / "a.tm25ray")
        == _sha(tmp_path / "b.tm25ray")
        == GOLDEN["spectral-bands-tm25"]
    )
    assert (a.n_rays, a.total_flux) == (b.n_rays, b.total_flux)
    ra, rb = (json.loads(p.read_text()) for p in (a.sidecar, b.sidecar))
    for r in (ra, rb):
        r.pop("created")
        r.pop("file")
    assert ra == rb


def test_job_rays_any_range_is_that_slice_of_the_file(tmp_path):
    import numpy as np

    import specsource

    job = specsource.plan(EXAMPLE / "colorchecker.png", rays=3000, seed=2, chunk_rays=500)
    whole = np.concatenate([b.to_records() for b in job.rays()])
    assert len(whole) == job.n_rays == 3000
    part = np.concatenate([b.to_records() for b in job.rays(1234, 2345)])
    assert part.tobytes() == whole[1234:2345].tobytes()
    result = job.write(tmp_path / "x.npy")
    written = np.load(tmp_path / "x.npy")
    for name in ("x_mm", "y_mm", "z_mm", "flux", "wavelength_nm", "row", "col"):
        assert np.array_equal(written[name], whole[name]), name
    for name in ("l", "m", "n"):  # the writer renormalises directions in float32
        np.testing.assert_allclose(written[name], whole[name], atol=2e-7)
    assert result.n_rays == 3000


def test_rgb3_job_has_no_spectral_stages():
    import specsource

    job = specsource.plan(EXAMPLE / "colorchecker.png", config=None, mode="rgb3", rays_per_pixel=1)
    assert job.linear is None and job.model is None
    assert job.n_rays == sum(job.rays_per_wavelength.values()) > 0
    assert job.wavelengths_nm == [464.0, 549.0, 611.0]
