"""The ``specsource`` command: a thin typer layer over the Python API.

Exit codes: 0 success, 1 error (bad input file, failed write), 2 usage error
(bad option), 130 interrupted.  Errors are one line on standard error.
"""

from __future__ import annotations

import sys

import typer

from specsource._version import __version__

__all__ = ["app", "main"]

app = typer.Typer(
    name="specsource",
    help="Turn images into ray source files for optical simulation (TracePro, Zemax OpticStudio, IES TM-25, LightTools, native .npy).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"specsource {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Turn images into ray source files for optical simulation."""


def _register() -> None:
    from specsource.cli import bench, convert, demo, info, inspect, render, spectra

    app.command("convert")(convert.convert_command)
    app.command("info")(info.info_command)
    app.command("inspect")(inspect.inspect_command)
    app.command("demo")(demo.demo_command)
    app.command("spectra")(spectra.spectra_command)
    render.register(app)  # render, study
    bench.register(app)


_register()


def error_line(message: str) -> None:
    """Print one ``specsource: error: ...`` line on standard error."""
    text = " ".join(str(message).split())
    print(f"specsource: error: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    """Run the command line and exit with its status code (0, 1, 2 or 130)."""
    from specsource.errors import OptionError, SpecsourceError

    try:
        code = app(args=argv, prog_name="specsource", standalone_mode=False)
        if code == 130:  # typer turns KeyboardInterrupt into a silent exit status 130
            error_line("interrupted")
    except (typer.Abort, KeyboardInterrupt):
        error_line("interrupted")
        code = 130
    except typer.Exit as exc:
        code = exc.exit_code
    except typer.TyperException as exc:  # usage errors (exit code 2) and other CLI errors
        error_line(exc.format_message())
        code = exc.exit_code
    except OptionError as exc:
        error_line(str(exc))
        code = 2
    except SpecsourceError as exc:
        error_line(str(exc))
        code = 1
    except OSError as exc:
        error_line(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "))
        code = 1
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
