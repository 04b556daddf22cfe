"""The run directory: checked before any work, created just before the first file is written.

``--out DIR`` (default ``runs/<command>-<timestamp>``) must be absent or empty
unless ``--force``; its nearest existing ancestor must be writable. Checking
without creating means bad input leaves no directory behind.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError
from orlcli.output import atomic


def default_run_dir(command: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{command}-{stamp}"


def check_run_dir(out: Path, force: bool, resume: bool = False) -> None:
    """Refuse an unusable ``--out`` with a ``ConfigError``; create nothing."""
    if out.exists():
        if not out.is_dir():
            raise ConfigError("out", "a directory path (this path is a file)", str(out))
        if not resume and any(out.iterdir()) and not force:
            raise ConfigError(
                "out", "an empty or new directory, or an existing one with --force", str(out)
            )
        if not os.access(out, os.W_OK | os.X_OK):
            raise ConfigError("out", "a writable directory", str(out))
        return
    ancestor = out.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError("out", "a path inside a writable directory", str(out))


@dataclass
class RunDir:
    """A run directory and the relative paths of the files written into it, in order."""

    path: Path
    files: list[str] = field(default_factory=list)

    def _target(self, relative: str) -> Path:
        if relative not in self.files:
            self.files.append(relative)
        return self.path / relative

    def create(self) -> None:
        self.path.mkdir(parents=True, exist_ok=True)

    def write_csv(self, relative: str, header: list[str], rows: Any) -> Path:
        return atomic.write_csv(self._target(relative), header, rows)

    def write_json(self, relative: str, obj: Any) -> Path:
        return atomic.write_json(self._target(relative), obj)

    def write_text(self, relative: str, text: str) -> Path:
        return atomic.write_text(self._target(relative), text)

    def write_bytes(self, relative: str, data: bytes) -> Path:
        return atomic.write_bytes(self._target(relative), data)

    def save_figure(self, relative: str, figure: Any) -> Path:
        """Render a matplotlib figure to PNG in memory, then write it atomically."""
        import io

        buffer = io.BytesIO()
        figure.savefig(
            buffer, format="png", dpi=120, bbox_inches="tight", metadata={"Software": None}
        )
        return self.write_bytes(relative, buffer.getvalue())
