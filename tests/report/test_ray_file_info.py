"""``specsource.ray_file_info``: what ``inspect`` prints, from the library, on written files."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import specsource
from specsource.errors import SpecsourceError
from specsource.formats import open_writer, write_sidecar
from specsource.rays import RayBatch
from specsource.report.rays import MAX_LISTED_WAVELENGTHS, ray_file_info


def _write(path, wavelengths, **kwargs) -> None:
    n = len(wavelengths)
    z = np.zeros(n)
    batch = RayBatch(x_mm=np.arange(n, dtype=float), y_mm=z - 2, z_mm=z + 8, l=z, m=z, n=z + 1,
                     flux=np.full(n, 0.25), wavelength_nm=wavelengths)  # fmt: skip
    with open_writer(path, **kwargs) as w:
        w.write(batch)


def test_top_level_export():
    assert specsource.ray_file_info is ray_file_info
    assert "ray_file_info" in specsource.__all__


def test_summary_of_a_zemax_file(tmp_path):
    path = tmp_path / "four.sdf"
    _write(path, [450, 550, 550, 650])
    info = ray_file_info(path)
    assert list(info) == ["path", "format", "n_rays", "total_flux", "units", "header",
                          "wavelengths_nm", "bbox_mm", "direction_norm_max_error", "sidecar",
                          "sidecar_path", "sidecar_note"]  # fmt: skip
    assert (info["path"], info["format"], info["n_rays"]) == (str(path), "zemax", 4)
    assert info["total_flux"] == pytest.approx(1.0) and info["units"] == "radiometric"
    assert info["wavelengths_nm"] == {"450": 1, "550": 2, "650": 1}
    assert info["bbox_mm"] == {"min": [0, -2, 8], "max": [3, -2, 8]}
    assert info["direction_norm_max_error"] < 1e-6
    assert info["sidecar"] is None
    assert ray_file_info(str(path), format="zemax") == info


def test_many_wavelengths_are_a_histogram(tmp_path):
    path = tmp_path / "many.npy"
    wl = np.linspace(400.0, 700.0, MAX_LISTED_WAVELENGTHS + 36)
    _write(path, wl)
    w = ray_file_info(path)["wavelengths_nm"]
    assert set(w) == {"histogram_edges_nm", "counts"}
    np.testing.assert_allclose(w["histogram_edges_nm"], np.linspace(400.0, 700.0, 21))
    assert sum(w["counts"]) == len(wl) and len(w["counts"]) == 20


def test_sidecar_is_read(tmp_path):
    path = tmp_path / "rays.sdf"
    _write(path, [500, 600])
    (tmp_path / "rays.json").write_text(json.dumps({"seed": 3}))  # an older name, not naming it
    assert ray_file_info(path)["sidecar"] is None
    (tmp_path / "rays.json").write_text(json.dumps({"seed": 3, "file": "rays.sdf"}))
    info = ray_file_info(path)  # an older sidecar naming the file: used, unverified
    assert info["sidecar"] == {"seed": 3, "file": "rays.sdf"}
    assert info["sidecar_path"] == str(tmp_path / "rays.json")
    assert "without the ray file's size and digest; used unverified" in info["sidecar_note"]
    write_sidecar(path, {"seed": 4})  # bound: rays.sdf.json wins
    info = ray_file_info(path)
    assert info["sidecar"]["seed"] == 4 and info["sidecar_note"] is None
    assert info["sidecar_path"] == str(tmp_path / "rays.sdf.json")
    _write(path, [500, 600, 700])  # replaced without its sidecar
    info = ray_file_info(path)
    assert info["sidecar"] is None and info["sidecar_path"] == str(tmp_path / "rays.sdf.json")
    assert "sidecar ignored, it records" in info["sidecar_note"]


def test_bad_file(tmp_path):
    bad = tmp_path / "bad.sdf"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(SpecsourceError, match="^" + re.escape(f"{bad}: ")):
        ray_file_info(bad)
