"""How an engine reports progress without knowing who listens: the ``Progress`` protocol.

An engine calls ``start(description, total)`` once per phase, ``advance(n)`` as
units finish and ``note(text)`` for a diagnostic line. The CLI passes a Rich bar
on stderr (``orlcli.output.console.ConsoleProgress``); a library caller passes
nothing and gets ``SILENT``. An engine made of other engines' runs passes each of
them a ``Phase``, so the bar says which part of the run it is in.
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


class Phase:
    """``inner``, with each description it is given prefixed by the phase's ``name``."""

    def __init__(self, inner: Progress, name: str) -> None:
        self.inner, self.name = inner, name

    def start(self, description: str, total: int) -> None:
        self.inner.start(f"{self.name}: {description}", total)

    def advance(self, n: int = 1) -> None:
        self.inner.advance(n)

    def note(self, text: str) -> None:
        self.inner.note(text)


def note_compiling(progress: Progress, what: str, ready: bool) -> None:
    """Say that ``what``'s compiled kernels are being prepared, unless they are ``ready``.

    numba compiles a kernel on its first call in a process (seconds to tens of seconds),
    or loads it from its cache; either way a silent wait at 0% reads as a hang.
    """
    if not ready:
        progress.note(f"preparing the compiled {what} kernels (compiled once, then cached)")
