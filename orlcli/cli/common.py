"""The one path every command takes: validate, check --out, compute, write, report.

A command builds its frozen engine config (which validates itself) and calls
``execute`` with three small functions: ``compute`` runs the engine, ``write``
hands the result to writers, ``render`` prints the human-readable table. This
module owns the run directory, summary.json, ``--json`` and the exit code.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orlcli.cli.options import CommonOptions
from orlcli.errors import ConfigError
from orlcli.output import atomic
from orlcli.output.console import (
    ProgressFn,
    progress_bar,
    progress_enabled,
    stderr_console,
    stdout_console,
)
from orlcli.output.rundir import RunDir, check_run_dir, default_run_dir
from orlcli.output.summary import build_summary
from orlcli.seeding import resolve_seed


@dataclass
class RunContext:
    """What ``compute`` and ``write`` may use: the run directory, the options, progress."""

    command: str
    run_dir: RunDir
    options: CommonOptions
    config: Any

    def progress(self, description: str, total: int) -> AbstractContextManager[ProgressFn]:
        enabled = progress_enabled(self.options.quiet or self.options.json)
        return progress_bar(description, total, enabled)

    def note(self, text: str) -> None:
        """A diagnostic line on stderr (suppressed by --quiet and --json)."""
        if not (self.options.quiet or self.options.json):
            stderr_console().print(text, highlight=False)


def seed_of(options: CommonOptions) -> int:
    """The run's seed: the user's, or a fresh one that the summary records."""
    return resolve_seed(options.seed)


def execute(
    command: str,
    options: CommonOptions,
    config: Any,
    compute: Callable[[RunContext], Any],
    results_of: Callable[[Any], Any],
    write: Callable[[RunContext, Any], None] | None = None,
    render: Callable[[Any, Any], None] | None = None,
    exit_code_of: Callable[[Any], int] | None = None,
    seed: int | None = None,
    resume_dir: Path | None = None,
) -> int:
    """Run one command end to end and return its exit code.

    ``config`` must already be validated (construct it before calling, so a
    ``ConfigError`` leaves nothing behind). ``write`` may write CSV and, when
    ``ctx.options.plots``, PNG files; ``summary.json`` is always written last.
    """
    out = resume_dir if resume_dir is not None else (options.out or default_run_dir(command))
    check_run_dir(out, options.force, resume=resume_dir is not None)
    ctx = RunContext(command, RunDir(Path(out)), options, config)
    started = time.perf_counter()
    try:
        ctx.run_dir.create()
    except OSError as error:
        raise ConfigError(
            "out", "a directory that can be created", f"{out}: {error.strerror}"
        ) from None
    result = compute(ctx)
    if write is not None:
        write(ctx, result)
    wall = time.perf_counter() - started
    files = [*ctx.run_dir.files, "summary.json"]
    summary = build_summary(command, config, seed, results_of(result), files, wall)
    atomic.write_json(ctx.run_dir.path / "summary.json", summary)
    if options.json:
        print(atomic.json_text(summary), end="")
    else:
        if render is not None:
            render(stdout_console(), result)
        ctx.note(f"wrote {len(files)} files to {ctx.run_dir.path}")
    return 0 if exit_code_of is None else exit_code_of(result)
