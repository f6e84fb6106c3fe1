"""ICC profiles: our own reader (and writer) for matrix/TRC profiles, v2 and v4.

OpenImageIO hands embedded profiles over as bytes (``ICCProfile``) without
interpreting them, and Pillow's ImageCms exposes the colorants but no tone curves
(``research/io_and_optics.md`` §2.3), so this module reads what a matrix/TRC
(matrix/shaper) profile holds:

- the header (version, device class, colour space, PCS, rendering intent, PCS
  illuminant) and the description (``desc`` of v2, ``mluc`` of v4);
- the colorants ``rXYZ``/``gXYZ``/``bXYZ`` (adapted to the D50 PCS), the media
  white point ``wtpt`` and the adaptation matrix ``chad``;
- the tone curves ``rTRC``/``gTRC``/``bTRC`` (or ``kTRC`` of a grey profile), of type
  ``curv`` (identity, gamma, or table) or ``para`` (types 0–4).

The colorants are un-adapted to the profile's own white: with ``chad`` when the
profile has one (v4 always does when its white is not D50), otherwise — a v2
profile whose ``wtpt`` is not D50 — with Bradford from the PCS illuminant to
``wtpt``.  Profiles built on lookup tables (``A2B0``/``A2B1``, CMYK, Lab...) are
recognised here and left to LittleCMS (:mod:`specsource.colourspace.lcms`).

:func:`build_profile` writes matrix/TRC profiles (RGB or grey, v2 or v4), for
test fixtures and for embedding the working space in output images.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from specsource.colourspace import transfer as tf

if TYPE_CHECKING:
    from specsource.colourspace.transfer import Transfer

__all__ = [
    "BRADFORD",
    "ICC_D50",
    "ICCProfile",
    "assemble_profile",
    "bradford",
    "build_profile",
    "parse_icc",
]

#: The ICC PCS illuminant (D50) as the ICC specification writes it, XYZ.
ICC_D50 = np.array([0.9642, 1.0, 0.8249])

#: The Bradford cone response matrix.
BRADFORD = np.array(
    [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]]
)

#: Tags holding lookup-table transforms from device to PCS.
LUT_TAGS = ("A2B0", "A2B1", "A2B2", "D2B0", "D2B1", "D2B2")

_MAX_TAGS = 1024
_MAX_CURVE = 1 << 20

_CLASSES = {
    "scnr": "input",
    "mntr": "display",
    "prtr": "output",
    "link": "device link",
    "spac": "colour space",
    "abst": "abstract",
    "nmcl": "named colour",
}


@dataclass(frozen=True, eq=False)
class ICCProfile:
    """What an ICC profile says, as far as colour management here needs it.

    Parameters
    ----------
    version
        Profile version, e.g. ``"4.3"`` or ``"2.1"``.
    device_class
        Header signature: ``"mntr"`` (display), ``"scnr"``, ``"prtr"``, ``"spac"``...
    colour_space
        Data colour space signature, stripped: ``"RGB"``, ``"GRAY"``, ``"CMYK"``...
    pcs
        Profile connection space: ``"XYZ"`` or ``"Lab"``.
    rendering_intent
        Header rendering intent (0 perceptual, 1 relative colorimetric,
        2 saturation, 3 absolute colorimetric).
    pcs_illuminant
        Header PCS illuminant, XYZ (D50).
    description
        The profile description (``desc`` or ``mluc``), ``""`` when absent.
    tags
        Signatures of the tags present.
    media_white
        ``wtpt``, XYZ, or ``None``.
    chad
        ``chad`` matrix (3 x 3) or ``None``.
    colorants
        Matrix whose columns are ``rXYZ``, ``gXYZ``, ``bXYZ`` (D50-adapted), or ``None``.
    trc
        Tone curves (one per device channel: three for RGB, one ``kTRC`` for grey),
        or ``None``.
    size
        Profile size in bytes.
    """

    version: str
    device_class: str
    colour_space: str
    pcs: str
    rendering_intent: int
    pcs_illuminant: np.ndarray = field(repr=False)
    description: str
    tags: tuple[str, ...]
    media_white: np.ndarray | None = field(default=None, repr=False)
    chad: np.ndarray | None = field(default=None, repr=False)
    colorants: np.ndarray | None = field(default=None, repr=False)
    trc: tuple[Transfer, ...] | None = field(default=None, repr=False)
    size: int = 0

    @property
    def major_version(self) -> int:
        """Major version number (2 or 4)."""
        return int(self.version.split(".")[0])

    @property
    def device_class_name(self) -> str:
        """``"display"``, ``"input"``, ``"output"``, ``"colour space"``..."""
        return _CLASSES.get(self.device_class, self.device_class)

    @property
    def has_lut(self) -> bool:
        """Whether the profile has a device → PCS lookup table (``A2B0``/``A2B1``...)."""
        return any(t in self.tags for t in LUT_TAGS)

    @property
    def is_matrix_shaper(self) -> bool:
        """Whether it is an RGB matrix/TRC or a grey TRC profile (no LUT needed)."""
        if self.trc is None:
            return False
        if self.colour_space == "RGB":
            return self.colorants is not None and len(self.trc) == 3
        return self.colour_space == "GRAY" and len(self.trc) == 1

    @property
    def adaptation(self) -> str:
        """How the colorants are un-adapted: ``"chad"``, ``"bradford"`` (v2 from D50) or ``"none"``."""
        if self.chad is not None:
            return "chad"
        if self.media_white is not None and not _close_white(self.media_white, self.pcs_illuminant):
            return "bradford"
        return "none"

    def native_matrix(self) -> np.ndarray:
        """Device RGB → XYZ under the profile's own white (colorants un-adapted), 3 x 3."""
        if self.colorants is None:
            raise ValueError("ICC profile has no rXYZ/gXYZ/bXYZ colorants")
        how = self.adaptation
        if how == "chad":
            assert self.chad is not None
            return np.linalg.solve(self.chad, self.colorants)
        if how == "bradford":
            assert self.media_white is not None
            return bradford(self.pcs_illuminant, self.media_white) @ self.colorants
        return self.colorants.copy()

    def native_white(self) -> np.ndarray:
        """The profile's own white, XYZ with ``Y = 1``."""
        if self.colorants is not None:
            w = self.native_matrix().sum(axis=1)
        elif self.chad is not None and self.media_white is not None:
            w = np.linalg.solve(self.chad, self.media_white)
        elif self.media_white is not None:
            w = self.media_white
        else:
            w = self.pcs_illuminant
        return np.asarray(w, dtype=np.float64) / float(w[1])

    def primaries_xy(
        self,
    ) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """CIE xy of the un-adapted red, green and blue colorants."""
        m = self.native_matrix()
        r, g, b = ((float(c[0] / c.sum()), float(c[1] / c.sum())) for c in m.T)
        return r, g, b

    def white_xy(self) -> tuple[float, float]:
        """CIE xy of the profile's own white."""
        w = self.native_white()
        return (float(w[0] / w.sum()), float(w[1] / w.sum()))


def _close_white(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.max(np.abs(np.asarray(a) - np.asarray(b))) < 2e-3)


def bradford(source_xyz: np.ndarray, target_xyz: np.ndarray) -> np.ndarray:
    """Bradford chromatic adaptation matrix from one white (XYZ) to another."""
    src = BRADFORD @ np.asarray(source_xyz, dtype=np.float64)
    dst = BRADFORD @ np.asarray(target_xyz, dtype=np.float64)
    return np.linalg.solve(BRADFORD, np.diag(dst / src) @ BRADFORD)


# --------------------------------------------------------------------------- reading


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def need(self, offset: int, n: int, what: str) -> bytes:
        if offset < 0 or n < 0 or offset + n > len(self.data):
            raise ValueError(f"ICC profile truncated: {what} needs bytes {offset}-{offset + n}")
        return self.data[offset : offset + n]

    def u32(self, offset: int, what: str) -> int:
        return int(struct.unpack(">I", self.need(offset, 4, what))[0])

    def s15f16(self, offset: int, n: int, what: str) -> np.ndarray:
        raw = self.need(offset, 4 * n, what)
        return np.array(struct.unpack(f">{n}i", raw), dtype=np.float64) / 65536.0


def parse_icc(data: bytes) -> ICCProfile:
    """Read an ICC profile.

    Parameters
    ----------
    data
        The profile's bytes (as embedded in PNG ``iCCP``, JPEG APP2 or TIFF).

    Returns
    -------
    ICCProfile

    Raises
    ------
    ValueError
        The bytes are not an ICC profile, or a tag this module reads is corrupt;
        the message is one line.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"ICC profile must be bytes, got {type(data).__name__}")
    data = bytes(data)
    r = _Reader(data)
    if len(data) < 132:
        raise ValueError(f"ICC profile is {len(data)} bytes; expected at least 132 (header)")
    if data[36:40] != b"acsp":
        raise ValueError("not an ICC profile (no 'acsp' signature at byte 36)")
    size = r.u32(0, "header")
    major, minor = data[8], data[9] >> 4
    device_class = _sig(data[12:16])
    colour_space = _sig(data[16:20])
    pcs = _sig(data[20:24])
    intent = r.u32(64, "header") & 0xFFFF
    illuminant = r.s15f16(68, 3, "PCS illuminant")
    if not np.all(np.isfinite(illuminant)) or illuminant[1] <= 0:
        illuminant = ICC_D50.copy()
    count = r.u32(128, "tag count")
    if count > _MAX_TAGS:
        raise ValueError(f"ICC profile claims {count} tags; expected at most {_MAX_TAGS}")
    table: dict[str, bytes] = {}
    for i in range(count):
        entry = r.need(132 + 12 * i, 12, "tag table")
        sig_raw, off, n = struct.unpack(">4sII", entry)
        sig = sig_raw.decode("latin-1")
        table[sig] = r.need(off, n, f"tag '{sig}'")

    def xyz(sig: str) -> np.ndarray | None:
        t = table.get(sig)
        if t is None:
            return None
        if t[:4] != b"XYZ ":
            raise ValueError(f"ICC tag '{sig}' has type {t[:4]!r}; expected 'XYZ '")
        return _Reader(t).s15f16(8, 3, f"tag '{sig}'")

    chad = None
    if "chad" in table:
        t = table["chad"]
        if t[:4] != b"sf32":
            raise ValueError(f"ICC tag 'chad' has type {t[:4]!r}; expected 'sf32'")
        chad = _Reader(t).s15f16(8, 9, "tag 'chad'").reshape(3, 3)
        if not np.all(np.isfinite(chad)) or abs(np.linalg.det(chad)) < 1e-9:
            raise ValueError("ICC tag 'chad' is a singular matrix")

    colorants = None
    cols = [xyz(s) for s in ("rXYZ", "gXYZ", "bXYZ")]
    if all(c is not None for c in cols):
        colorants = np.stack(cols, axis=1)  # type: ignore[arg-type]
        if abs(np.linalg.det(colorants)) < 1e-9:
            raise ValueError("ICC colorants rXYZ/gXYZ/bXYZ are linearly dependent")

    trc: tuple[Transfer, ...] | None = None
    if colour_space == "GRAY" and "kTRC" in table:
        trc = (_curve(table["kTRC"], "kTRC"),)
    elif all(s in table for s in ("rTRC", "gTRC", "bTRC")):
        trc = tuple(_curve(table[s], s) for s in ("rTRC", "gTRC", "bTRC"))

    return ICCProfile(
        version=f"{major}.{minor}",
        device_class=device_class,
        colour_space=colour_space,
        pcs=pcs,
        rendering_intent=intent,
        pcs_illuminant=illuminant,
        description=_description(table),
        tags=tuple(table),
        media_white=xyz("wtpt"),
        chad=chad,
        colorants=colorants,
        trc=trc,
        size=size,
    )


def _sig(raw: bytes) -> str:
    return raw.decode("latin-1").strip("\x00 ")


def _curve(t: bytes, sig: str) -> Transfer:
    r = _Reader(t)
    kind = t[:4]
    if kind == b"curv":
        n = r.u32(8, f"tag '{sig}'")
        if n > _MAX_CURVE:
            raise ValueError(f"ICC tag '{sig}' claims {n} curve entries")
        if n == 0:
            return tf.LINEAR
        raw = r.need(12, 2 * n, f"tag '{sig}'")
        values = np.frombuffer(raw, dtype=">u2").astype(np.float64)
        if n == 1:
            g = values[0] / 256.0
            if g <= 0:
                raise ValueError(f"ICC tag '{sig}' has gamma {g}")
            return tf.gamma(g)
        return tf.icc_table(values / 65535.0)
    if kind == b"para":
        ftype = int(struct.unpack(">H", r.need(8, 2, f"tag '{sig}'"))[0])
        if ftype not in tf.PARA_COUNTS:
            raise ValueError(f"ICC tag '{sig}' has parametric curve type {ftype}; expected 0-4")
        params = r.s15f16(12, tf.PARA_COUNTS[ftype], f"tag '{sig}'")
        if not np.all(np.isfinite(params)) or params[0] <= 0 or (ftype > 0 and params[1] == 0):
            raise ValueError(f"ICC tag '{sig}' has invalid parameters {params.tolist()}")
        return tf.icc_parametric(ftype, tuple(float(p) for p in params))
    raise ValueError(f"ICC tag '{sig}' has type {kind!r}; expected 'curv' or 'para'")


def _description(table: dict[str, bytes]) -> str:
    t = table.get("desc")
    if t is None:
        return ""
    try:
        if t[:4] == b"desc":
            n = struct.unpack(">I", t[8:12])[0]
            return t[12 : 12 + n].split(b"\x00")[0].decode("latin-1").strip()
        if t[:4] == b"mluc":
            records, rec_size = struct.unpack(">II", t[8:16])
            if records < 1 or rec_size < 12:
                return ""
            best = ""
            for i in range(min(records, 64)):
                lang, _country, n, off = struct.unpack(
                    ">2s2sII", t[16 + rec_size * i : 28 + rec_size * i]
                )
                text = t[off : off + n].decode("utf-16-be", "replace").split("\x00")[0].strip()
                if not best or lang == b"en":
                    best = text
                    if lang == b"en":
                        break
            return best
        if t[:4] == b"text":
            return t[8:].split(b"\x00")[0].decode("latin-1").strip()
    except (struct.error, UnicodeDecodeError):
        return ""
    return ""


# --------------------------------------------------------------------------- writing


def _s15f16(values: np.ndarray | list[float] | tuple[float, ...]) -> bytes:
    out = []
    for v in np.asarray(values, dtype=np.float64).reshape(-1):
        out.append(round(float(v) * 65536.0))
    return struct.pack(f">{len(out)}i", *out)


def _xyz_tag(xyz: np.ndarray) -> bytes:
    return b"XYZ \x00\x00\x00\x00" + _s15f16(xyz)


def _curve_tag(transfer: Transfer, table_size: int = 4096) -> bytes:
    kind = transfer.kind
    if kind == "linear":
        return b"curv\x00\x00\x00\x00" + struct.pack(">I", 0)
    if kind == "gamma":
        g = transfer.params[0]
        if abs(g * 256 - round(g * 256)) < 1e-9 and g * 256 < 65536:
            return b"curv\x00\x00\x00\x00" + struct.pack(">IH", 1, round(g * 256)) + b"\x00\x00"
        return b"para\x00\x00\x00\x00" + struct.pack(">HH", 0, 0) + _s15f16([g])
    if kind == "srgb":
        params = (2.4, 1 / 1.055, 0.055 / 1.055, 1 / 12.92, 0.04045)
        return b"para\x00\x00\x00\x00" + struct.pack(">HH", 3, 0) + _s15f16(params)
    if kind == "para":
        ftype = int(transfer.params[0])
        return b"para\x00\x00\x00\x00" + struct.pack(">HH", ftype, 0) + _s15f16(transfer.params[1:])
    if transfer.absolute or kind == "per-channel":
        raise ValueError(f"cannot write the {transfer.name} transfer as one ICC curve")
    if kind == "table" and transfer.table is not None:
        values = transfer.table
    else:
        values = transfer.decode_channels(np.linspace(0.0, 1.0, table_size))
    codes = np.clip(np.round(np.asarray(values) * 65535.0), 0, 65535).astype(">u2")
    pad = b"\x00\x00" if len(codes) % 2 else b""
    return b"curv\x00\x00\x00\x00" + struct.pack(">I", len(codes)) + codes.tobytes() + pad


def _desc_tag(text: str, version: int) -> bytes:
    if version >= 4:
        encoded = text.encode("utf-16-be")
        body = struct.pack(">II", 1, 12) + b"enUS" + struct.pack(">II", len(encoded), 28)
        return b"mluc\x00\x00\x00\x00" + body + encoded
    ascii_ = text.encode("latin-1", "replace") + b"\x00"
    return (
        b"desc\x00\x00\x00\x00"
        + struct.pack(">I", len(ascii_))
        + ascii_
        + struct.pack(">II", 0, 0)  # no Unicode description
        + struct.pack(">HB", 0, 0)
        + b"\x00" * 67  # no ScriptCode description
    )


def _text_tag(text: str, version: int) -> bytes:
    if version >= 4:
        return _desc_tag(text, version)
    return b"text\x00\x00\x00\x00" + text.encode("latin-1", "replace") + b"\x00"


def _xyz_of(xy: tuple[float, float]) -> np.ndarray:
    x, y = xy
    return np.array([x / y, 1.0, (1.0 - x - y) / y])


def build_profile(
    primaries: tuple[tuple[float, float], ...] | None,
    white: tuple[float, float],
    transfer: Transfer | tuple[Transfer, ...],
    *,
    description: str = "specsource profile",
    version: int = 4,
    chad: bool | None = None,
    matrix: np.ndarray | None = None,
) -> bytes:
    """Write a matrix/TRC ICC display profile (RGB, or grey when ``primaries`` is None).

    Parameters
    ----------
    primaries
        CIE xy of the red, green and blue primaries; ``None`` for a grey profile.
    white
        CIE xy of the white point.
    transfer
        Tone curve, or one per channel.  Linear, gamma, sRGB and ICC ``para``
        curves are written exactly (``curv`` gamma or ``para``); others as a
        4096-entry ``curv`` table.
    description
        The profile description.
    version
        4 (ICC v4.3, ``mluc`` description, ``wtpt`` = D50, ``chad``) or 2 (v2.1,
        ``desc``, ``wtpt`` = the white point).
    chad
        Whether to write a ``chad`` tag (default: always for v4, never for v2).
    matrix
        RGB → XYZ under ``white`` (default: derived from the primaries).

    Returns
    -------
    bytes
        The profile.
    """
    if version not in (2, 4):
        raise ValueError(f"ICC version must be 2 or 4, got {version!r}")
    with_chad = (version == 4) if chad is None else chad
    w_xyz = _xyz_of(white)
    adapt = bradford(w_xyz, ICC_D50)
    curves = transfer if isinstance(transfer, tuple) else (transfer,)
    tags: list[tuple[bytes, bytes]] = [
        (b"desc", _desc_tag(description, version)),
        (b"cprt", _text_tag("No copyright, use freely", version)),
        (b"wtpt", _xyz_tag(ICC_D50 if version == 4 else w_xyz)),
    ]
    if primaries is not None:
        if matrix is None:
            p = np.array([_xyz_of(xy) for xy in primaries]).T
            s = np.linalg.solve(p, w_xyz)
            matrix = p * s
        d50 = adapt @ np.asarray(matrix, dtype=np.float64)
        for sig, col in zip((b"rXYZ", b"gXYZ", b"bXYZ"), d50.T, strict=True):
            tags.append((sig, _xyz_tag(col)))
        rgb = curves if len(curves) == 3 else curves * 3
        shared: dict[int, bytes] = {}
        for sig, curve in zip((b"rTRC", b"gTRC", b"bTRC"), rgb, strict=True):
            tags.append((sig, shared.setdefault(id(curve), _curve_tag(curve))))
        colour_space = b"RGB "
    else:
        tags.append((b"kTRC", _curve_tag(curves[0])))
        colour_space = b"GRAY"
    if with_chad:
        tags.append((b"chad", b"sf32\x00\x00\x00\x00" + _s15f16(adapt)))
    return assemble_profile(tags, colour_space, b"XYZ ", version)


def assemble_profile(
    tags: list[tuple[bytes, bytes]],
    colour_space: bytes,
    pcs: bytes,
    version: int,
    device_class: bytes = b"mntr",
) -> bytes:
    """Header + tag table + tag data (4-byte aligned, identical data shared)."""
    offset = 128 + 4 + 12 * len(tags)
    blobs: list[bytes] = []
    placed: dict[bytes, tuple[int, int]] = {}
    entries = []
    for sig, data in tags:
        if data not in placed:
            placed[data] = (offset, len(data))
            padded = data + b"\x00" * (-len(data) % 4)
            blobs.append(padded)
            offset += len(padded)
        off, n = placed[data]
        entries.append(struct.pack(">4sII", sig, off, n))
    body = struct.pack(">I", len(tags)) + b"".join(entries) + b"".join(blobs)
    size = 128 + len(body)
    ver = b"\x04\x30\x00\x00" if version >= 4 else b"\x02\x10\x00\x00"
    header = (
        struct.pack(">I", size)
        + b"\x00\x00\x00\x00"  # preferred CMM
        + ver
        + device_class
        + colour_space
        + pcs
        + struct.pack(">6H", 2026, 1, 1, 0, 0, 0)
        + b"acsp"
        + b"\x00\x00\x00\x00"  # platform
        + b"\x00\x00\x00\x00"  # flags
        + b"\x00" * 8  # manufacturer, model
        + b"\x00" * 8  # attributes
        + struct.pack(">I", 0)  # perceptual intent
        + _s15f16(ICC_D50)
        + b"\x00\x00\x00\x00"  # creator
        + b"\x00" * 16  # profile ID (not computed)
        + b"\x00" * 28
    )
    assert len(header) == 128
    return header + body
