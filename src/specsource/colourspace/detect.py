"""Which colour space an image is in, decided in a fixed order, recording the rule that fired.

The order (``DESIGN.md`` §6), first match wins:

1. ``option`` — the user's ``--colourspace NAME`` (one of :func:`~specsource.
   colourspace.spaces.space_names`, ``"gamma G"``, ``"linear <space>"``, or any
   colour space of the OCIO configuration);
2. ``video`` — the video stream's colour tags (primaries and transfer), or
   ``cicp`` — a PNG ``cICP`` chunk (or another format's CICP tag);
3. ``icc`` — an embedded ICC profile: matrix/TRC profiles with our own reader,
   lookup-table (and CMYK) profiles with LittleCMS;
4. ``chrm`` — PNG ``cHRM`` (primaries and white) with ``gAMA`` (transfer), or
   ``gama`` — ``gAMA`` alone (Rec.709 primaries);
5. ``srgb`` — a PNG ``sRGB`` chunk;
6. ``chromaticities`` — OpenEXR ``chromaticities`` (linear), or ``interop`` — its
   ``colorInteropID``;
7. ``assumed`` — the format's default: sRGB for integer files, linear Rec.709 for
   float files, Rec.709 for video; :attr:`Detection.assumed` is True.

One refinement within PNG follows the PNG specification (§11.3.3.5: a decoder
that knows ``sRGB`` ignores ``gAMA`` and ``cHRM``): when an ``sRGB`` chunk is
present, the ``gAMA``/``cHRM`` that encoders write beside it for old decoders are
not used, so such a file is sRGB (rule ``srgb``), not gamma 2.2.

A rule whose data is present but unusable (an unreadable ICC profile, an
unsupported code point) is skipped, and why is said in :attr:`Detection.details`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from specsource.colourspace import spaces as sp
from specsource.colourspace import transfer as tf
from specsource.colourspace.cicp import cicp_space
from specsource.colourspace.spaces import ColourSpace
from specsource.errors import ImageError, OptionError

if TYPE_CHECKING:
    from specsource.colourspace.icc import ICCProfile
    from specsource.colourspace.ocio import OCIOSpace
    from specsource.imaging.image import Image

__all__ = ["RULES", "Detection", "detect_colourspace"]

#: Every rule, in the order they are tried.
RULES = (
    "option",
    "video",
    "cicp",
    "icc",
    "chrm",
    "gama",
    "srgb",
    "chromaticities",
    "interop",
    "assumed",
)


@dataclass(frozen=True, eq=False)
class Detection:
    """The colour space an image was found to be in, and how it was found.

    Parameters
    ----------
    name
        The space, e.g. ``"Adobe RGB (1998)"``, ``"sRGB"``, an ICC profile's
        description or an OCIO colour space name.
    rule
        Which rule fired (one of :data:`RULES`).
    transfer
        The transfer function's name (``"sRGB"``, ``"gamma 2.2"``, ``"PQ (SMPTE ST
        2084)"``, ``"ICC LUT (LittleCMS)"``, ``"OCIO"``...).
    primaries
        CIE xy of the red, green and blue primaries, when known.
    white
        CIE xy of the white point, when known.
    assumed
        True when no metadata said it (rule ``assumed``).
    details
        One line: what the rule read, and any rule that was skipped and why.
    space
        The colour space linearisation uses (``None`` for the LittleCMS and OCIO
        paths).
    method
        ``"matrix"`` (transfer + 3 x 3 matrix), ``"lcms"`` or ``"ocio"``.
    icc
        The parsed ICC profile, when the ``icc`` rule fired.
    icc_bytes
        The profile's bytes, for LittleCMS.
    ocio
        The OCIO colour space, for ``method == "ocio"``.
    """

    name: str
    rule: str
    transfer: str
    primaries: tuple[tuple[float, float], ...] | None
    white: tuple[float, float] | None
    assumed: bool
    details: str
    space: ColourSpace | None = field(default=None, repr=False)
    method: str = "matrix"
    icc: ICCProfile | None = field(default=None, repr=False)
    icc_bytes: bytes | None = field(default=None, repr=False)
    ocio: OCIOSpace | None = field(default=None, repr=False)

    @property
    def absolute(self) -> bool:
        """Whether the transfer decodes to absolute luminance (PQ, HLG)."""
        return self.space is not None and self.space.transfer.absolute

    def as_dict(self) -> dict[str, Any]:
        """The public fields as a JSON-friendly mapping."""
        return {
            "name": self.name,
            "rule": self.rule,
            "transfer": self.transfer,
            "primaries": None if self.primaries is None else [list(p) for p in self.primaries],
            "white": None if self.white is None else list(self.white),
            "assumed": self.assumed,
            "details": self.details,
            "method": self.method,
        }


def _from_space(
    space: ColourSpace, rule: str, details: str, notes: list[str], *, assumed: bool = False
) -> Detection:
    return Detection(
        name=space.name,
        rule=rule,
        transfer=space.transfer.name,
        primaries=tuple(tuple(map(float, p)) for p in space.primaries),  # type: ignore[misc]
        white=(float(space.white[0]), float(space.white[1])),
        assumed=assumed,
        details=_join(details, notes),
        space=space,
    )


def _join(details: str, notes: list[str]) -> str:
    if not notes:
        return details
    return f"{details}; skipped: {'; '.join(notes)}"


def _colour_count(image: Image) -> int:
    alpha = image.alpha_index
    return sum(1 for i in range(image.channels) if i != alpha)


def detect_colourspace(image: Image, *, override: str | ColourSpace | None = None) -> Detection:
    """Decide an image's colour space by the rules of this module, in order.

    Parameters
    ----------
    image
        A decoded image (its ``metadata`` holds what the file says).
    override
        The user's choice (``--colourspace``): a name as :func:`~specsource.
        colourspace.spaces.lookup_space` accepts it, an OCIO colour space name, or
        a :class:`~specsource.colourspace.spaces.ColourSpace`.

    Returns
    -------
    Detection

    Raises
    ------
    OptionError
        ``override`` names no colour space (the message lists the valid names).
    ImageError
        A CMYK image without an ICC profile (its colours are undefined).
    """
    notes: list[str] = []
    if override is not None:
        return _option(image, override)
    md = image.metadata
    grey = _colour_count(image) == 1
    cmyk = image.is_cmyk

    # 2. video stream tags / CICP
    if "video:color_primaries" in md:
        prim, trc = int(md["video:color_primaries"]), int(md["video:color_trc"])
        space, why = cicp_space(prim, trc)
        if space is not None and not cmyk:
            return _from_space(
                space,
                "video",
                f"video stream tags: primaries {prim}, transfer {trc}, matrix "
                f"{md.get('video:colorspace', '?')}, range {md.get('video:color_range', '?')}",
                notes,
            )
        notes.append(f"video tags ({why})")
    cicp = md.get("png:cICP", md.get("CICP"))
    if cicp is not None and not cmyk:
        try:
            codes = tuple(int(v) for v in cicp)
        except (TypeError, ValueError):
            codes = ()
        if len(codes) == 4:
            space, why = cicp_space(codes[0], codes[1])
            if space is not None and codes[2] == 0:
                return _from_space(
                    space, "cicp", f"CICP {codes[0]}/{codes[1]}/{codes[2]}/{codes[3]}", notes
                )
            notes.append(f"CICP {codes} ({why or f'matrix {codes[2]} is not RGB (0)'})")
        else:
            notes.append(f"CICP {cicp!r} (expected 4 codes)")

    # 3. embedded ICC profile
    icc_bytes = md.get("ICCProfile")
    if isinstance(icc_bytes, (bytes, bytearray)) and icc_bytes:
        found = _icc(bytes(icc_bytes), grey=grey, cmyk=cmyk, notes=notes)
        if found is not None:
            return found
    if cmyk:
        raise ImageError(
            image.path,
            "CMYK JPEG without a usable embedded CMYK ICC profile: its colours are "
            "undefined; convert it to RGB with the profile it was made for, or pass "
            "--colourspace to accept OpenImageIO's naive CMYK-to-RGB conversion",
        )

    # 4./5. PNG cHRM + gAMA, sRGB chunk
    srgb_chunk = md.get("png:sRGB")
    chrm = md.get("png:cHRM")
    gama = md.get("png:gAMA")
    if srgb_chunk is None and chrm is not None:
        c = tuple(float(v) for v in chrm)
        prims = ((c[2], c[3]), (c[4], c[5]), (c[6], c[7]))
        white = (c[0], c[1])
        if gama is not None:
            transfer = _gama_transfer(float(gama))
            how = f"gAMA {float(gama):.5g}"
        else:
            transfer = tf.SRGB
            how = "no gAMA: sRGB transfer assumed"
        space = sp.custom_space(None, prims, white, transfer)
        return _from_space(space, "chrm", f"PNG cHRM {tuple(round(v, 5) for v in c)}, {how}", notes)
    if srgb_chunk is None and gama is not None:
        transfer = _gama_transfer(float(gama))
        space = sp.custom_space(None, sp.P_709, sp.D65, transfer)
        return _from_space(
            space, "gama", f"PNG gAMA {float(gama):.5g}, no cHRM: Rec.709 primaries", notes
        )
    if srgb_chunk is not None:
        extra = (
            " (gAMA/cHRM beside it ignored, as the PNG specification says)"
            if (chrm is not None or gama is not None)
            else ""
        )
        return _from_space(
            sp.lookup_space("sRGB"),  # type: ignore[arg-type]
            "srgb",
            f"PNG sRGB chunk, rendering intent {int(srgb_chunk)}{extra}",
            notes,
        )

    # 6. EXR chromaticities / colorInteropID
    chroma = md.get("chromaticities")
    if chroma is not None:
        try:
            c = tuple(float(v) for v in chroma)
        except (TypeError, ValueError):
            c = ()
        if len(c) == 8 and all(0 < v < 1 for v in (c[7],)) and min(c[1], c[3], c[5]) > -1:
            transfer = tf.LINEAR if image.is_float else tf.SRGB
            prims = ((c[0], c[1]), (c[2], c[3]), (c[4], c[5]))
            white = (c[6], c[7])
            try:
                space = sp.custom_space(
                    f"{'linear' if image.is_float else 'sRGB-encoded'} custom primaries",
                    prims,
                    white,
                    transfer,
                )
                space.rgb_to_xyz()
            except Exception:
                notes.append(f"chromaticities {c} (not a valid set of primaries)")
            else:
                return _from_space(
                    space,
                    "chromaticities",
                    f"chromaticities {tuple(round(v, 5) for v in c)}",
                    notes,
                )
        else:
            notes.append(f"chromaticities {chroma!r} (expected 8 numbers)")
    interop = md.get("colorInteropID")
    if isinstance(interop, str) and interop.strip():
        space = sp.lookup_space(interop)
        if space is not None:
            return _from_space(space, "interop", f"colorInteropID {interop!r}", notes)
        ocio = _try_ocio(interop, notes)
        if ocio is not None:
            return _ocio_detection(ocio, "interop", f"colorInteropID {interop!r}", notes)
        notes.append(f"colorInteropID {interop!r} (unknown)")

    # 7. format default
    if image.format == "video" or "video:codec" in md:
        space = sp.lookup_space("Rec.709")
        why = "video without colour tags: Rec.709 assumed"
    elif image.is_float:
        space = sp.lookup_space("Linear sRGB")
        why = f"{image.format} float file without colour metadata: linear Rec.709 assumed"
    else:
        space = sp.lookup_space("sRGB")
        why = f"{image.format} {image.bit_depth}-bit file without colour metadata: sRGB assumed"
    assert space is not None
    return _from_space(space, "assumed", why, notes, assumed=True)


def _gama_transfer(file_gamma: float) -> tf.Transfer:
    """PNG ``gAMA`` stores the encoding exponent (0.45455 for gamma 2.2)."""
    g = 1.0 / file_gamma
    if abs(g - 1.0) < 1e-3:
        return tf.LINEAR
    return tf.gamma(round(g, 4))


def _option(image: Image, override: str | ColourSpace) -> Detection:
    if isinstance(override, ColourSpace):
        return _from_space(override, "option", "given by the caller", [])
    if not isinstance(override, str) or not override.strip():
        raise OptionError("--colourspace", f"expected a colour space name, got {override!r}")
    space = sp.lookup_space(override)
    if space is not None:
        return _from_space(space, "option", f"--colourspace {override!r}", [])
    notes: list[str] = []
    ocio = _try_ocio(override, notes)
    if ocio is not None:
        return _ocio_detection(ocio, "option", f"--colourspace {override!r} (OCIO)", [])
    names = ", ".join(sp.space_names())
    extra = f" ({notes[0]})" if notes else ""
    raise OptionError(
        "--colourspace",
        f"unknown colour space {override!r}; expected one of {names}, 'gamma G', "
        f"'linear <space>', or a colour space of the OCIO config{extra}",
    )


def _try_ocio(name: str, notes: list[str]) -> OCIOSpace | None:
    from specsource.colourspace.ocio import ocio_lookup

    try:
        return ocio_lookup(name)
    except OptionError as exc:
        notes.append(str(exc).split(": ", 1)[-1])
        return None


def _ocio_detection(ocio: OCIOSpace, rule: str, details: str, notes: list[str]) -> Detection:
    c = ocio.chromaticities
    return Detection(
        name=ocio.name,
        rule=rule,
        transfer="linear" if ocio.linear else "OCIO",
        primaries=None if c is None else ((c[0], c[1]), (c[2], c[3]), (c[4], c[5])),
        white=None if c is None else (c[6], c[7]),
        assumed=False,
        details=_join(f"{details}, OCIO config {ocio.config}", notes),
        method="ocio",
        ocio=ocio,
    )


def _known_curve(curve: tf.Transfer) -> tf.Transfer:
    """An ICC table or parametric curve that is a standard one (within 1e-4) named as it."""
    if curve.kind not in ("table", "para"):
        return curve
    for known in (tf.SRGB, tf.REC709, tf.ROMM):
        if tf.transfer_difference(curve, known) < 1e-4:
            return known
    return curve


def _icc(data: bytes, *, grey: bool, cmyk: bool, notes: list[str]) -> Detection | None:
    from specsource.colourspace.icc import parse_icc

    try:
        profile = parse_icc(data)
    except ValueError as exc:
        notes.append(f"embedded ICC profile ({exc})")
        return None
    desc = profile.description or "embedded ICC profile"
    label = f"ICC v{profile.version} {profile.device_class_name} profile {desc!r}"
    expected = "CMYK" if cmyk else ("GRAY" if grey else "RGB")
    if profile.colour_space != expected and not (grey and profile.colour_space == "RGB"):
        notes.append(f"{label} (colour space {profile.colour_space}, image is {expected})")
        return None
    if profile.pcs not in ("XYZ", "Lab"):
        notes.append(f"{label} (PCS {profile.pcs!r})")
        return None
    if profile.is_matrix_shaper and not profile.has_lut:
        assert profile.trc is not None
        if profile.colour_space == "GRAY":
            transfer = profile.trc[0]
            white = profile.white_xy()
            # Grey: only the curve and white matter (grey stays neutral); not an RGB name.
            space = ColourSpace(desc, sp.P_709, white, transfer)
            prims = None
        else:
            transfer = tf.per_channel(tuple(_known_curve(t) for t in profile.trc))
            try:
                prims = profile.primaries_xy()
                white = profile.white_xy()
                space = sp.custom_space(
                    desc, prims, white, transfer, matrix=profile.native_matrix()
                )
            except (ValueError, ZeroDivisionError, FloatingPointError) as exc:
                notes.append(f"{label} (bad colorants: {exc})")
                return None
        adaptation = {
            "chad": "un-adapted with chad",
            "bradford": "un-adapted with Bradford from D50 to wtpt",
            "none": "white D50",
        }[profile.adaptation]
        details = f"{label}, matrix/TRC, {adaptation}"
        if space.name != desc:
            details += f", matches {space.name}"
        d = _from_space(space, "icc", details, notes)
        return Detection(
            name=space.name,
            rule="icc",
            transfer=space.transfer.name,
            primaries=d.primaries if prims is not None else None,
            white=d.white,
            assumed=False,
            details=d.details,
            space=space,
            icc=profile,
            icc_bytes=data,
        )
    # Lookup-table profile: LittleCMS.
    try:
        from specsource.colourspace.lcms import _transform

        _transform(data, {"RGB": "RGB", "CMYK": "CMYK", "GRAY": "L"}[profile.colour_space])
    except (ValueError, KeyError) as exc:
        notes.append(f"{label} ({exc})")
        return None
    lut_white: tuple[float, float] | None
    try:
        lut_white = profile.white_xy()
    except (ValueError, ZeroDivisionError):
        lut_white = None
    return Detection(
        name=desc,
        rule="icc",
        transfer="ICC LUT (LittleCMS)",
        primaries=None,
        white=lut_white,
        assumed=False,
        details=_join(f"{label}, lookup-table profile converted by LittleCMS", notes),
        method="lcms",
        icc=profile,
        icc_bytes=data,
    )
