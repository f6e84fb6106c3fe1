"""Byte identity across refactors: fixed-seed outputs of every writing command, as sha256.

The hashes were taken before the staged-pipeline refactor (issue 10) and retaken when ray
generation became partition-free (counter-based random numbers and a Feistel file order) and
when the per-pixel model became float32 with table-based pixel power (docs/changelog.md); a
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
    "rgb3-npy": "2a1411fb30249a8acd7fe7f315ce27448a533db02cf26c3b2c1365d6f1eafff1",
    "rgb3-tracepro": "e0d0b13731362213f214fd75b2c01eae8d95e2fcc19d8ebd9ea0e069f1f196a2",
    "rgb3-zemax": "dd16dffc3655cffa58bed5cc1f4e46b6ff46f684bb91f999c89f1a4ab8c66bbd",
    "spectra-exr": "e91eacc187ad4ee0be43f51968e20eb34923dad3e03a4333c32e5de618a46665",
    "spectral-auto-lighttools": "81047f514cade4c92e267be50ff13815bba7c13828563653e7e45db980eca9ff",
    "spectral-bands-tm25": "4057a963eb1a80a872d2211a3dafa178df8149f7333d8a7cd75104e7079c4b99",
    "spectral-continuous-zemax": "9dc02d4a6f0abbcfb67e6e97a19470e3450c2acb44645e5c9ccfc6fc87dc55dc",
    "spectral-otsu-rect-zemax": "0a7bf6e6b955c855a28f4ecec1afabab053204ce9cc208993fa92964a8a8fafb",
    "spectral-photometric-tracepro": "df0cce9a4a80fa2db57f1eec7c243c0c7a7b1df9b6c6d91bd4e932258bbe8214",
    "spectral-reflectance-npy": "bda99f9533f16834e6c12900f09ce91ffdb06bb06dc3972c81a74f195fffc3f3",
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
    assert _sha(out) == GOLDEN[name]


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
