"""How an engine reports progress without knowing who listens: the ``Progress`` protocol.

An engine calls ``start(description, total)`` once per phase, ``advance(n)`` as
units finish and ``note(text)`` for a diagnostic line. The CLI passes a Rich bar
on stderr (``orlcli.output.console.ConsoleProgress``); a library caller passes
nothing and gets ``SILENT``.
"""

from __future__ import annotations

from typing import Protocol


class Progress(Protocol):
    def start(self, description: str, total: int) -> None: ...

    def advance(self, n: int = 1) -> None: ...

    def note(self, text: str) -> None: ...


class _Silent:
    """A ``Progress`` that shows nothing."""

    def start(self, description: str, total: int) -> None:
        pass

    def advance(self, n: int = 1) -> None:
        pass

    def note(self, text: str) -> None:
        pass


SILENT: Progress = _Silent()
