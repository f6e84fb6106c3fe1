"""The JSON sidecar of a ray file: ``<whole file name>.json``, its provenance, bound to it.

The sidecar of ``photo.sdf`` is ``photo.sdf.json``.  Beside the provenance (scene,
target, options, seed, versions...) it records which file it describes:

``file``
    The ray file's name (no directory).
``file_bytes``
    Its size in bytes.
``file_sha256``
    The SHA-256 of the whole file, lower-case hex (what ``sha256sum photo.sdf``
    prints).  Hashing runs at about 1 GB/s (SHA-NI), a small part of the time spent
    generating or parsing the same bytes, so the whole file is hashed rather than a
    sample.

Every reader goes through :func:`check_sidecar`: a sidecar whose name, size or digest
does not match its ray file (a ray file replaced by another tool or by another run, a
pair renamed, a crash between the two renames) is ignored with a one-line note, and
:func:`read_sidecar` issues that note as a :class:`SidecarWarning`.  The sidecar of
older versions, ``photo.json`` (the suffix replaced), is still read when
``photo.sdf.json`` does not exist and its ``file`` field names ``photo.sdf``; it has
no size or digest, so it is used unverified (with a note).

:func:`commit` puts a finished temporary ray file and its sidecar in place: the sidecar
is written to a temporary name, then renamed onto its final name, then the ray file's
temporary file is renamed onto the ray file (see :func:`commit` for what a crash can
leave).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
import threading
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from specsource.errors import RayFileError, SpecsourceWarning
from specsource.formats._files import (
    check_output,
    file_sha256,
    fsync_directory,
    link_temp,
    os_reason,
    unlink_quietly,
    write_temp_text,
)

__all__ = [
    "BINDING_FIELDS",
    "SidecarCheck",
    "SidecarWarning",
    "check_sidecar",
    "commit",
    "dump_sidecar",
    "file_binding",
    "json_default",
    "legacy_sidecar_path",
    "read_sidecar",
    "sidecar_path",
    "synced_binding",
    "write_sidecar",
]

#: The sidecar fields that bind it to its ray file.
BINDING_FIELDS: tuple[str, ...] = ("file", "file_bytes", "file_sha256")


class SidecarWarning(SpecsourceWarning):
    """A ray file's sidecar was ignored: it does not match the file, or cannot be read."""


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a ray file: the whole file name and ``.json``.

    Parameters
    ----------
    path
        The ray file.

    Returns
    -------
    Path
        E.g. ``out/scene.sdf.json`` for ``out/scene.sdf``.
    """
    p = Path(os.fspath(path))
    return p.with_name(p.name + ".json")


def legacy_sidecar_path(path: str | os.PathLike[str]) -> Path:
    """Where versions before the bound sidecar put it: the suffix replaced by ``.json``.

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


def file_binding(path: str | os.PathLike[str], *, name: str | None = None) -> dict[str, Any]:
    """The sidecar fields that bind it to a ray file: name, size and SHA-256.

    Parameters
    ----------
    path
        The ray file (or a temporary file holding its final bytes).
    name
        The name to record (default: ``path``'s own name).

    Returns
    -------
    dict
        ``{"file": name, "file_bytes": size, "file_sha256": hex digest}``.

    Raises
    ------
    OSError
        If the file cannot be read.
    """
    p = Path(os.fspath(path))
    return {
        "file": p.name if name is None else name,
        "file_bytes": p.stat().st_size,
        "file_sha256": file_sha256(p),
    }


def synced_binding(fh: BinaryIO, path: Path, *, name: str | None = None) -> dict[str, Any]:
    """:func:`file_binding` of the open file ``fh`` (at ``path``), read back while
    ``fh`` is flushed to disk (``os.fsync``) on another thread.

    The digest is of the bytes read back from ``path`` once ``fh`` has been flushed
    (:meth:`~io.BufferedWriter.flush` is called here), as :func:`file_binding` after a
    sync; the sync and the hashing (which releases the GIL) overlap.  Both are complete
    on return.

    Parameters
    ----------
    fh
        The file, open for writing; it stays open.
    path
        Its name, to read it back.
    name
        The name to record (default: ``path``'s own name).

    Returns
    -------
    dict
        As :func:`file_binding`.

    Raises
    ------
    OSError
        If the sync fails or the file cannot be read.
    """
    fh.flush()
    failed: list[BaseException] = []

    def sync() -> None:
        try:
            os.fsync(fh.fileno())
        except BaseException as exc:  # re-raised on the calling thread
            failed.append(exc)

    syncing = threading.Thread(target=sync, name="specsource-fsync", daemon=True)
    syncing.start()
    try:
        binding = file_binding(path, name=name)
    finally:
        syncing.join()
    if failed:
        raise failed[0]
    return binding


def commit(
    tmp: Path,
    path: Path,
    payload: Mapping[str, Any] | None,
    *,
    protect: Iterable[str | os.PathLike[str] | None] = (),
    binding: Mapping[str, Any] | None = None,
) -> tuple[Path | None, dict[str, Any] | None]:
    """Put a finished temporary ray file in place, with its bound sidecar first.

    The output paths are checked again (:func:`~specsource.formats._files.check_output`),
    the sidecar text — ``payload`` and the :data:`BINDING_FIELDS` of ``tmp`` — is
    written and flushed to a temporary file, that is renamed onto
    :func:`sidecar_path`, and then ``tmp`` is renamed onto ``path``.  If the second
    rename fails, the old sidecar is put back (or the new one removed), so the old
    output is as it was.

    What a crash (power cut, kill) between the steps can leave: before the first
    rename, the old output and stray ``.*.tmp`` files; between the renames, the new
    sidecar beside the old ray file (or beside nothing), which every reader ignores
    because its size and digest do not match; after the second, the new output.  A new
    ray file without its sidecar cannot exist.  Writers racing for one path may leave
    the ray file of one and the sidecar of another: the digest tells.

    Parameters
    ----------
    tmp
        The complete temporary ray file (flushed and closed), beside ``path``.
    path
        The final ray file.
    payload
        The provenance, or None to write no sidecar.
    protect
        Files that must not be replaced (the input).
    binding
        :func:`file_binding` of ``tmp`` (named ``path``'s name) when the caller has it,
        e.g. from :func:`synced_binding`; by default ``tmp`` is hashed here.

    Returns
    -------
    tuple
        The sidecar written (or None) and the record it holds (or None).

    Raises
    ------
    OptionError
        If an output path has become something that must not be replaced.
    RayFileError
        If the payload is not JSON or the sidecar cannot be written.
    OSError
        If a rename fails (the temporary files are removed; ``tmp`` is the caller's).
    """
    directory = path.parent if str(path.parent) else Path(".")
    side = sidecar_path(path) if payload is not None else None
    check_output(path, sidecar=side, protect=protect)
    if side is None or payload is None:
        os.replace(tmp, path)
        fsync_directory(directory)
        return None, None
    if binding is None:
        binding = file_binding(tmp, name=path.name)
    record = {
        key: value for key, value in dict(payload).items() if key not in BINDING_FIELDS
    } | dict(binding)
    side_tmp = write_temp_text(side, dump_sidecar(path, record))
    backup = link_temp(side)
    try:
        os.replace(side_tmp, side)
    except BaseException:
        unlink_quietly(side_tmp)
        if backup is not None:
            unlink_quietly(backup)
        raise
    fsync_directory(directory)  # the sidecar's rename reaches the disk before the ray file's
    try:
        os.replace(tmp, path)
    except BaseException:
        if backup is not None:
            try:
                os.replace(backup, side)
            except OSError:  # pragma: no cover - the new sidecar stays; its digest tells
                unlink_quietly(backup)
        else:
            unlink_quietly(side)
        raise
    if backup is not None:
        unlink_quietly(backup)
    fsync_directory(directory)
    return side, record


def write_sidecar(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> Path:
    """Write a ray file's JSON sidecar ``<name>.json`` atomically, bound to the file.

    Parameters
    ----------
    path
        The ray file the sidecar describes.  When it exists, its name, size and
        SHA-256 are recorded (:data:`BINDING_FIELDS`, replacing any in ``payload``);
        otherwise only its name, and readers will take the sidecar as unverified.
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
    OptionError
        (``--output``) If the ray file or the sidecar path is not a regular file.
    RayFileError
        If the payload is not JSON-serialisable or the file cannot be written.
    """
    ray_file = Path(os.fspath(path))
    target = sidecar_path(ray_file)
    if not isinstance(payload, Mapping):
        dump_sidecar(ray_file, payload)  # raises: not a mapping
    check_output(ray_file, sidecar=target)
    record = {key: value for key, value in payload.items() if key not in BINDING_FIELDS}
    try:
        record |= file_binding(ray_file)
    except FileNotFoundError:
        record["file"] = ray_file.name
    except OSError as exc:
        raise RayFileError(
            ray_file, f"cannot read it to bind its sidecar: {os_reason(exc)}"
        ) from exc
    text = dump_sidecar(ray_file, record)
    tmp = write_temp_text(target, text)
    try:
        os.replace(tmp, target)
    except OSError as exc:
        unlink_quietly(tmp)
        raise RayFileError(target, f"cannot write: {os_reason(exc)}") from exc
    return target


@dataclass(frozen=True)
class SidecarCheck:
    """A ray file's sidecar, as :func:`check_sidecar` found it.

    Parameters
    ----------
    path
        The sidecar file found, or None when there is none.
    payload
        Its record when it is to be used (it matches the ray file, or is an unbound
        older record naming it); None when there is none or it was ignored.
    note
        One line: why it was ignored, or that it is used unverified; None otherwise.
    """

    path: Path | None
    payload: dict[str, Any] | None
    note: str | None = None

    @property
    def ignored(self) -> bool:
        """True when a sidecar exists but is not used."""
        return self.path is not None and self.payload is None


def _load(target: Path) -> tuple[dict[str, Any] | None, str | None]:
    """A sidecar's JSON object, or None and why not."""
    try:
        text = target.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = os_reason(exc) if isinstance(exc, OSError) else str(exc)
        return None, f"{target}: sidecar ignored, cannot read it ({reason})"
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as exc:
        return None, f"{target}: sidecar ignored, not valid JSON ({exc})"
    if not isinstance(payload, dict):
        return None, (
            f"{target}: sidecar ignored, it holds a JSON {type(payload).__name__}, not an object"
        )
    return payload, None


def _exists(path: Path) -> bool:
    try:
        os.lstat(path)
    except OSError:
        return False
    return True


def check_sidecar(path: str | os.PathLike[str]) -> SidecarCheck:
    """Find a ray file's sidecar and check that it describes this file.

    ``<name>.json`` is used when its ``file``, ``file_bytes`` and ``file_sha256``
    match the ray file (the whole file is hashed); one written without them (by
    :func:`write_sidecar` before the ray file existed, or by hand) is used when
    ``file`` is absent or names the file, with a note.  Without ``<name>.json``, an
    older ``<stem>.json`` is used, with a note, when its ``file`` names the ray file,
    and is passed over silently otherwise (it belongs to another file).

    Parameters
    ----------
    path
        The ray file (not the sidecar).

    Returns
    -------
    SidecarCheck
        The sidecar found, its record when usable, and the note.
    """
    ray_file = Path(os.fspath(path))
    name = ray_file.name
    target = sidecar_path(ray_file)
    legacy = False
    if not _exists(target):
        target = legacy_sidecar_path(ray_file)
        if target == sidecar_path(ray_file) or target == ray_file or not _exists(target):
            return SidecarCheck(None, None)
        legacy = True
    payload, problem = _load(target)
    if payload is None:
        return SidecarCheck(None, None) if legacy else SidecarCheck(target, None, problem)
    recorded = payload.get("file")
    if legacy and recorded != name:
        return SidecarCheck(None, None)
    if recorded is not None and recorded != name:
        return SidecarCheck(
            target, None, f"{target}: sidecar ignored, it describes {recorded!r}, not {name!r}"
        )
    if "file_bytes" not in payload and "file_sha256" not in payload:
        why = "an older sidecar" if legacy else "a sidecar"
        return SidecarCheck(
            target,
            payload,
            f"{target}: {why} without the ray file's size and digest; used unverified",
        )
    try:
        size = ray_file.stat().st_size
    except OSError as exc:
        return SidecarCheck(
            target, None, f"{target}: sidecar ignored, cannot read {name} ({os_reason(exc)})"
        )
    if payload.get("file_bytes") != size:
        return SidecarCheck(
            target,
            None,
            f"{target}: sidecar ignored, it records {payload.get('file_bytes')!r} bytes but "
            f"{name} has {size} (the ray file was replaced or changed after it was written)",
        )
    try:
        digest = file_sha256(ray_file)
    except OSError as exc:
        return SidecarCheck(
            target, None, f"{target}: sidecar ignored, cannot read {name} ({os_reason(exc)})"
        )
    if payload.get("file_sha256") != digest:
        return SidecarCheck(
            target,
            None,
            f"{target}: sidecar ignored, its SHA-256 does not match {name} (the ray file was "
            "replaced or changed after it was written)",
        )
    return SidecarCheck(target, payload)


def read_sidecar(path: str | os.PathLike[str], *, warn: bool = True) -> dict[str, Any] | None:
    """Read a ray file's JSON sidecar, if there is one that matches the file.

    Parameters
    ----------
    path
        The ray file (not the sidecar).
    warn
        Issue the note of an ignored sidecar as a :class:`SidecarWarning`.

    Returns
    -------
    dict or None
        The record, or None when there is no sidecar or it was ignored (it does not
        match the file, or is not a JSON object; see :func:`check_sidecar`).
    """
    found = check_sidecar(path)
    if warn and found.ignored and found.note:
        warnings.warn(found.note, SidecarWarning, stacklevel=2)
    return found.payload
