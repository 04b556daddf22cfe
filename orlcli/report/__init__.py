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
    run_dir: Path | str,
    out: Path | str | None = None,
    formats: Iterable[str] = FORMATS,
    *,
    force: bool = False,
) -> list[Path]:
    """Write the report of the run in ``run_dir`` into ``out`` (default: the run directory).

    The run is recognised first (its summary.json), and the destination checked (a
    directory that can be written, created if missing) before any work. A report file
    already there is replaced only if an earlier report wrote it, or with ``force``.
    The best policy's animation is drawn only when the destination is the run itself:
    a report writes nothing outside its destination. Returns the paths written, in
    ``FORMATS`` order. Each file is written atomically.
    """
    from orlcli.output import atomic
    from orlcli.report.reader import read_report
    from orlcli.report.runfiles import read_summary

    run_dir = Path(run_dir)
    read_summary(run_dir)
    target = run_dir if out is None else Path(out)
    chosen = [f for f in FORMATS if f in set(formats)]
    prepare_destination(target, [FILE_NAMES[kind] for kind in chosen], force=force)
    if _same_directory(run_dir, target):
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


#: What each report file carries that says orl report wrote it, and where to look.
MARKERS = {
    "report.html": (rb'<meta name="generator" content="orl report">', "head"),
    "report.md": (rb"Written by orl report from the files of the run\.", "tail"),
    "report.pdf": (rb"/Author ?\(orl report\)", "tail"),  # Typst's, and the earlier fpdf2's
}


def written_by_report(path: Path) -> bool:
    """Whether the file at ``path`` is a report that ``orl report`` wrote (by its marker)."""
    import os
    import re
    import stat

    marker, where = MARKERS.get(path.name, (b"", "head"))
    try:
        info = os.lstat(path)
        if not marker or not stat.S_ISREG(info.st_mode):
            return False
        with open(path, "rb") as handle:
            if where == "tail":
                handle.seek(max(0, info.st_size - 65536))
            return re.search(marker, handle.read(65536)) is not None
    except OSError:
        return False


def prepare_destination(target: Path, names: list[str], *, force: bool = False) -> None:
    """Make sure ``target`` is a writable directory and no report file there is someone else's.

    Raises ``ConfigError`` naming ``out`` (the directory) or ``force`` (a file that an
    earlier report did not write), before anything is computed or written.
    """
    import os

    from orlcli.errors import ConfigError

    if target.exists() and not target.is_dir():
        raise ConfigError("out", "a directory, or a path where one can be created", str(target))
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise ConfigError("out", "a directory that can be created", f"{target}: {reason}") from None
    if not os.access(target, os.W_OK | os.X_OK):
        raise ConfigError("out", "a directory this user can write", str(target))
    for name in names:
        path = target / name
        if (path.exists() or path.is_symlink()) and not force and not written_by_report(path):
            raise ConfigError(
                "force",
                "replacing only a report that orl report wrote; pass --force to replace "
                "another file",
                str(path),
            )


def _same_directory(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


#: The animation of a run's best policy, and the filmstrip that stands in for it on paper.
MEDIA_NAME, FILMSTRIP_NAME = "best_policy.gif", "best_policy_filmstrip.png"
#: Steps animated in a report (10 s at 50 fps): enough to see a policy hold or fall.
MEDIA_FRAMES = 500


def add_policy_media(run_dir: Path) -> list[Path]:
    """Animate the best policy of every neuroevo or doublepole (part) directory of the run.

    Written once, beside the run's figures (``best_policy.gif`` and its 4-frame filmstrip);
    an existing animation is kept, so reports of the same run stay byte-identical.
    """
    from orlcli.errors import ConfigError
    from orlcli.output import atomic
    from orlcli.report.runfiles import read_summary

    written = []
    for directory in _run_directories(run_dir):
        if (directory / MEDIA_NAME).exists() or (directory / MEDIA_NAME).is_symlink():
            continue
        try:
            command = read_summary(directory, run_dir).get("command")
        except ConfigError:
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


def _run_directories(run_dir: Path) -> list[Path]:
    """The run itself and, for a multi-part run, each part it lists (never a walk)."""
    from orlcli.errors import ConfigError
    from orlcli.report.reader import part_names
    from orlcli.report.runfiles import read_summary

    try:
        names = part_names(read_summary(run_dir).get("results"))
    except ConfigError:
        return []
    inside = []
    for directory in (run_dir, *(run_dir / name for name in names)):
        try:
            if not directory.is_symlink() and directory.resolve().is_relative_to(run_dir.resolve()):
                inside.append(directory)
        except OSError:
            continue
    return inside


def link_base(run_dir: Path, target: Path) -> str:
    """The run directory as a relative URL prefix from ``target`` ("" when they are one)."""
    relative = os.path.relpath(run_dir.resolve(), target.resolve())
    return "" if relative == "." else Path(relative).as_posix() + "/"
