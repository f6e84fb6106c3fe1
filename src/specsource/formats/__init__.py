"""Ray-file writers and readers: TracePro, Zemax OpticStudio, IES TM-25, LightTools, ``.npy``.

=============  ======================  ====================================================
format         suffixes (for writing)  content
=============  ======================  ====================================================
``tracepro``   ``.txt``                text, 8-line header, ``x y z l m n flux λ_µm``
``zemax``      ``.sdf``, ``.dat``      binary, 208-byte header; ``.sdf`` spectral (format
                                       2, per-ray λ in µm, W), ``.dat`` flux only (format 0)
``tm25``       ``.tm25ray``            IES TM-25-13 binary, version 2013, per-ray λ in nm
                                       (or the single-wavelength variant)
``lighttools`` ``.ray``                LightTools binary ray data (``LTRF``), λ in nm
``npy``        ``.npy``                :data:`~specsource.rays.RAY_DTYPE` records, all fields
=============  ======================  ====================================================

Write with :func:`open_writer` (a context manager; atomic, streaming); read with
:func:`read_rays`, :func:`iter_rays` (bounded memory) or :func:`probe_rays` (header
only).  Readers recognise the format from the file's content, not its suffix.
:func:`bytes_per_ray` gives a format's file bytes per ray, for size estimates.

Modules: :mod:`~specsource.formats.writer` (the atomic streaming writer base),
:mod:`~specsource.formats.reader` (the reader bases), :mod:`~specsource.formats.registry`
(:data:`FORMATS` and the functions that dispatch through it),
:mod:`~specsource.formats.sidecar` (the JSON sidecar, bound to its file, and the
commit that renames both into place), :mod:`~specsource.formats.records`
(the float32 ray records the formats share), and one module per format.
"""

from __future__ import annotations

from specsource.formats._files import check_output
from specsource.formats.lighttools import LightToolsReader, LightToolsWriter
from specsource.formats.native import NpyReader, NpyWriter
from specsource.formats.reader import RayFileInfo, RayReader
from specsource.formats.registry import (
    FORMATS,
    FormatSpec,
    bytes_per_ray,
    infer_format,
    iter_rays,
    open_writer,
    probe_rays,
    read_rays,
    register_format,
)
from specsource.formats.sidecar import (
    SidecarCheck,
    SidecarWarning,
    check_sidecar,
    read_sidecar,
    sidecar_path,
    write_sidecar,
)
from specsource.formats.tm25 import TM25Reader, TM25Writer
from specsource.formats.tracepro import TraceProReader, TraceProWriter
from specsource.formats.writer import UNITS, RayWriter, WriteSummary
from specsource.formats.zemax import ZemaxReader, ZemaxWriter

__all__ = [
    "FORMATS",
    "UNITS",
    "FormatSpec",
    "LightToolsReader",
    "LightToolsWriter",
    "NpyReader",
    "NpyWriter",
    "RayFileInfo",
    "RayReader",
    "RayWriter",
    "SidecarCheck",
    "SidecarWarning",
    "TM25Reader",
    "TM25Writer",
    "TraceProReader",
    "TraceProWriter",
    "WriteSummary",
    "ZemaxReader",
    "ZemaxWriter",
    "bytes_per_ray",
    "check_output",
    "check_sidecar",
    "infer_format",
    "iter_rays",
    "open_writer",
    "probe_rays",
    "read_rays",
    "read_sidecar",
    "register_format",
    "sidecar_path",
    "write_sidecar",
]
