"""The one writer of a command's result: its tables as CSV, its documents as JSON, its figures.

A result exposes ``tables()`` (``orlcli.records.Table``), optionally ``documents()``
(``(relative path, JSON value)`` pairs, e.g. saved policies), and ``results()`` for
summary.json. Figures come from the command's figure module as ``(file name,
matplotlib Figure)`` pairs. A library user can call ``write_result`` too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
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
