"""Typer options made from the option table :mod:`specsource.options` (one help text each).

:func:`typer_option` gives the ``typer.Option`` of a table entry; :func:`add_job_options`
gives a command one keyword parameter per job option (what ``convert`` takes), and
:func:`job_options` turns the values it receives back into an option mapping.

The aliases below are ``Annotated`` types shared by several commands:
``def cmd(nan: NanOption = None)``.  All default to None ("not given"), so that TOML files
and the library defaults fill them.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Annotated, Any

import typer

from specsource.options import COLOUR_PANEL, OPTIONS, SPECTRUM_PANEL, cli_help, entries

__all__ = [
    "COLOUR_PANEL",
    "SPECTRUM_PANEL",
    "ColourspaceOption",
    "ExposureOption",
    "GamutOption",
    "IlluminantOption",
    "InterpretationOption",
    "LayerOption",
    "NanOption",
    "RefineOption",
    "TimeOption",
    "WavelengthRangeOption",
    "WhiteLuminanceOption",
    "WorkingSpaceOption",
    "add_job_options",
    "job_options",
    "typer_option",
]


def typer_option(name: str) -> Any:
    """The ``typer.Option`` of table option ``name``: spellings, help, metavar, panel.

    Raises
    ------
    KeyError
        For a name not in the table.
    """
    first = entries(name)[0]
    return typer.Option(
        f"--{name}",
        *first.flags,
        help=cli_help(name),
        metavar=first.metavar,
        rich_help_panel=first.panel,
        show_default=False,
    )


def _param_name(name: str) -> str:
    return name.replace("-", "_")


#: Python parameter name → option name, for every job option (one parameter per name).
_JOB_PARAMETERS = {_param_name(opt.name): opt.name for opt in OPTIONS}

# ``Annotated`` subscripted with run-time types (the table's), which a type checker cannot see.
_annotated: Any = Annotated


def _job_parameters() -> list[inspect.Parameter]:
    return [
        inspect.Parameter(
            param,
            inspect.Parameter.KEYWORD_ONLY,
            default=None,
            annotation=_annotated[entries(name)[0].pytype | None, typer_option(name)],
        )
        for param, name in _JOB_PARAMETERS.items()
    ]


def add_job_options(after: str) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """Decorate a command taking ``**options``: typer sees one ``--NAME`` a job option.

    The command's signature (what typer reads) becomes its own parameters, with one
    keyword parameter per option of :data:`~specsource.options.OPTIONS` inserted after
    parameter ``after``; each is ``Annotated[type | None, typer_option(name)] = None``.
    The command receives them in ``**options`` (see :func:`job_options`).
    """

    def decorate(func: Callable[..., None]) -> Callable[..., None]:
        own = [
            p
            for p in inspect.signature(func, eval_str=True).parameters.values()
            if p.kind is not inspect.Parameter.VAR_KEYWORD
        ]
        names = [p.name for p in own]
        clash = sorted(set(names) & set(_JOB_PARAMETERS))
        if clash:
            raise TypeError(f"{func.__name__}: parameters {clash} clash with job options")
        cut = names.index(after) + 1
        parameters = [*own[:cut], *_job_parameters(), *own[cut:]]
        func.__dict__["__signature__"] = inspect.Signature(parameters, return_annotation=None)
        return func

    return decorate


def job_options(params: Mapping[str, Any]) -> dict[str, Any]:
    """The given job options, by option name, from the parameters typer passed.

    Parameters
    ----------
    params
        Keyword arguments of a command decorated with :func:`add_job_options`
        (``{"scene_width": 3000.0, "seed": None...}``).

    Returns
    -------
    dict
        ``{"scene-width": 3000.0...}``: the options given on the command line only (None
        means not given, and is left out).

    Raises
    ------
    TypeError
        For a parameter that is no job option.
    """
    unknown = sorted(set(params) - set(_JOB_PARAMETERS))
    if unknown:
        raise TypeError(f"not job options: {', '.join(unknown)}")
    return {_JOB_PARAMETERS[k]: v for k, v in params.items() if v is not None}


ColourspaceOption = Annotated[str | None, typer_option("colourspace")]
WorkingSpaceOption = Annotated[str | None, typer_option("working-space")]
NanOption = Annotated[str | None, typer_option("nan")]
GamutOption = Annotated[str | None, typer_option("gamut")]
WhiteLuminanceOption = Annotated[float | None, typer_option("white-luminance")]
ExposureOption = Annotated[float | None, typer_option("exposure")]
LayerOption = Annotated[str | None, typer_option("layer")]
RefineOption = Annotated[int | None, typer_option("refine")]
InterpretationOption = Annotated[str | None, typer_option("interpretation")]
IlluminantOption = Annotated[str | None, typer_option("illuminant")]
WavelengthRangeOption = Annotated[str | None, typer_option("wavelength-range")]
TimeOption = Annotated[float | None, typer_option("time")]
