"""``orl report DIR``: a run directory as report.html, report.md and report.pdf.

Works on any run directory: one command's, ``orl assignment``'s, or any multi-part
run's. The report's libraries (Jinja2, pandoc, Typst) load only when it runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from orlcli.cli.options import ConfigOption, parse_path

COMMAND = "report"
#: The formats ``--format`` accepts (``orlcli.report.FORMATS``, kept here so --help loads nothing).
FORMATS = ("html", "md", "pdf")


def parse_formats(text: str) -> list[str]:
    """``html,md,pdf`` or any non-empty subset of it, in any order."""
    chosen = [part.strip().lower() for part in text.split(",")]
    unknown = [part for part in chosen if part not in FORMATS]
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], FORMATS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise typer.BadParameter(
            f"accepts a comma-separated list of {', '.join(FORMATS)} (got {unknown[0]!r}{hint})",
            param_hint="--format",
        )
    return chosen


def report(
    directory: Annotated[
        Path,
        typer.Argument(
            parser=parse_path,
            metavar="DIR",
            help="A run directory: one command's, orl assignment's, or a multi-part run's.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            parser=parse_path,
            metavar="<path>",
            help="Write the report files into this directory instead of DIR (created if "
            "missing; the Markdown links the run's figures relative to it).",
            show_default=False,
        ),
    ] = None,
    formats: Annotated[
        str,
        typer.Option(
            "--format",
            metavar="<formats>",
            help="Comma-separated formats to write: html, md, pdf.",
        ),
    ] = "html,md,pdf",
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Replace report files at the destination that orl report did not write.",
        ),
    ] = False,
    config: ConfigOption = None,  # read by its callback: the defaults of the options above
) -> None:
    """Write the report of a run: one self-contained HTML page, Markdown and an A4 PDF.

    Every number is read from the run's summary.json and CSV files. Writes
    report.html, report.md and report.pdf (see --format) and prints their paths.
    """
    from orlcli.errors import ConfigError
    from orlcli.report import write_report

    chosen = parse_formats(formats)
    try:
        written = write_report(directory, out, chosen, force=force)
    except ConfigError as error:
        shown = "" if error.got is None else f" (got {error.got})"
        hint = {"out": "--out", "force": "--force"}.get(error.field, "DIR")
        raise typer.BadParameter(f"expected {error.accepts}{shown}", param_hint=hint) from None
    for path in written:
        print(path)


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(report)
