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
from typing import Any

import typer
from typer.core import TyperGroup

from orlcli import __version__
from orlcli.cli.options import record_invocation
from orlcli.errors import ConfigError, OrlError


def _click_class(name: str) -> type[BaseException]:
    # Typer >= 0.20 vendors click; find its exception classes through a public one.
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


def _on_sigterm(_signum: int, _frame: Any) -> None:
    raise Terminated()


def _interruption(error: BaseException | None) -> BaseException | None:
    """The KeyboardInterrupt behind ``error`` (click wraps it in Abort), if any."""
    while error is not None and not isinstance(error, KeyboardInterrupt):
        error = error.__cause__ or error.__context__
    return error


def _interrupted(prefix: str, error: BaseException | None) -> int:
    cause = _interruption(error)
    how = "terminated (SIGTERM)" if isinstance(cause, Terminated) else "interrupted"
    line = f"{prefix}: {how}; finished work was kept"
    resume = getattr(cause, "resume_command", None)
    if resume:
        line += f"; resume with: {resume}"
    print(line, file=sys.stderr)
    return EXIT_SIGTERM if isinstance(cause, Terminated) else EXIT_SIGINT


class OrlGroup(TyperGroup):
    """Runs the app in non-standalone mode so every error ends as one line and an exit code."""

    #: The interrupt of the running command: Typer turns it into a bare exit code 130.
    _interruption: KeyboardInterrupt | None = None

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as interruption:
            self._interruption = interruption
            raise

    def main(self, args: Any = None, prog_name: str | None = None, **extra: Any) -> Any:  # type: ignore[override]
        extra.pop("standalone_mode", None)
        argv = list(sys.argv[1:] if args is None else args)
        subcommand = next((a for a in argv if not a.startswith("-")), None)
        program = prog_name or "orl"
        prefix = f"{program} {subcommand}" if subcommand in self.commands else program
        if subcommand in self.commands:
            record_invocation(argv[argv.index(subcommand) + 1 :])
        in_main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
        self._interruption = None
        try:
            code = super().main(args=args, prog_name=program, standalone_mode=False, **extra)
            if code == EXIT_SIGINT:  # Typer turns Ctrl-C into this exit code without a word
                code = _interrupted(prefix, self._interruption)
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
            code = _interrupted(prefix, error)
        except Exception as error:  # a bug: say so in one line; ORL_DEBUG=1 shows the traceback
            debug = bool(os.environ.get("ORL_DEBUG"))
            if debug:
                traceback.print_exc()  # and still exit 70: the code means "a bug" either way
            hint = "" if debug else " (run again with ORL_DEBUG=1 for the traceback)"
            _error_line(prefix, f"internal error: {type(error).__name__}: {error}{hint}")
            code = EXIT_INTERNAL
        finally:
            if in_main_thread:
                signal.signal(signal.SIGTERM, previous)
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
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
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
    app(prog_name="orl")
