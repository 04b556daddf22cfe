"""The root ``orl`` app: composes the command modules and maps errors to exit codes.

Exit codes: 0 success; 1 a run-time failure or a failed check; 2 bad input (one
line naming the option and what it accepts, no traceback); 130 Ctrl-C.
Command modules are imported here, but each imports its heavy libraries inside
the command body, so ``orl --help`` stays fast.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import typer
from typer.core import TyperGroup

from orlcli import __version__
from orlcli.errors import ConfigError, OrlError


def _click_class(name: str) -> type[BaseException]:
    # Typer >= 0.20 vendors click; find its exception classes through a public one.
    return next(c for c in typer.BadParameter.__mro__ if c.__name__ == name)


UsageError = _click_class("UsageError")
ClickException = _click_class("ClickException")


def _error_line(prefix: str, text: str) -> None:
    print(f"{prefix}: error: {' '.join(str(text).split())}", file=sys.stderr)


def _interrupted(prefix: str) -> None:
    print(f"{prefix}: interrupted; finished work was kept", file=sys.stderr)


class OrlGroup(TyperGroup):
    """Runs the app in non-standalone mode so every error ends as one line and an exit code."""

    def main(self, args: Any = None, prog_name: str | None = None, **extra: Any) -> Any:  # type: ignore[override]
        extra.pop("standalone_mode", None)
        argv = list(sys.argv[1:] if args is None else args)
        subcommand = next((a for a in argv if not a.startswith("-")), None)
        program = prog_name or "orl"
        prefix = f"{program} {subcommand}" if subcommand in self.commands else program
        try:
            code = super().main(args=args, prog_name=program, standalone_mode=False, **extra)
            if code == 130:  # Typer turns Ctrl-C into this exit code without a word
                _interrupted(prefix)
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
        except (KeyboardInterrupt, typer.Abort):
            _interrupted(prefix)
            code = 130
        except Exception as error:  # a bug: say so in one line; ORL_DEBUG=1 shows the traceback
            if os.environ.get("ORL_DEBUG"):
                raise
            _error_line(prefix, f"internal error: {type(error).__name__}: {error}")
            code = 1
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
    add_completion=False,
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
    # One line per command module; each exposes ``register(app)``.
    from orlcli.cli import assignment, doublepole, gauss, landscape, neuroevo, riverswim, shape

    for module in (assignment, doublepole, gauss, landscape, neuroevo, riverswim, shape):
        module.register(app)


_register()


def main() -> None:
    """Console-script entry point."""
    app(prog_name="orl")
