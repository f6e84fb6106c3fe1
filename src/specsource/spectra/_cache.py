"""On-disk cache of built lookup tables, keyed by a hash of their inputs.

The directory is ``$SPECSOURCE_CACHE_DIR`` when set, else the platform's user
cache directory (``$XDG_CACHE_HOME/specsource`` or ``~/.cache/specsource`` on
Linux, ``~/Library/Caches/specsource`` on macOS,
``%LOCALAPPDATA%\\specsource\\Cache`` on Windows).  Files are written to a
temporary name and renamed (:func:`atomic_file`, which the spectral EXR and the
plot use too), so concurrent builders never see half a file; a file whose stored
key does not match its name's inputs is ignored.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_file", "cache_dir", "input_key", "load_npz", "save_npz"]

#: Environment variable that overrides the cache directory.
CACHE_ENV = "SPECSOURCE_CACHE_DIR"


def cache_dir() -> Path:
    """The table cache directory (not created here).

    Returns
    -------
    pathlib.Path
    """
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32":  # pragma: no cover - platform specific
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "specsource" / "Cache"
    if sys.platform == "darwin":  # pragma: no cover - platform specific
        return Path.home() / "Library" / "Caches" / "specsource"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "specsource"


def _canonical(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value, dtype=np.float64)
        return {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape)}
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return repr(float(value))
    if isinstance(value, (np.integer, int)):
        return int(value)
    return str(value)


def input_key(inputs: dict[str, Any]) -> str:
    """A short hex digest of everything a table is built from.

    Parameters
    ----------
    inputs
        Names → values (arrays are hashed by their float64 bytes).

    Returns
    -------
    str
        16 hex digits.
    """
    text = json.dumps(_canonical(inputs), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@contextmanager
def atomic_file(path: Path, suffix: str = ".tmp") -> Iterator[str]:
    """A temporary file beside ``path`` that replaces ``path`` when the block succeeds.

    Parameters
    ----------
    path
        The destination; its directory must exist.
    suffix
        End of the temporary name (writers that pick a format from the name need it).

    Yields
    ------
    str
        The temporary file's name (created empty), to write to in the block.  When the
        block ends normally the file gets mode 0644 (``mkstemp`` creates 0600) and is
        renamed to ``path``; on any exception it is removed and the exception raised.
    """
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_npz(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Path:
    """Write arrays and JSON metadata to ``path`` atomically.

    Parameters
    ----------
    path
        Destination ``.npz``; its directory is created.
    arrays
        Name → array.
    meta
        JSON-serialisable metadata (stored as the array ``meta``).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Any: NumPy's stub would match the names against savez_compressed's own keywords
    payload: dict[str, Any] = {"meta": np.array(json.dumps(meta)), **arrays}
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **payload)
    return path


def load_npz(path: Path, key: str | None = None) -> tuple[dict[str, np.ndarray], dict] | None:
    """Read a file written by :func:`save_npz`.

    Parameters
    ----------
    path
        The ``.npz``.
    key
        If given, the file's ``meta["key"]`` must equal it.

    Returns
    -------
    (arrays, meta) or None
        ``None`` when the file is missing, unreadable or for another key.
    """
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if key is not None and meta.get("key") != key:
        return None
    return arrays, meta
