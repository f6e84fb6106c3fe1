"""``specsource inspect``, ``demo``, ``--version`` and interruption."""

from __future__ import annotations

import json

import numpy as np
import pytest

from specsource.formats import open_writer
from specsource.rays import RayBatch


@pytest.fixture
def three_rays(tmp_path):
    path = tmp_path / "three.sdf"
    z = np.zeros(3)
    batch = RayBatch(
        x_mm=[0, 1, 0],
        y_mm=[0, 0, 1],
        z_mm=z + 8,
        l=z,
        m=z,
        n=z + 1,
        flux=[0.25, 0.5, 0.25],
        wavelength_nm=[450, 550, 650],
    )
    with open_writer(path) as w:
        w.write(batch)
    return path


def test_inspect_json(cli, three_rays):
    r = cli("inspect", three_rays, "--json")
    assert r.code == 0, r.err
    info = json.loads(r.out)
    assert info["format"] == "zemax" and info["n_rays"] == 3
    assert info["total_flux"] == pytest.approx(1.0)
    assert info["wavelengths_nm"] == {"450": 1, "550": 1, "650": 1}
    assert info["bbox_mm"] == {"min": [0, 0, 8], "max": [1, 1, 8]}
    assert info["direction_norm_max_error"] < 1e-6


def test_inspect_text_and_bad_file(cli, three_rays, tmp_path):
    r = cli("inspect", three_rays)
    assert r.code == 0 and "rays        3" in r.out and "450 nm: 1" in r.out
    bad = tmp_path / "bad.sdf"
    bad.write_bytes(b"\x00" * 100)
    r = cli("inspect", bad)
    assert r.code == 1 and r.err.startswith(f"specsource: error: {bad}: ")


def test_version(cli):
    from specsource import __version__

    r = cli("--version")
    assert r.code == 0 and r.out.strip() == f"specsource {__version__}"


def test_interrupt_exits_130_and_leaves_nothing(cli, tmp_path, monkeypatch, example_png):
    import specsource.sampling.order as order

    real = order.in_file_order

    def interrupted(*args, **kwargs):
        for i, batch in enumerate(real(*args, **kwargs)):
            if i == 1:
                raise KeyboardInterrupt
            yield batch

    monkeypatch.setattr(order, "in_file_order", interrupted)
    out = tmp_path / "rays.sdf"
    r = cli(
        "convert",
        example_png,
        "-o",
        out,
        "--mode",
        "rgb3",
        "--rays-per-pixel",
        "60",
        "--chunk-rays",
        "50000",
    )
    assert r.code == 130
    assert r.err.strip().splitlines()[-1] == "specsource: error: interrupted"
    assert list(tmp_path.iterdir()) == []


def test_demo_quick(cli, tmp_path):
    r = cli("demo", "--output-dir", tmp_path, "--quick")
    assert r.code == 0, r.err
    assert (tmp_path / "TestBitmapOneRayPerPixel.txt").is_file()
    assert (tmp_path / "TestBitmapOneRayPerPixel.txt.json").is_file()
    assert "44471 rays" in r.out
