"""The options of ``specsource convert``, declared once.

:data:`OPTIONS` lists every option of a conversion job: its name (CLI ``--name``, TOML key
``name``, :func:`specsource.config.build_config` key), the :class:`~specsource.config.ConvertConfig`
group (stage) it lands in, its type, unit, default and help text, and the help panel (and
section of ``docs/options.md``) it belongs to.  :data:`COMMAND_OPTIONS` adds the options of the
command itself (``-o``, ``--config``, ``--frame``...), which are not part of the job.

From this table come the typer parameters of ``convert`` (and the shared aliases of
:mod:`specsource.cli._options`), the TOML keys, :meth:`ConvertConfig.to_dict
<specsource.config.ConvertConfig.to_dict>` and the tables of ``docs/options.md``
(:func:`options_markdown`; ``python -m specsource.options docs/options.md`` rewrites them).

This module is light (no numpy, no typer): the command line imports it at start-up.
"""

from __future__ import annotations

import re
import sys
from dataclasses import KW_ONLY, dataclass
from pathlib import Path

__all__ = [
    "COLOUR_PANEL",
    "COMMAND_OPTIONS",
    "MODES",
    "OPTIONS",
    "OPTION_NAMES",
    "OUTPUT_PANEL",
    "PANELS",
    "RGB3_PANEL",
    "SCENE_PANEL",
    "SPECTRUM_PANEL",
    "TARGET_PANEL",
    "Option",
    "cli_help",
    "entries",
    "options_markdown",
    "update_options_doc",
]

#: Conversion modes: ``spectral`` (default) and the manual's ``rgb3``.
MODES = ("spectral", "rgb3")

OUTPUT_PANEL = "Output"
SCENE_PANEL = "Scene"
TARGET_PANEL = "Target"
SPECTRUM_PANEL = "Spectral mode"
COLOUR_PANEL = "Colour management (spectral mode)"
RGB3_PANEL = "Rays (three-colour mode)"

#: Help panels of ``convert --help``, in order; each is one table of ``docs/options.md``.
PANELS = (OUTPUT_PANEL, SCENE_PANEL, TARGET_PANEL, SPECTRUM_PANEL, COLOUR_PANEL, RGB3_PANEL)


@dataclass(frozen=True)
class Option:
    """One option: its spelling, where it lands, and how the CLI and the docs show it.

    Attributes
    ----------
    name
        Option name without dashes (CLI ``--name``, TOML key ``name``).
    group
        The :class:`~specsource.config.ConvertConfig` field holding it (``"top"`` for
        ConvertConfig itself; ``"command"`` for an option of the command, not of the job).
    attr
        Attribute within the group (for ``"command"``: the command's parameter name).
    kind
        How a TOML value is read: ``"number"``, ``"triple"``, ``"str"``, ``"bool"`` or ``"any"``.
    modes
        The modes it applies to.
    pytype
        Python type of the command-line value (``str``, ``int``, ``float``, ``bool``, ``Path``).
    help
        What it means: one phrase without a final full stop (Markdown backticks allowed;
        the command line shows them bare).
    unit
        Unit or kind of value (``"mm"``, ``"nm"``, ``"rays"``...), or ``""``.
    choices
        The values it takes, where they are a fixed list.
    default
        The default as shown in ``--help`` and the docs; ``""`` for none.
    panel
        Help panel of ``convert --help`` and table of ``docs/options.md`` (:data:`PANELS`).
    metavar
        Placeholder of the value on the command line (``"X,Y,Z"``), or None for the type's.
    flags
        Short spellings (``("-o",)``).
    details
        More explanation, for the docs only (sentences).
    required
        Whether the command needs it.
    """

    name: str
    group: str
    attr: str
    kind: str
    modes: tuple[str, ...] = MODES
    _: KW_ONLY
    pytype: type = str
    help: str = ""
    unit: str = ""
    choices: tuple[str, ...] = ()
    default: str = ""
    panel: str = OUTPUT_PANEL
    metavar: str | None = None
    flags: tuple[str, ...] = ()
    details: str = ""
    required: bool = False


_SPECTRAL = ("spectral",)
_RGB3 = ("rgb3",)
_XYZ = "X,Y,Z"

#: Every option of a job, once: its name, the stage that takes it, the modes it applies to,
#: and its help.  (``rays-per-pixel`` is listed once a mode: it means different things.)
OPTIONS: tuple[Option, ...] = (
    Option(
        "mode", "top", "mode", "str",
        choices=MODES, default="spectral",
        help="The conversion: the scene's spectrum, or the manual's three-colour algorithm",
        details="The physics is in [spectral.md](spectral.md).",
    ),
    Option(
        "format", "top", "format", "str",
        choices=("tracepro", "zemax", "tm25", "lighttools", "npy"), default="from the suffix",
        help="Output format",
        details="`.sdf` is Zemax spectral (format 2), `.dat` Zemax flux-only (format 0).",
    ),
    Option(
        "scene-width", "scene", "width_mm", "number",
        pytype=float, unit="mm", default="3000, or from the height and the image aspect",
        help="Full width `W` of the scene", panel=SCENE_PANEL,
    ),
    Option(
        "scene-height", "scene", "height_mm", "number",
        pytype=float, unit="mm", default="from the width and the image aspect, square pixels",
        help="Full height `H` of the scene", panel=SCENE_PANEL,
    ),
    Option(
        "scene-origin", "scene", "origin_mm", "triple",
        unit="mm", metavar=_XYZ, default="0,0,-10000",
        help="Centre `O` of the scene", panel=SCENE_PANEL,
    ),
    Option(
        "scene-normal", "scene", "normal", "triple",
        metavar=_XYZ, default="0,0,1",
        help="Normal `n̂` of the scene plane", panel=SCENE_PANEL,
    ),
    Option(
        "scene-up", "scene", "up", "triple",
        metavar=_XYZ, default="0,1,0",
        help="Up direction `û` in the scene, made orthogonal to `n̂`", panel=SCENE_PANEL,
    ),
    Option(
        "target", "target", "shape", "str",
        choices=("circle", "rectangle"), default="circle",
        help="Shape of the target", panel=TARGET_PANEL,
    ),
    Option(
        "target-center", "target", "center_mm", "triple",
        unit="mm", metavar=_XYZ, default="0,0,8",
        help="Centre `C` of the target", panel=TARGET_PANEL,
    ),
    Option(
        "target-normal", "target", "normal", "triple",
        metavar=_XYZ, default="0,0,1",
        help="Normal `n̂ₐ` of the target", panel=TARGET_PANEL,
    ),
    Option(
        "target-up", "target", "up", "triple",
        metavar=_XYZ, default="0,1,0",
        help="Up of a rectangle; a circle ignores it", panel=TARGET_PANEL,
    ),
    Option(
        "target-radius", "target", "radius_mm", "number",
        pytype=float, unit="mm", default="50",
        help="Radius of a circle", panel=TARGET_PANEL,
    ),
    Option(
        "target-width", "target", "width_mm", "number",
        pytype=float, unit="mm",
        help="Rectangle width along `n̂ₐ × ûₐ`; required for a rectangle", panel=TARGET_PANEL,
    ),
    Option(
        "target-height", "target", "height_mm", "number",
        pytype=float, unit="mm",
        help="Rectangle height along `ûₐ`; required for a rectangle", panel=TARGET_PANEL,
    ),
    Option(
        "rays-per-pixel", "rgb3", "rays_per_pixel", "number", _RGB3,
        pytype=float, unit="whole rays", default="10", panel=RGB3_PANEL,
        help="`M`, the rays per pixel and channel at code value 255",
        details="A code value `C > 0` gets `max(1, ⌊C·M/255 + ½⌋)` rays.",
    ),
    Option(
        "wavelengths-nm", "rgb3", "wavelengths_nm", "triple", _RGB3,
        unit="nm", metavar="R,G,B", default="611,549,464", panel=RGB3_PANEL,
        help="Wavelengths of the red, green and blue rays",
        details="They are the dominant wavelengths of the sRGB primaries.",
    ),
    Option(
        "weights", "rgb3", "weights", "triple", _RGB3,
        metavar="R,G,B", default="1,1,1", panel=RGB3_PANEL,
        help="Channel weights `w_c` multiplying each channel's flux",
    ),
    Option(
        "luminance-scale", "rgb3", "luminance_scale", "number", _RGB3,
        pytype=float, default="1", panel=RGB3_PANEL,
        help="`k` in `L(C) = k·(C/255)^γ + L0`",
    ),
    Option(
        "luminance-gamma", "rgb3", "luminance_gamma", "number", _RGB3,
        pytype=float, default="1", panel=RGB3_PANEL,
        help="`γ` in `L(C)`, positive",
    ),
    Option(
        "luminance-offset", "rgb3", "luminance_offset", "number", _RGB3,
        pytype=float, default="0", panel=RGB3_PANEL,
        help="`L0` in `L(C)`",
        details="A channel whose `w_c·L(C)` is not positive gets no rays.",
    ),
    Option(
        "rays-per-pixel", "budget", "rays_per_pixel", "number", _SPECTRAL,
        pytype=float, unit="rays", default="10", panel=SPECTRUM_PANEL,
        help="Mean rays per lit pixel",
        details="Rays are allocated in proportion to pixel power.",
    ),
    Option(
        "rays", "budget", "rays", "number", _SPECTRAL,
        pytype=int, unit="rays", panel=SPECTRUM_PANEL,
        help="Total rays, instead of `--rays-per-pixel`",
    ),
    Option(
        "min-rays-per-pixel", "budget", "min_rays_per_pixel", "number", _SPECTRAL,
        pytype=int, unit="rays", default="0", panel=SPECTRUM_PANEL,
        help="At least this many rays for every lit pixel",
    ),
    Option(
        "bands", "wavelengths", "bands", "any", _SPECTRAL,
        metavar="N|auto", default="`--continuous`", panel=SPECTRUM_PANEL,
        help="`N` uniform bands with exact colour, or `auto`: the fewest bands for `--tolerance`",
    ),
    Option(
        "continuous", "wavelengths", "continuous", "bool", _SPECTRAL,
        pytype=bool, default="on, unless `--bands` is given", panel=SPECTRUM_PANEL,
        help="Each ray draws its wavelength from its pixel's spectrum",
    ),
    Option(
        "tolerance", "wavelengths", "tolerance", "number", _SPECTRAL,
        pytype=float, unit="relative", default="0.05", panel=SPECTRUM_PANEL,
        help="`--bands auto`: largest relative spectral error",
    ),
    Option(
        "wavelength-range", "wavelengths", "range_nm", "any", _SPECTRAL,
        unit="nm", metavar="MIN,MAX", default="380,780", panel=SPECTRUM_PANEL,
        help="Wavelengths, within 360–830",
    ),
    Option(
        "method", "upsampling", "method", "str", _SPECTRAL,
        choices=("jakob2019", "mallett2019", "otsu2018", "smits1999"), default="jakob2019",
        panel=SPECTRUM_PANEL,
        help="Spectral upsampling method",
        details="See [spectral.md](spectral.md).",
    ),
    Option(
        "refine", "upsampling", "refine", "number", _SPECTRAL,
        pytype=int, unit="steps", default="0", panel=SPECTRUM_PANEL,
        help="`jakob2019`: Gauss–Newton refinement steps",
    ),
    Option(
        "interpretation", "upsampling", "interpretation", "str", _SPECTRAL,
        choices=("emission", "reflectance"), default="emission", panel=SPECTRUM_PANEL,
        help="RGB as emitted light, or as reflectance lit by `--illuminant`",
    ),
    Option(
        "illuminant", "upsampling", "illuminant", "str", _SPECTRAL,
        unit="name", default="D65", panel=SPECTRUM_PANEL,
        help="Reflectance: the scene illuminant: `D65`, `A`, `FL2`, `LED-B1`...",
    ),
    Option(
        "sampler", "sampling", "sampler", "str", _SPECTRAL,
        choices=("stratified", "random"), default="stratified", panel=SPECTRUM_PANEL,
        help="Per-pixel Latin hypercube, or independent draws",
    ),
    Option(
        "colourspace", "colour", "colourspace", "str", _SPECTRAL,
        unit="name", default="detected", panel=COLOUR_PANEL,
        help="Input colour space, overriding detection: "
        "`sRGB`, `Adobe RGB (1998)`, `Display P3`, an OCIO name...",
    ),
    Option(
        "working-space", "colour", "working_space", "str", _SPECTRAL,
        choices=("sRGB", "Rec.2020", "ACEScg", "Display P3"), default="sRGB", panel=COLOUR_PANEL,
        help="Linear working space",
    ),
    Option(
        "nan", "colour", "nan", "str",
        choices=("error", "zero"), default="error", panel=COLOUR_PANEL,
        help="NaN/Inf pixels of a float image (both modes): refuse the image, or set them to 0",
        details="`error` names the file, the count and the first such pixel.",
    ),
    Option(
        "gamut", "colour", "gamut", "str", _SPECTRAL,
        choices=("clip", "error", "keep"), default="clip", panel=COLOUR_PANEL,
        help="Negative components after conversion",
    ),
    Option(
        "white-luminance", "colour", "white_luminance", "number", _SPECTRAL,
        pytype=float, unit="cd/m²", metavar="CD_M2", default="the file's, else 100",
        panel=COLOUR_PANEL,
        help="What RGB 1.0 means",
    ),
    Option(
        "exposure", "colour", "exposure", "number", _SPECTRAL,
        pytype=float, unit="EV", metavar="EV", default="0", panel=COLOUR_PANEL,
        help="Exposure adjustment: scale by 2^EV",
    ),
    Option(
        "layer", "image", "layer", "str", _SPECTRAL,
        unit="name", panel=COLOUR_PANEL,
        help="EXR layer to read: an RGB layer, or the spectral `S0` (emissive) or `T` (reflective)",
    ),
    Option(
        "spectral-units", "image", "spectral_units", "str", _SPECTRAL,
        unit="units", metavar="UNITS", default="the file's", panel=COLOUR_PANEL,
        help="Units of a spectral image's values: `W/(m2 sr nm)`, `uW/(cm2 sr nm)`, "
        "`W/(m2 sr um)`, ... or `reflectance`",
        details="Overrides the file's (an EXR's `emissiveUnits`, an ENVI cube's "
        "`reflectance scale factor` or `data units`); an ENVI cube that states none is "
        "refused without it. See [spectral-input.md](spectral-input.md).",
    ),
    Option(
        "ignore-spectra", "image", "ignore_spectra", "bool", _SPECTRAL,
        pytype=bool, panel=COLOUR_PANEL,
        help="Convert a spectral OpenEXR's RGB channels instead of its spectra",
        details="A file with a spectral layer (`S0`, `T`) and R, G, B uses the spectra "
        "unless this is given.",
    ),
    Option(
        "downsample", "image", "downsample", "number", _SPECTRAL,
        pytype=int, unit="factor", metavar="F", default="1", panel=SPECTRUM_PANEL,
        help="Average `F × F` pixel blocks first",
    ),
    Option(
        "crop", "image", "crop", "any",
        unit="pixels", metavar="X,Y,W,H",
        help="Convert only these pixels; they keep their place in the scene",
    ),
    Option(
        "seed", "top", "seed", "number",
        pytype=int, unit="integer ≥ 0", default="drawn from the OS and recorded",
        help="The job's random seed: the same seed, image, options and specsource version give "
        "a byte-identical ray file, whatever `--chunk-rays` and `SPECSOURCE_THREADS`; "
        "TM-25 headers also hold the creation time, so pin `SOURCE_DATE_EPOCH` too",
        details="The sidecar `OUT.json` holds its `created` time (`SOURCE_DATE_EPOCH` when set) "
        "and the ray file's SHA-256; TM-25 also records the image path as given.",
    ),
    Option(
        "chunk-rays", "top", "chunk_rays", "number",
        pytype=int, unit="rays", default="262144",
        help="Rays generated per chunk; bounds memory, never changes the output",
    ),
    Option(
        "allow-empty", "top", "allow_empty", "bool",
        pytype=bool,
        help="Write the ray file even when it would hold no ray (a black image, a budget too "
        "small, a target out of reach); without it that is an error naming the cause",
        details="TM-25 readers treat an empty file as fatal.",
    ),
    Option(
        "units", "top", "units", "str",
        choices=("radiometric", "photometric"), default="radiometric",
        help="Flux unit: W, or lm in spectral mode",
        details="A photometric ray carries `683·ȳ(λ)` times its radiometric flux.",
    ),
    Option(
        "description", "top", "description", "str",
        unit="text", default="`specsource <version> <mode>: <image>`",
        help="Header text of the ray file; Zemax keeps its first 99 bytes",
    ),
)  # fmt: skip

#: Every option name :func:`~specsource.config.build_config` and ``--config`` files accept.
OPTION_NAMES = tuple(sorted({opt.name for opt in OPTIONS}))

#: Options of the ``convert`` command that are not part of the job (no TOML key).
COMMAND_OPTIONS: tuple[Option, ...] = (
    Option(
        "output", "command", "output", "any",
        pytype=Path, flags=("-o",), required=True,
        help="Ray file to write: `.txt` TracePro, `.sdf`/`.dat` Zemax, `.tm25ray` IES TM-25, "
        "`.ray` LightTools, `.npy` native",
        details="It is written to a temporary name and renamed when complete.",
    ),
    Option(
        "config", "command", "config", "any",
        pytype=Path,
        help="TOML file of options (keys = option names without `--`)",
        details="Options on the command line win over the file.",
    ),
    Option(
        "dry-run", "command", "dry_run", "any",
        pytype=bool,
        help="Print the plan (rays, file size, time) and write nothing",
    ),
    Option(
        "frame", "command", "frame", "any",
        pytype=int, unit="index", default="0",
        help="Frame of a video (`.mov`, `.mp4`...) or animated GIF, 0-based",
    ),
    Option(
        "time", "command", "time_s", "any",
        pytype=float, unit="s", metavar="SECONDS",
        help="Or, instead of `--frame`, the video frame shown at this time",
    ),
    Option(
        "frames", "command", "frames", "any",
        metavar="A:B",
        help="Convert frames `A` to `B − 1` (Python slice syntax), one file each: "
        "`OUT.sdf` → `OUT_0007.sdf` (or put `%04d` or `{frame:04d}` in `OUT`)",
        details="Slices: `A:`, `:B`, `-10:`, `A:B:S`, `N`; numbers have at least four digits. "
        "Each frame has its own random streams. For an image sequence (`render.%04d.exr`, "
        "`'frames/*.exr'`) it selects by position in the sequence, and files are named by "
        "the frame's number.",
    ),
    Option(
        "scheduler", "command", "scheduler", "any",
        metavar="WHERE", default="threads",
        help="Where the frames and range tasks run: `threads` (this process), `local:N` "
        "(a Dask cluster of N worker processes for this job), `tcp://HOST:PORT` (a running "
        "Dask scheduler)",
        details="Distributed schedulers need `pip install 'specsource[dask]'`; the files are "
        "byte-identical to `threads`. See [scale.md](scale.md).",
    ),
    Option(
        "task-rays", "command", "task_rays", "any",
        pytype=int, unit="rays", default="10000000",
        help="Rays per range task on a distributed scheduler, rounded up to whole "
        "`--chunk-rays`: a frame of more rays is spread over the workers",
    ),
    Option(
        "keep-going", "command", "keep_going", "any",
        pytype=bool,
        help="With several frames, convert the others when one fails (exit status 1 at the "
        "end); default: stop at the first failure",
    ),
    Option(
        "json", "command", "json_output", "any",
        pytype=bool,
        help="Print one JSON object describing what was written (a list, one per frame, "
        "with `--frames` or a sequence)",
    ),
    Option(
        "quiet", "command", "quiet", "any",
        pytype=bool, flags=("-q",),
        help="Print nothing but errors",
    ),
)  # fmt: skip


def entries(name: str) -> tuple[Option, ...]:
    """The table entries of one option name (two for ``rays-per-pixel``: one a mode).

    Entries come in the order of :data:`MODES` (the spectral one first).

    Raises
    ------
    KeyError
        For a name in neither :data:`OPTIONS` nor :data:`COMMAND_OPTIONS`.
    """
    found = tuple(opt for opt in (*OPTIONS, *COMMAND_OPTIONS) if opt.name == name)
    if not found:
        raise KeyError(name)
    return tuple(sorted(found, key=lambda opt: MODES.index(opt.modes[0])))


def _plain(text: str) -> str:
    """Markdown to terminal text: code spans and links lose their markup."""
    return re.sub(r"\[([^\]]+)\]\([^)]*\)", r"\1", text).replace("`", "")


def _cli_sentence(opt: Option) -> str:
    notes = [" | ".join(opt.choices) or opt.unit, f"default {opt.default}" if opt.default else ""]
    note = "; ".join(n for n in notes if n)
    return _plain(f"{opt.help} ({note})." if note else f"{opt.help}.")


def cli_help(name: str) -> str:
    """The ``--help`` text of an option: its help, values or unit, and default.

    An option with one entry a mode gets one sentence a mode (``--mode spectral: ...``).
    """
    found = entries(name)
    if len(found) == 1:
        return _cli_sentence(found[0])
    return " ".join(f"--mode {'/'.join(opt.modes)}: {_cli_sentence(opt)}" for opt in found)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _markdown_row(opt: Option) -> str:
    spellings = ", ".join(f"`{s}`" for s in (*opt.flags, f"--{opt.name}"))
    if opt.metavar:
        spellings = spellings[:-1] + f" {opt.metavar}`"
    if opt.choices:
        values = ", ".join(f"`{c}`" for c in opt.choices)
    else:
        values = opt.unit or {bool: "flag", Path: "path"}.get(opt.pytype, "—")
    default = opt.default or ("required" if opt.required else "off" if opt.pytype is bool else "—")
    meaning = f"{opt.help}. {opt.details}" if opt.details else opt.help
    return "| " + " | ".join(_cell(c) for c in (spellings, values, default, meaning)) + " |"


def options_markdown(panel: str) -> str:
    """The Markdown table of one help panel's options (job options, then command options).

    Parameters
    ----------
    panel
        One of :data:`PANELS`.

    Raises
    ------
    ValueError
        For an unknown panel.
    """
    if panel not in PANELS:
        raise ValueError(f"unknown panel {panel!r}; expected one of: {', '.join(PANELS)}")
    rows = [_markdown_row(opt) for opt in (*OPTIONS, *COMMAND_OPTIONS) if opt.panel == panel]
    head = ["| option | unit / values | default | meaning |", "|---|---|---|---|"]
    return "\n".join([*head, *rows]) + "\n"


_BLOCK = re.compile(
    r"(<!-- options: (?P<panel>[^>]*?) -->\n)(?P<body>.*?)(<!-- /options -->)", re.S
)


def update_options_doc(text: str) -> str:
    """``text`` (``docs/options.md``) with each generated table replaced by the current one.

    A table sits between ``<!-- options: PANEL -->`` and ``<!-- /options -->``; everything
    outside these markers is left as it is.

    Raises
    ------
    ValueError
        When a panel has no table, or two, or a marker names an unknown panel.
    """
    panels = [m["panel"] for m in _BLOCK.finditer(text)]
    missing = [p for p in PANELS if panels.count(p) != 1]
    if missing or len(panels) != len(PANELS):
        raise ValueError(
            f"expected one '<!-- options: PANEL -->' table for each of {', '.join(PANELS)}; "
            f"found {', '.join(panels) or 'none'}"
        )
    return _BLOCK.sub(lambda m: m[1] + options_markdown(m["panel"]) + m[4], text)


def main(argv: list[str] | None = None) -> int:
    """``python -m specsource.options [--check] [FILE]``: regenerate the tables of FILE.

    FILE defaults to ``docs/options.md``.  With ``--check`` nothing is written and the exit
    status is 1 when the file is out of date.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    paths = [a for a in args if a != "--check"] or ["docs/options.md"]
    stale = 0
    for path in map(Path, paths):
        text = path.read_text(encoding="utf-8")
        new = update_options_doc(text)
        if new != text:
            stale += 1
            if check:
                print(f"{path}: out of date; run python -m specsource.options {path}")
            else:
                path.write_text(new, encoding="utf-8")
                print(f"{path}: tables rewritten")
    return 1 if check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
