"""The JSON sidecar of a ray file: ``<path without suffix>.json``, its provenance.

A writer given ``metadata`` writes the sidecar on a successful close (see
:class:`~specsource.formats.writer.RayWriter`); :func:`write_sidecar` writes one on its
own, atomically (a temporary file renamed onto the final name), and
:func:`read_sidecar` reads it back.  :func:`~specsource.formats.probe_rays` reports
it as :attr:`~specsource.formats.RayFileInfo.metadata`.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from specsource.errors import RayFileError
from specsource.formats._files import os_reason, unlink_quietly, write_temp_text

__all__ = ["dump_sidecar", "json_default", "read_sidecar", "sidecar_path", "write_sidecar"]


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a ray file: ``<path without suffix>.json``.

    Parameters
    ----------
    path
        The ray file.

    Returns
    -------
    Path
        E.g. ``out/scene.json`` for ``out/scene.sdf``.
    """
    return Path(os.fspath(path)).with_suffix(".json")


def json_default(value: object) -> Any:
    """The JSON form of what :func:`json.dumps` cannot write itself (its ``default``).

    Parameters
    ----------
    value
        A NumPy scalar or array, a path, an enum, a dataclass instance or a set.

    Returns
    -------
    Any
        The Python value, list, string, dict or sorted list to write instead.

    Raises
    ------
    TypeError
        For any other type.
    """
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, enum.Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, set | frozenset):
        return sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def dump_sidecar(path: Path, payload: Mapping[str, Any]) -> str:
    """The sidecar text of the ray file ``path``: indented JSON and a newline.

    Parameters
    ----------
    path
        The ray file (for error messages, which name its sidecar).
    payload
        The provenance (see :func:`write_sidecar`).

    Returns
    -------
    str
        The JSON text.

    Raises
    ------
    RayFileError
        If ``payload`` is not a mapping or not JSON-serialisable.
    """
    if not isinstance(payload, Mapping):
        raise RayFileError(
            sidecar_path(path), f"sidecar payload must be a mapping, got {type(payload).__name__}"
        )
    try:
        return json.dumps(dict(payload), indent=2, default=json_default, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise RayFileError(sidecar_path(path), f"sidecar payload is not JSON: {exc}") from exc


def write_sidecar(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> Path:
    """Write a ray file's JSON sidecar ``<path without suffix>.json`` atomically.

    Parameters
    ----------
    path
        The ray file the sidecar describes (it need not exist yet).
    payload
        JSON-serialisable provenance: scene, target, image size, mode, options, seed,
        versions...  NumPy scalars and arrays, paths, enums, sets and dataclasses are
        converted; NaN and infinity are rejected (they are not JSON).

    Returns
    -------
    Path
        The sidecar file.

    Raises
    ------
    RayFileError
        If the payload is not JSON-serialisable or the file cannot be written.
    """
    target = sidecar_path(path)
    text = dump_sidecar(Path(os.fspath(path)), payload)
    tmp = write_temp_text(target, text)
    try:
        os.replace(tmp, target)
    except OSError as exc:
        unlink_quietly(tmp)
        raise RayFileError(target, f"cannot write: {os_reason(exc)}") from exc
    return target


def read_sidecar(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """Read a ray file's JSON sidecar, if there is one.

    Parameters
    ----------
    path
        The ray file (not the sidecar).

    Returns
    -------
    dict or None
        The payload, or None when ``<path without suffix>.json`` does not exist.

    Raises
    ------
    RayFileError
        If the sidecar exists but is not a JSON object.
    """
    target = sidecar_path(path)
    try:
        text = target.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise RayFileError(target, f"cannot read the sidecar: {exc}") from exc
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RayFileError(target, f"not valid JSON ({exc}); expected a JSON object") from exc
    if not isinstance(payload, dict):
        raise RayFileError(target, f"holds a JSON {type(payload).__name__}; expected an object")
    return payload
