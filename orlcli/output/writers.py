"""The one writer of a command's result: its tables as CSV, its documents as JSON, its figures.

A result exposes ``tables()`` (``orlcli.records.Table``), optionally ``documents()``
(``(relative path, JSON value)`` pairs, e.g. saved policies), and ``results()`` for
summary.json. Figures come from the command's figure module as ``(file name,
matplotlib Figure)`` pairs. A library user can call ``write_result`` too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from orlcli.output import atomic
from orlcli.output.rundir import RunDir
from orlcli.records import Table


def csv_text(table: Table) -> str:
    """A table's CSV text, exactly as ``orl`` writes it."""
    return atomic.csv_text(table.header, table.rows())


def write_table(run_dir: RunDir, table: Table) -> Path:
    return run_dir.write_csv(table.file, list(table.header), table.rows())


def write_result(
    run_dir: RunDir | Path,
    result: Any,
    figures: Callable[[Any], Iterable[tuple[str, Any]]] | None = None,
) -> RunDir:
    """Write every table, document and (when ``figures`` is given) figure of ``result``."""
    if not isinstance(run_dir, RunDir):
        run_dir = RunDir(Path(run_dir))
        run_dir.create()
    for table in result.tables():
        write_table(run_dir, table)
    for relative, document in getattr(result, "documents", lambda: ())():
        run_dir.write_json(relative, document)
    if figures is not None:
        for name, figure in figures(result):
            run_dir.save_figure(name, figure)
    return run_dir


#: The banner on every figure of ``orl assignment --quick``.
QUICK_BANNER = "orl assignment --quick: tiny budgets, not the assignment's numbers"


def figures_of(command: str) -> Callable[[Any], Iterable[tuple[str, Any]]]:
    """The ``figures(result)`` function of ``command``'s figure module."""
    import importlib

    return importlib.import_module(f"orlcli.output.figures_{command}").figures


def _with_banner(figures: Callable[[Any], Iterable[tuple[str, Any]]], banner: str):
    def marked(result: Any) -> Iterable[tuple[str, Any]]:
        for name, figure in figures(result):
            figure.text(0.5, 1.0, banner, ha="center", va="bottom", color="C3", fontsize=9)
            yield name, figure

    return marked


def write_assignment_parts(
    run_dir: RunDir,
    result: Any,
    plots: bool,
    seconds: Mapping[str, float],
    logs: Mapping[str, Any],
) -> Any:
    """Each part of an ``orl assignment`` result into its sub-directory, with its summary.json.

    ``seconds`` and ``logs`` (trial logs, ``TrialLog``) by part name give each part's
    summary.json its ``timing``: the part's ``wall_seconds`` and its trials' ``tasks``.
    Returns the result with each part's files recorded.
    """
    import dataclasses

    from orlcli.output.summary import build_summary

    runs = []
    for run in result.parts:
        if run.result is None:
            runs.append(run)
            continue
        part = run_dir.sub(run.part.name)
        figures = figures_of(run.part.command) if plots else None
        if figures is not None and result.config.quick:
            figures = _with_banner(figures, QUICK_BANNER)
        write_result(part, run.result, figures)
        prefix = f"{run.part.name}/"
        files = [f[len(prefix) :] for f in run_dir.files if f.startswith(prefix)]
        summary = build_summary(
            run.part.command,
            run.config,
            run.config.seed,
            run.result.results(),
            [*files, "summary.json"],
            seconds[run.part.name],
            tasks=logs[run.part.name].seconds() if run.part.name in logs else None,
        )
        if result.config.quick:
            summary["quick"] = QUICK_BANNER
        part.write_json("summary.json", summary)
        runs.append(dataclasses.replace(run, files=tuple(prefix + f for f in summary["files"])))
    return dataclasses.replace(result, parts=tuple(runs))
