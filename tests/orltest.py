"""Test helpers shared by every test module: run ``orl`` as a real subprocess, read summaries."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


def orl_command() -> list[str]:
    """The installed console script, or the same entry point through this interpreter."""
    script = shutil.which("orl", path=str(Path(sys.executable).parent)) or shutil.which("orl")
    if script:
        return [script]
    return [sys.executable, "-c", "from orlcli.cli.app import main; main()"]


def run_orl(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONHASHSEED="0")
    return subprocess.run(
        [*orl_command(), *args], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=env
    )


def load_summary(directory: Path) -> dict:
    return json.loads((directory / "summary.json").read_text())


# ----------------------------------------------------------------------------- sweep fixtures
# Module-level, so spawned worker processes can import them by name.


@dataclass(frozen=True)
class SquareSpec:
    index: int

    @property
    def key(self) -> str:
        return f"t-{self.index}"


@dataclass(frozen=True)
class Square:
    index: int
    square: int


def square(spec: SquareSpec) -> Square:
    return Square(spec.index, spec.index**2)
