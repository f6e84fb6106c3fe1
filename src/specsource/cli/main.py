"""The ``specsource`` command: a thin typer layer over the Python API.

Exit codes: 0 success, 1 error (bad input file, failed write, out of memory), 2 usage error
(bad option), 130 interrupted (Ctrl-C, SIGINT), 143 terminated (SIGTERM), 129 hung up
(SIGHUP), 131 quit (SIGQUIT): 128 + the signal's number, as a shell reports it.

Errors are one line on standard error, ``specsource: error: ...``, at most
:data:`MAX_MESSAGE` characters (``--verbose`` prints the whole message, and the traceback of
an unexpected error).  Warnings (specsource's own and the libraries') are ``warning: ...``
lines; ``-q`` silences them.  A signal unwinds the job like an exception, so
the writers remove their temporary files and an existing output is left as it was; see
``docs/reliability.md``.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings
from typing import TYPE_CHECKING, Any

import typer

from specsource._hugepages import prefer_base_pages
from specsource._version import __version__

if TYPE_CHECKING:
    from collections.abc import Iterator
    from types import FrameType

__all__ = ["MAX_MESSAGE", "app", "error_line", "format_error", "main"]

#: Longest error or warning line, in characters (``--verbose`` lifts the cap).
MAX_MESSAGE = 300

app = typer.Typer(
    name="specsource",
    help="Turn images into ray source files for optical simulation (TracePro, Zemax OpticStudio, IES TM-25, LightTools, native .npy).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

_STATE: dict[str, Any] = {"verbose": False}


def _version(value: bool) -> None:
    if value:
        typer.echo(f"specsource {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
    verbose: bool = typer.Option(
        False,
        "--verbose",
        "-v",
        help="Errors in full (no 300-character cap), with the traceback of an unexpected error. "
        "Give it before the command: specsource -v convert ...",
    ),
) -> None:
    """Turn images into ray source files for optical simulation."""
    _STATE["verbose"] = _STATE["verbose"] or verbose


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


# --------------------------------------------------------------------------- messages


def _one_line(message: object, width: int = MAX_MESSAGE, *, verbose: bool = False) -> str:
    """``message`` on one line (whitespace collapsed), at most ``width`` characters."""
    text = " ".join(str(message).split())
    if verbose or len(text) <= width:
        return text
    tail = f"... ({len(text)} characters; specsource --verbose shows all)"
    return text[: max(0, width - len(tail))].rstrip() + tail


def error_line(message: str, *, verbose: bool | None = None) -> None:
    """Print one ``specsource: error: ...`` line on standard error.

    The line is at most :data:`MAX_MESSAGE` characters unless ``verbose`` (default: the
    command's ``--verbose``).
    """
    v = _STATE["verbose"] if verbose is None else verbose
    prefix = "specsource: error: "
    print(prefix + _one_line(message, MAX_MESSAGE - len(prefix), verbose=v), file=sys.stderr)


def format_error(exc: BaseException) -> str:
    """The one-line message of an error, naming the file or option where it can.

    :class:`OSError` (and errors caused by one) name the file; a full disk or quota also
    says how much room is left on the file's file system.  :class:`MemoryError` says what
    could not be allocated.
    """
    import errno

    if isinstance(exc, MemoryError):
        detail = str(exc) or "an allocation failed"
        return (
            f"out of memory: {detail}; free memory, raise the memory limit, or convert a smaller "
            "image (the whole image is decoded before --crop and --downsample apply)"
        )
    text = str(exc)
    cause = exc if isinstance(exc, OSError) else exc.__cause__
    if isinstance(exc, OSError):
        name = exc.filename or ""
        text = f"{name}: {exc.strerror or exc}" if name else str(exc.strerror or exc)
    if isinstance(cause, OSError) and cause.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)):
        path = cause.filename or getattr(exc, "path", None)
        text += _free_space(path)
    return text


def _free_space(path: object) -> str:
    """``"; N MB free on DIR"`` for the file system holding ``path``, or ``""``."""
    import shutil
    from pathlib import Path

    if not path:
        return ""
    folder = Path(str(path)).parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return ""
    return f" ({free / 1e6:.1f} MB free in {folder}; the planned size is printed before writing)"


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """``warnings.showwarning`` of the command line: one ``warning: ...`` line."""
    prefix = "warning: "
    text = _one_line(message, MAX_MESSAGE - len(prefix), verbose=_STATE["verbose"])
    if _STATE["verbose"]:
        text += f" [{category.__name__} from {filename}:{lineno}]"
    try:
        print(prefix + text, file=sys.stderr if file is None else file)
    except OSError:  # standard error gone: nothing better to do
        pass


# --------------------------------------------------------------------------- signals

#: Signals that stop a command cleanly: the job unwinds, temporary files are removed,
#: and the exit status is 128 + the signal number.
_SIGNALS = tuple(
    getattr(signal, name)
    for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
    if hasattr(signal, name)
)

_SIGNAL_WORDS = {
    "SIGINT": "interrupted",
    "SIGTERM": "terminated",
    "SIGHUP": "hung up",
    "SIGQUIT": "quit",
}


class Interrupted(KeyboardInterrupt):
    """A stopping signal (SIGINT, SIGTERM, SIGHUP, SIGQUIT) turned into an exception.

    It is a :class:`KeyboardInterrupt`, so it unwinds through every ``except BaseException``
    cleanup (the writers remove their temporary files) and typer treats it as Ctrl-C.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    if _STATE.get("signal") is not None:
        return  # already unwinding: let the cleanup finish (SIGKILL still stops us)
    _STATE["signal"] = signum
    raise Interrupted(signum)


class _handlers:
    """Install the stopping-signal handlers for one command; restore the previous ones after.

    A signal that was ignored when the command started (``nohup`` ignores SIGHUP, a
    background job of a non-interactive shell SIGINT and SIGQUIT) stays ignored.
    """

    def __enter__(self) -> _handlers:
        self.saved: dict[int, Any] = {}
        _STATE["signal"] = None
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in _SIGNALS:
            old = signal.getsignal(sig)
            if old is signal.SIG_IGN:
                continue
            try:
                signal.signal(sig, _on_signal)
            except (OSError, ValueError):  # pragma: no cover - not allowed here
                continue
            self.saved[sig] = old
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self.saved.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)


def _interrupted() -> int:
    """Print the interruption line and return 128 + the signal number."""
    signum = _STATE.get("signal") or signal.SIGINT
    name = signal.Signals(signum).name
    word = _SIGNAL_WORDS.get(name, "stopped")
    error_line(word if signum == signal.SIGINT else f"{word} ({name})")
    return 128 + int(signum)


# --------------------------------------------------------------------------- temporary files


class _job_temp:
    """One folder ``specsource-<pid>-*`` for the command's temporary files, removed at exit.

    Python's :mod:`tempfile` (and the libraries using it) put their files there while the
    command runs; every exit path (success, error, signal) removes it.  The ray writers
    keep their own temporary file beside the output, for the atomic rename.
    """

    def __enter__(self) -> None:
        import tempfile

        self.saved = tempfile.tempdir
        try:
            self.path: str | None = tempfile.mkdtemp(prefix=f"specsource-{os.getpid()}-")
        except OSError:
            self.path = None
            return
        tempfile.tempdir = self.path

    def __exit__(self, *exc: object) -> None:
        import shutil
        import tempfile

        tempfile.tempdir = self.saved
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)


def _iter_quiet(argv: list[str]) -> Iterator[bool]:
    for arg in argv:
        if arg == "--":
            return
        yield arg in ("-q", "--quiet") or (arg.startswith("-q") and not arg.startswith("--"))


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> None:
    """Run the command line and exit with its status code (0, 1, 2, or 128 + a signal)."""
    args = list(sys.argv[1:] if argv is None else argv)
    prefer_base_pages()  # before NumPy is imported
    _STATE["verbose"] = bool(os.environ.get("SPECSOURCE_VERBOSE"))
    with _handlers(), _job_temp(), warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.resetwarnings()  # the command line decides: each warning once, as one line
        warnings.simplefilter("ignore" if any(_iter_quiet(args)) else "default")
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.filterwarnings("ignore", category=category)  # for developers, not users
        code = _run(args)
    code = code if isinstance(code, int) else 0
    if argv is None:  # the program itself (not a caller in this process): it ends here
        _end_process(code)
    sys.exit(code)


def _end_process(code: int) -> None:
    """End the process now, without the interpreter's teardown, once its work is done.

    Python's finalisation collects and frees every object: with numba loaded (its typing
    and lowering registries, LLVM wrappers) that took 0.3–0.4 s after a 2.5 s dry run of a
    4K frame.  Here the atexit handlers run (temporary folders, logging, Dask), standard
    output and error are flushed, and the process exits with ``code``.  When any other
    non-daemon thread is alive (work still running) it returns, and :func:`sys.exit` ends
    the process as usual.  Only for the process's own run: :func:`main` called in-process
    (tests) never comes here.
    """
    import atexit

    if any(
        t.is_alive() and not t.daemon
        for t in threading.enumerate()
        if t is not threading.main_thread()
    ):
        return
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to say
            pass
    os._exit(code)


def _run(args: list[str]) -> int:
    from specsource.errors import OptionError, SpecsourceError

    try:
        code = app(args=args, prog_name="specsource", standalone_mode=False)
        if code == 130:  # typer turns KeyboardInterrupt into exit status 130
            return _interrupted()
    except (typer.Abort, KeyboardInterrupt):
        return _interrupted()
    except typer.Exit as exc:
        code = exc.exit_code
    except typer.TyperException as exc:  # usage errors (exit code 2) and other CLI errors
        error_line(exc.format_message())
        code = exc.exit_code
    except OptionError as exc:
        error_line(format_error(exc))
        code = 2
    except (SpecsourceError, OSError, MemoryError) as exc:
        error_line(format_error(exc))
        code = 1
    except Exception as exc:  # a bug: one line, the traceback with --verbose
        if _STATE["verbose"]:
            import traceback

            traceback.print_exc()
        error_line(
            f"internal error: {type(exc).__name__}: {exc} "
            "(please report it; specsource --verbose prints the traceback)"
        )
        code = 1
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    main()
