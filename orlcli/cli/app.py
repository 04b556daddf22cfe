"""The root ``orl`` app: composes the command modules and maps errors to exit codes.

Exit codes, one meaning each, so a CI script can tell them apart:

- 0: success;
- 1: a check failed (``gauss``, ``shape`` verdicts) or a run failed (``RunError``);
- 2: bad usage or input (one line naming the option and what it accepts);
- 70 (EX_SOFTWARE): an internal error, a bug; ``ORL_DEBUG=1`` shows its traceback;
- 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM; finished work is kept.

Command modules are imported here, but each imports its heavy libraries inside
the command body, so ``orl --help`` stays fast.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from collections.abc import Sequence
from typing import Annotated, Any, NoReturn

import typer
from typer.core import TyperGroup

from orlcli import __version__
from orlcli.cli.options import record_invocation
from orlcli.errors import ConfigError, OrlError


def _click_class(name: str) -> Any:
    # Typer >= 0.20 vendors click and exports neither class; find them through a public one.
    # Any: no public name types them (both have format_message() and exit_code).
    return next(c for c in typer.BadParameter.__mro__ if c.__name__ == name)


UsageError = _click_class("UsageError")
ClickException = _click_class("ClickException")


def _error_line(prefix: str, text: str) -> None:
    print(f"{prefix}: error: {' '.join(str(text).split())}", file=sys.stderr)


#: Exit codes (see the module docstring).
EXIT_INTERNAL = 70
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so it unwinds like Ctrl-C (finished work is kept)."""


#: numba's modules whose Python code runs as a callback where an exception is lost: the
#: unpickling a compiled function's wrapper calls into, and the weakref callback that
#: drops a type from numba's type cache (an exception there is printed and ignored).
_NUMBA_CALLBACKS = frozenset({"numba.core.serialize", "numba.core.types.abstract"})


def _in_compiled_call(frame: Any) -> bool:
    """Does ``frame`` run on behalf of a numba-compiled function, as it returns its result?

    To box a result (a NamedTuple, say), numba's wrapper unpickles its class through
    ``numba.core.serialize`` and calls what comes back without checking it: an exception
    raised there makes it call NULL, a segfault. C frames do not show, so the callback is
    found among the Python frames below the handler.
    """
    while frame is not None:
        if frame.f_globals.get("__name__") in _NUMBA_CALLBACKS:
            return True
        frame = frame.f_back
    return False


#: The signal whose exception waits for a compiled function's callback to return, if any.
_pending: dict[str, Any] = {}


def _signal_error(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _raise_once_outside(frame: Any, _event: str, _arg: Any) -> None:
    """A profile function, called at every call and return: raise once out of the callback."""
    if _pending and not _in_compiled_call(frame):
        sys.setprofile(_pending.pop("profile", None))
        raise _signal_error(_pending.pop("signum"))


def on_signal(signum: int, frame: Any) -> None:
    """The SIGTERM and SIGINT handler of a running command: SIGTERM raises ``Terminated``,
    SIGINT ``KeyboardInterrupt``, where raising is safe.

    Inside a compiled function's callback the exception waits: a profile function raises
    it at the first call or return outside the callback (microseconds later). Raising it
    from here would crash the process; marking the signal as pending again would run this
    handler again at once, still inside.
    """
    if not _in_compiled_call(frame):
        if _pending:
            sys.setprofile(_pending.pop("profile", None))
            _pending.clear()
        raise _signal_error(signum)
    if not _pending:
        _pending["profile"] = sys.getprofile()
        sys.setprofile(_raise_once_outside)
    _pending["signum"] = signum


def _terminated_while_exiting(_signum: int, _frame: Any) -> None:
    """SIGTERM once the command has returned, as Python shuts down: exit at once, with 143.

    The command's handler is gone by then. This one covers the part of the shutdown that
    runs Python (joining threads, atexit functions), so that a shutdown waiting on a thread
    still ends at once; in the last part, which runs none, SIGTERM kills as usual.
    """
    try:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        os.write(2, f"{OrlGroup.prefix}: terminated (SIGTERM); finished work was kept\n".encode())
    except (AttributeError, OSError, ValueError):  # closed, or gone at shutdown
        pass
    os._exit(EXIT_SIGTERM)


def _interruption(error: BaseException | None) -> BaseException | None:
    """The KeyboardInterrupt behind ``error`` (click wraps it in Abort), if any."""
    while error is not None and not isinstance(error, KeyboardInterrupt):
        error = error.__cause__ or error.__context__
    return error


def report_interruption(prefix: str, error: BaseException | None) -> int:
    """Say how the run was cut short (``error``: what unwound it), in one line on stderr,
    and return its exit code.

    An ``OrlError`` that unwinds like an interruption (``orlcli.parallel.ClusterLost``: the
    cluster went away) is a failed run, exit 1, whose finished trials were kept too.
    """
    cause = _interruption(error)
    if isinstance(cause, OrlError):
        how, code = f"error: {' '.join(str(cause).split())}", 1
    elif isinstance(cause, Terminated):
        how, code = "terminated (SIGTERM)", EXIT_SIGTERM
    else:
        how, code = "interrupted", EXIT_SIGINT
    line = f"{prefix}: {how}; finished work was kept"
    resume = getattr(cause, "resume_command", None)
    if resume:
        line += f"; resume with: {resume}"
    print(line, file=sys.stderr)
    return code


class OrlGroup(TyperGroup):
    """Runs the app in non-standalone mode so every error ends as one line and an exit code."""

    #: The interrupt of the running command: Typer turns it into a bare exit code 130.
    _interruption: KeyboardInterrupt | None = None
    #: How the last command's error lines begin ("orl riverswim").
    prefix = "orl"

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as interruption:
            self._interruption = interruption
            raise

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,  # ignored: every error ends here, as one line
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> NoReturn:
        extra.update(complete_var=complete_var, windows_expand_args=windows_expand_args)
        argv = list(sys.argv[1:] if args is None else args)
        subcommand = next((a for a in argv if not a.startswith("-")), None)
        program = prog_name or "orl"
        prefix = f"{program} {subcommand}" if subcommand in self.commands else program
        OrlGroup.prefix = prefix
        if subcommand is not None and subcommand in self.commands:
            record_invocation(argv[argv.index(subcommand) + 1 :])
        in_main_thread = threading.current_thread() is threading.main_thread()
        previous = {}
        if in_main_thread:
            for signum in (signal.SIGTERM, signal.SIGINT):
                # an ignored SIGINT (a background job of a script) stays ignored
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    previous[signum] = signal.signal(signum, on_signal)
        self._interruption = None
        try:
            code = super().main(args=args, prog_name=program, standalone_mode=False, **extra)
            if code == EXIT_SIGINT:  # Typer turns Ctrl-C into this exit code without a word
                code = report_interruption(prefix, self._interruption)
        except UsageError as error:
            message = error.format_message()
            if not message:  # bare `orl`: the help was printed, which is not an error
                code = 0
            else:
                _error_line(prefix, message)
                code = 2
        except ClickException as error:
            _error_line(prefix, error.format_message())
            code = error.exit_code
        except ConfigError as error:
            _error_line(prefix, error.message())
            code = 2
        except OrlError as error:
            _error_line(prefix, str(error))
            code = 1
        except (KeyboardInterrupt, typer.Abort) as error:
            code = report_interruption(prefix, error)
        except Exception as error:  # a bug: say so in one line; ORL_DEBUG=1 shows the traceback
            debug = bool(os.environ.get("ORL_DEBUG"))
            if debug:
                traceback.print_exc()  # and still exit 70: the code means "a bug" either way
            hint = "" if debug else " (run again with ORL_DEBUG=1 for the traceback)"
            _error_line(prefix, f"internal error: {type(error).__name__}: {error}{hint}")
            code = EXIT_INTERNAL
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
        sys.exit(code if isinstance(code, int) else 0)


def _version(value: bool) -> None:
    if value:
        print(f"orl {__version__}")
        raise typer.Exit(0)


app = typer.Typer(
    cls=OrlGroup,
    name="orl",
    help="Reproducible RL experiments: the course assignment and the CMA-ES double-pole paper.",
    no_args_is_help=True,
    add_completion=True,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


@app.callback()
def root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Reproducible RL experiments: the course assignment and the CMA-ES double-pole paper."""


def _register() -> None:
    # One name per command module (each exposes ``register(app)``): adding a command is a line.
    import importlib

    for name in (
        "assignment",
        "doublepole",
        "gauss",
        "landscape",
        "neuroevo",
        "paper",
        "riverswim",
        "shape",
        "report",
    ):
        importlib.import_module(f"orlcli.cli.{name}").register(app)


_register()


def main() -> None:
    """Console-script entry point."""
    signal.signal(signal.SIGTERM, _terminated_while_exiting)  # in force after the command
    app(prog_name="orl")
