"""The command line asks NumPy for base pages unless the user chose (specsource._hugepages)."""

from __future__ import annotations

import os
import subprocess
import sys

_PROBE = """
import os, sys
from specsource.cli.main import main
import specsource.cli.main as m
m.prefer_base_pages()
import numpy._core.multiarray as ma
print(os.environ.get("NUMPY_MADVISE_HUGEPAGE"), ma._get_madvise_hugepage())
"""


def _probe(**env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, check=True, env=base | env
    )
    return proc.stdout.strip()


def test_base_pages_by_default():
    assert _probe() == "0 False"


def test_the_users_choice_is_kept():
    assert _probe(NUMPY_MADVISE_HUGEPAGE="1") == "1 True"


def test_nothing_changes_once_numpy_is_imported(monkeypatch):
    from specsource._hugepages import prefer_base_pages

    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    assert "numpy" in sys.modules
    assert prefer_base_pages() is False
    assert "NUMPY_MADVISE_HUGEPAGE" not in os.environ
