"""jakob2019's per-node integral tables are cached on disk, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from specsource.spectra import _sigmoid_model as sm
from specsource.spectra.jakob2019 import jakob2019_table


@pytest.fixture
def table():
    return jakob2019_table("sRGB", "emission")


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    monkeypatch.setenv("SPECSOURCE_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(sm, "_NODE_CACHE", {})
    return tmp_path


def _weights():
    grid = np.arange(360.0, 831.0, 1.0)
    W = np.stack([np.ones_like(grid), np.exp(-(((grid - 550.0) / 40.0) ** 2))], axis=1)
    return grid, W


def test_a_second_process_reads_the_file_bit_for_bit(table, fresh, monkeypatch):
    grid, W = _weights()
    first = sm._node_integrals(table, grid, W, "probe")
    (path,) = fresh.glob("jakob2019-nodes-emission-*.npy")
    monkeypatch.setattr(sm, "_NODE_CACHE", {})  # as a new process

    def fail(*args):
        raise AssertionError("recomputed a cached table")

    monkeypatch.setattr(sm, "sigmoid_node_sums", fail)
    again = sm._node_integrals(table, grid, W, "probe")
    assert again.tobytes() == first.tobytes()
    assert again.shape == (table.coefficients.size // 3, 8)
    # other weights are another file
    monkeypatch.undo()
    monkeypatch.setenv("SPECSOURCE_CACHE_DIR", str(fresh))
    monkeypatch.setattr(sm, "_NODE_CACHE", {})
    sm._node_integrals(table, grid, W * 2.0, "probe")
    assert len(list(fresh.glob("jakob2019-nodes-*.npy"))) == 2
    assert path.is_file()


def test_a_damaged_file_is_recomputed(table, fresh, monkeypatch):
    grid, W = _weights()
    first = sm._node_integrals(table, grid, W, "probe")
    (path,) = fresh.glob("jakob2019-nodes-*.npy")
    path.write_bytes(b"\x93NUMPY garbage")
    monkeypatch.setattr(sm, "_NODE_CACHE", {})
    assert sm._node_integrals(table, grid, W, "probe").tobytes() == first.tobytes()


def test_a_table_read_from_a_file_is_not_cached_on_disk(table, fresh):
    grid, W = _weights()
    from_file = dataclasses.replace(table, key="file:mine.coeff")
    sm._node_integrals(from_file, grid, W, "probe")
    assert not list(fresh.glob("jakob2019-nodes-*"))
