"""The format registry, and the entry points that dispatch through it.

:data:`FORMATS` maps each format name to its :class:`FormatSpec` (writer class, reader,
suffixes, bytes per ray); the format modules register themselves when
:mod:`specsource.formats` is imported.  :func:`infer_format` and :func:`open_writer`
pick a writer from a path's suffix or an explicit format name; :func:`bytes_per_ray`
sizes a file before it is written.

:func:`read_rays`, :func:`iter_rays` (bounded memory) and :func:`probe_rays` (header
only) recognise the format from the file's content — a Zemax binary file (int32 1010
or 8675309 at offset 0), TracePro text (first line starting ``!!`` or ``#``), TM-25
(``TM25``), LightTools (``LTRF``) or a NumPy ``.npy`` file — and fall back to the
suffix or the ``format`` argument only when the content is not recognised.  So a
``.dat`` file holding TracePro text is read as TracePro.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from specsource.errors import OptionError, RayFileError
from specsource.formats._files import os_reason
from specsource.formats.reader import SNIFF_BYTES, RayFileInfo, RayReader
from specsource.formats.sidecar import check_sidecar
from specsource.formats.writer import UNITS, RayWriter
from specsource.rays import RAY_DTYPE, RayBatch

__all__ = [
    "FORMATS",
    "FormatSpec",
    "bytes_per_ray",
    "infer_format",
    "iter_rays",
    "open_writer",
    "probe_rays",
    "read_rays",
    "register_format",
]


@dataclass(frozen=True)
class FormatSpec:
    """One registered ray-file format.

    Parameters
    ----------
    name
        The format's name (``--format`` value).
    writer
        The :class:`~specsource.formats.RayWriter` subclass.
    reader
        The :class:`~specsource.formats.RayReader` instance.
    suffixes
        Lower-case suffixes that select this format for writing.
    description
        One line for help texts.
    bytes_per_ray
        File bytes per ray as the writer writes them with its default options, the
        header not counted (for size estimates before writing; see
        :func:`bytes_per_ray`).  Exact for the binary formats; for text formats an
        estimate.  Default: 40, the size of a :data:`~specsource.rays.RAY_DTYPE`
        record.
    """

    name: str
    writer: type[RayWriter]
    reader: RayReader
    suffixes: tuple[str, ...]
    description: str = ""
    bytes_per_ray: int = RAY_DTYPE.itemsize

    @classmethod
    def from_writer(
        cls, writer: type[RayWriter], reader: RayReader, *, bytes_per_ray: int, description: str
    ) -> FormatSpec:
        """The spec of a format named and suffixed as its writer class says.

        Parameters
        ----------
        writer
            The writer class; its ``format_name`` and ``suffixes`` become the spec's.
        reader
            The reader, of the same ``format_name``.
        bytes_per_ray
            See the class parameters.
        description
            One line for help texts.

        Returns
        -------
        FormatSpec
            The spec (not yet registered: see :func:`register_format`).

        Raises
        ------
        ValueError
            If the writer and the reader name different formats.
        """
        if reader.format_name != writer.format_name:
            raise ValueError(
                f"{writer.__name__} writes {writer.format_name!r} but "
                f"{type(reader).__name__} reads {reader.format_name!r}"
            )
        return cls(
            name=writer.format_name,
            writer=writer,
            reader=reader,
            suffixes=writer.suffixes,
            description=description,
            bytes_per_ray=bytes_per_ray,
        )


#: Registered formats by name (filled when :mod:`specsource.formats` is imported).
FORMATS: dict[str, FormatSpec] = {}


def register_format(spec: FormatSpec) -> FormatSpec:
    """Add a format to :data:`FORMATS` (a suffix may belong to one format only).

    Parameters
    ----------
    spec
        The format.

    Returns
    -------
    FormatSpec
        ``spec``, for use as a module-level constant.
    """
    for other in FORMATS.values():
        if other.name != spec.name and set(other.suffixes) & set(spec.suffixes):
            raise ValueError(f"suffixes {spec.suffixes} of {spec.name} clash with {other.name}")
    FORMATS[spec.name] = spec
    return spec


def _suffix_table() -> dict[str, str]:
    return {suffix: spec.name for spec in FORMATS.values() for suffix in spec.suffixes}


def _known_name(format: str) -> str:
    """``format`` as a key of :data:`FORMATS` (case and spaces do not matter)."""
    name = str(format).strip().lower()
    if name not in FORMATS:
        names = ", ".join(sorted(FORMATS))
        raise OptionError("--format", f"unknown format {format!r}; expected one of {names}")
    return name


def infer_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """The format to write ``path`` in: ``format`` if given, else from the suffix.

    Parameters
    ----------
    path
        The ray file.
    format
        An explicit format name; it wins over the suffix.

    Returns
    -------
    str
        A key of :data:`FORMATS`: ``.txt`` gives ``"tracepro"``, ``.sdf`` and ``.dat``
        give ``"zemax"``, ``.tm25ray`` ``"tm25"``, ``.ray`` ``"lighttools"``, ``.npy``
        ``"npy"`` (case-insensitive).

    Raises
    ------
    OptionError
        (``--format``) if ``format`` is not a known name, or it is None and the suffix
        is not a known one.
    """
    if format is not None:
        return _known_name(format)
    names = ", ".join(sorted(FORMATS))
    p = Path(os.fspath(path))
    suffix = p.suffix.lower()
    table = _suffix_table()
    if suffix in table:
        return table[suffix]
    found = f"from its suffix {p.suffix!r}" if p.suffix else "which has no suffix"
    known = ", ".join(f"{s} ({n})" for s, n in sorted(table.items()))
    raise OptionError(
        "--format",
        f"cannot tell the ray-file format of {str(p)!r}{' ' if p.suffix else ', '}{found}; "
        f"use --format ({names}) or one of the suffixes {known}",
    )


def open_writer(
    path: str | os.PathLike[str], format: str | None = None, **kwargs: Any
) -> RayWriter:
    """Open a writer for ``path`` in ``format`` (or the format its suffix implies).

    Parameters
    ----------
    path
        The final file.
    format
        A key of :data:`FORMATS`, or None to infer it from the suffix.
    **kwargs
        Passed to the writer: ``description``, ``units``, ``metadata`` and the format's
        own options (e.g. Zemax ``ray_format``, TracePro ``wavelength_column``).

    Returns
    -------
    RayWriter
        An open writer; use it as a context manager.

    Raises
    ------
    OptionError
        If the format cannot be inferred or an option is invalid.
    RayFileError
        If the file cannot be created.
    """
    return FORMATS[infer_format(path, format)].writer(path, **kwargs)


def bytes_per_ray(format_name: str) -> int:
    """File bytes per ray of a format, as its writer writes with default options.

    For estimates of the file size before writing (``n_rays * bytes_per_ray(name)``;
    the header, at most a few tens of kB, is not counted).

    Parameters
    ----------
    format_name
        A key of :data:`FORMATS` (case-insensitive), e.g. from :func:`infer_format`.

    Returns
    -------
    int
        The format's :attr:`FormatSpec.bytes_per_ray`: ``zemax`` 32 (``.sdf``, format
        2; a flux-only ``.dat`` file takes 28), ``tm25`` 32 (28 for the
        single-wavelength variant), ``lighttools`` 32 (28 without wavelengths),
        ``npy`` 40, and ``tracepro`` 114 — an estimate for text: it is exact for the
        8 fixed-width columns specsource writes (100 bytes for 7 columns), while
        TracePro text from other tools varies.

    Raises
    ------
    OptionError
        (``--format``) if ``format_name`` is not a known format.
    """
    return FORMATS[_known_name(format_name)].bytes_per_ray


def _resolve(
    path: str | os.PathLike[str], format: str | None, *, strict: bool = False
) -> tuple[Path, FormatSpec]:
    """The file and the format to read it as: content first, then ``format``, then suffix.

    With ``strict``, a file whose content is recognised as another format than
    ``format`` is refused (OptionError naming ``--format``).
    """
    p = Path(os.fspath(path))
    explicit = infer_format(p, format) if format is not None else None
    try:
        size = p.stat().st_size
        if p.is_dir():
            raise RayFileError(p, "is a directory; expected a ray file")
        with open(p, "rb") as fh:
            head = fh.read(SNIFF_BYTES)
    except FileNotFoundError:
        raise RayFileError(p, "no such file") from None
    except OSError as exc:
        raise RayFileError(p, f"cannot read: {os_reason(exc)}") from exc
    if size == 0:
        raise RayFileError(
            p,
            "empty file (0 bytes); expected a Zemax, TracePro, TM-25, LightTools or .npy ray file",
        )
    for spec in FORMATS.values():
        if spec.reader.sniff(head, size):
            if strict and explicit is not None and spec.name != explicit:
                raise OptionError(
                    "--format",
                    f"{p} holds {spec.name} rays by its content, not {explicit}; expected a "
                    f"{explicit} file (or leave --format out to read it as {spec.name})",
                )
            return p, spec
    name = explicit or _suffix_table().get(p.suffix.lower())
    if name is not None:
        return p, FORMATS[name]
    raise RayFileError(
        p,
        f"not a recognised ray file (starts with bytes {head[:8].hex(' ')}); expected a "
        "Zemax source file (int32 1010 or 8675309 at offset 0), TracePro text (first line "
        "starting '!!' or '#'), TM-25 ('TM25'), LightTools ('LTRF') or a NumPy .npy file",
    )


def probe_rays(
    path: str | os.PathLike[str], format: str | None = None, *, strict: bool = False
) -> RayFileInfo:
    """Read a ray file's header (and its JSON sidecar), not its rays.

    Parameters
    ----------
    path
        The ray file.
    format
        Format to assume when the content is not recognised (it is otherwise sniffed).
    strict
        Read the file as ``format`` only: refuse a file whose content is another
        format's (``inspect --format``).

    Returns
    -------
    RayFileInfo
        Format, ray count, header fields, units and sidecar metadata.  Formats whose
        header does not state the flux units (TracePro text, ``.npy``) take them from
        the sidecar's ``"units"`` key when there is one.  A sidecar that does not match
        the file (name, size, SHA-256; :func:`~specsource.formats.check_sidecar`) is not
        used: ``metadata`` is None and ``sidecar_note`` says why (no warning is issued).

    Raises
    ------
    OptionError
        (``--format``) With ``strict``, if the content is another format's.
    RayFileError
        If the file is missing, empty, unrecognised, inconsistent or truncated.
    """
    p, spec = _resolve(path, format, strict=strict)
    info = spec.reader.probe(p)
    found = check_sidecar(p)
    info = dataclasses.replace(info, sidecar=found.path, sidecar_note=found.note)
    metadata = found.payload
    if metadata is not None:
        units = metadata.get("units")
        if info.units == "unknown" and units in UNITS:
            info = dataclasses.replace(info, units=units)
        info = dataclasses.replace(info, metadata=metadata)
    return info


def iter_rays(
    path: str | os.PathLike[str], chunk_rays: int = 1_000_000, format: str | None = None
) -> Iterator[RayBatch]:
    """Read a ray file in batches of at most ``chunk_rays`` rays (bounded memory).

    The header is checked when this is called, so a bad file raises here, not at the
    first ``next()``.

    Parameters
    ----------
    path
        The ray file.
    chunk_rays
        Largest batch; positive.
    format
        Format to assume when the content is not recognised.

    Returns
    -------
    Iterator[RayBatch]
        The rays, in file order, wavelengths in nm, positions in mm.

    Raises
    ------
    OptionError
        If ``chunk_rays`` is not a positive integer.
    RayFileError
        If the file is bad or truncated (a TracePro file whose ray lines run out early
        raises when the iteration reaches the end).
    """
    if (
        isinstance(chunk_rays, bool)
        or not isinstance(chunk_rays, int | np.integer)
        or chunk_rays < 1
    ):
        raise OptionError("chunk_rays", f"expected a positive integer, got {chunk_rays!r}")
    p, spec = _resolve(path, format)
    return spec.reader.iter_chunks(p, int(chunk_rays))


def read_rays(path: str | os.PathLike[str], format: str | None = None) -> RayBatch:
    """Read a whole ray file into one :class:`~specsource.rays.RayBatch`.

    Parameters
    ----------
    path
        The ray file (Zemax ``.sdf``/``.dat``, TracePro text, specsource ``.npy``).
    format
        Format to assume when the content is not recognised.

    Returns
    -------
    RayBatch
        Positions in mm, wavelengths in nm (0 where the file has none).

    Raises
    ------
    RayFileError
        If the file is missing, empty, unrecognised, inconsistent or truncated.
    """
    p, spec = _resolve(path, format)
    batches = list(spec.reader.iter_chunks(p, 1 << 62))
    if len(batches) == 1:
        return batches[0]
    return RayBatch.concatenate(batches)
