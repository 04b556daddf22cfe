"""``orl report``: a run directory as a document a person reads, in HTML, Markdown and PDF.

``read_report`` (``orlcli.report.reader``) reads the run's summary.json and CSVs
into a ``Report`` (``orlcli.report.model``): sections of tables, figures, quotes,
source excerpts and the package's prose (the assignment's answers, with math),
every number already text. Three renderers lay out that one model: HTML and
Markdown through Jinja2 templates (``templates/``), the PDF through Typst
(``templates/report.typ``); pandoc converts the prose for each. ``write_report``
writes the chosen formats into the run directory or another one. The libraries
load only here, when a report is made.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

#: The formats, in the order they are written, and their file names.
FORMATS = ("html", "md", "pdf")
FILE_NAMES = {"html": "report.html", "md": "report.md", "pdf": "report.pdf"}


def write_report(
    run_dir: Path | str, out: Path | str | None = None, formats: Iterable[str] = FORMATS
) -> list[Path]:
    """Write the report of the run in ``run_dir`` into ``out`` (default: the run directory).

    Returns the paths written, in ``FORMATS`` order. Each file is written atomically.
    """
    from orlcli.output import atomic
    from orlcli.report.reader import read_report

    run_dir = Path(run_dir)
    target = run_dir if out is None else Path(out)
    chosen = [f for f in FORMATS if f in set(formats)]
    add_policy_media(run_dir)
    report = read_report(run_dir)
    written = []
    for kind in chosen:
        path = target / FILE_NAMES[kind]
        if kind == "html":
            from orlcli.report.templating import render_html

            atomic.write_text(path, render_html(report, run_dir))
        elif kind == "md":
            from orlcli.report.templating import render_markdown

            atomic.write_text(path, render_markdown(report, link_base(run_dir, target)))
        else:
            from orlcli.report.pdf import render_pdf

            atomic.write_bytes(path, render_pdf(report, run_dir))
        written.append(path)
    return written


#: The animation of a run's best policy, and the filmstrip that stands in for it on paper.
MEDIA_NAME, FILMSTRIP_NAME = "best_policy.gif", "best_policy_filmstrip.png"
#: Steps animated in a report (10 s at 50 fps): enough to see a policy hold or fall.
MEDIA_FRAMES = 500


def add_policy_media(run_dir: Path) -> list[Path]:
    """Animate the best policy of every neuroevo or doublepole (part) directory of the run.

    Written once, beside the run's figures (``best_policy.gif`` and its 8-frame filmstrip);
    an existing animation is kept, so reports of the same run stay byte-identical.
    """
    import json

    from orlcli.output import atomic

    written = []
    for summary in sorted(run_dir.glob("**/summary.json")):
        directory = summary.parent
        if (directory / MEDIA_NAME).exists():
            continue
        try:
            command = json.loads(summary.read_text(encoding="utf-8")).get("command")
        except (OSError, ValueError, AttributeError):
            continue
        if command not in ("neuroevo", "doublepole"):
            continue
        from orlcli.output.animation import best_policy_media

        media = best_policy_media(directory, max_frames=MEDIA_FRAMES)
        if media is None:
            continue
        written.append(atomic.write_bytes(directory / MEDIA_NAME, media.gif))
        written.append(atomic.write_bytes(directory / FILMSTRIP_NAME, media.filmstrip))
        atomic.write_text(directory / "best_policy.txt", media.caption + "\n")
    return written


def link_base(run_dir: Path, target: Path) -> str:
    """The run directory as a relative URL prefix from ``target`` ("" when they are one)."""
    relative = os.path.relpath(run_dir.resolve(), target.resolve())
    return "" if relative == "." else Path(relative).as_posix() + "/"
