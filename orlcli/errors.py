"""Typed errors raised by engines and validators; only the CLI turns them into exit codes.

``ConfigError`` is bad input (exit 2): it names the configuration field, what the
field accepts and what was given. The CLI maps a field such as ``horizon`` to its
option ``--horizon``. ``RunError`` is a failure while running (exit 1). Configs check
their bounds with ``check_range``.
"""

from __future__ import annotations

from typing import Any


class OrlError(Exception):
    """Base class of every error `orl` raises on purpose."""


class ConfigError(OrlError, ValueError):
    """A configuration value outside what its field accepts."""

    def __init__(self, field: str, accepts: str, got: object = None) -> None:
        self.field = field
        self.accepts = accepts
        self.got = got
        shown = (
            ""
            if got is None
            else f" (got {got!r})"
            if not isinstance(got, str)
            else f" (got {got})"
        )
        super().__init__(f"{field} accepts {accepts}{shown}")

    @property
    def option(self) -> str:
        """The command-line spelling of the field: ``test_episodes`` -> ``--test-episodes``."""
        if self.field.startswith("-"):
            return self.field
        return "--" + self.field.replace("_", "-")

    def message(self) -> str:
        shown = "" if self.got is None else f" (got {self.got})"
        return f"{self.option} accepts {self.accepts}{shown}"


class RunError(OrlError, RuntimeError):
    """A failure while an engine runs, after the input was accepted."""


def check_range(field: str, value: Any, low: float, high: float, accepts: str) -> None:
    """Refuse ``value`` of ``field`` unless ``low <= value <= high`` (NaN is refused too)."""
    if not low <= value <= high:
        raise ConfigError(field, accepts, value)
