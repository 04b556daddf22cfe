"""Two consoles: results to stdout, progress and diagnostics to stderr.

Progress is shown only when stderr is a terminal and ``--quiet`` was not given.
Engines receive an ``orlcli.progress.Progress``, never a Rich object; ``ConsoleProgress``
is the one the CLI passes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rich.console import Console
from rich.table import Table


def stdout_console() -> Console:
    return Console(file=sys.stdout, soft_wrap=True)


def stderr_console() -> Console:
    return Console(file=sys.stderr, stderr=True)


def progress_enabled(quiet: bool) -> bool:
    return not quiet and sys.stderr.isatty()


class ConsoleProgress:
    """A ``orlcli.progress.Progress`` on stderr: a Rich bar per phase, and diagnostic notes.

    ``enabled=False`` (``--quiet``, ``--json``) shows nothing; bars also need stderr to be
    a terminal. Use it as a context manager, so the bar is removed when the run ends.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self._bars = progress_enabled(not enabled)
        self._live: Any = None
        self._task: Any = None

    def __enter__(self) -> ConsoleProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self, description: str, total: int) -> None:
        if not self._bars:
            return
        if self._live is None:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._live = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=stderr_console(),
                transient=True,
            )
            self._live.start()
        elif self._task is not None:
            self._live.remove_task(self._task)
        self._task = self._live.add_task(description, total=total)

    def advance(self, n: int = 1) -> None:
        if self._live is not None and self._task is not None:
            self._live.advance(self._task, n)

    def note(self, text: str) -> None:
        if not self.enabled:
            return
        console = self._live.console if self._live is not None else stderr_console()
        console.print(text, highlight=False, soft_wrap=True)

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None
            self._task = None


def table(title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> Table:
    """A Rich table with the given columns; cells are converted with ``str``."""
    out = Table(title=title, title_justify="left")
    for column in columns:
        out.add_column(column)
    for row in rows:
        out.add_row(*(str(c) for c in row))
    return out


def fmt(value: Any, digits: int = 4) -> str:
    """Compact number text for tables (full precision lives in the files)."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)
