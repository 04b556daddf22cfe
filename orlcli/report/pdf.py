"""The PDF report, typeset by Typst: A4, a title page, contents, numbered pages, real math.

The ``Report`` goes to Typst as JSON (``sys.inputs``), and the layout is the Typst
program ``templates/report.typ``: headings, tables that break across pages, figures
floated where they fit, the package's prose (its math included) as pandoc's Typst
markup. Every other string of the report is data to Typst, shown as text and never
evaluated. Typst's own fonts are used, never the system's (Libertinus Serif for
text, New Computer Modern Math for math, DejaVu Sans Mono for code), and the
document's date is the run's start, so the same run gives the same bytes anywhere.
Images are read from the run directory, Typst's root; nothing outside it is readable.
"""

from __future__ import annotations

import datetime
import json
import re
from dataclasses import fields
from functools import cache
from pathlib import Path
from typing import Any

from orlcli.output.plotting import PRINT_WIDTH_IN
from orlcli.report.model import Block, Figure, Prose, Report, Section

#: The text width of the page, in inches: a figure prints at its natural width up to this,
#: the width the figures are designed for (so their text prints at the size it was drawn).
TEXT_WIDTH_IN = PRINT_WIDTH_IN


class TypesetError(RuntimeError):
    """Typst refused the document (a bug of the template or of the report's data)."""


@cache
def _template() -> str:
    return (Path(__file__).parent / "templates" / "report.typ").read_text(encoding="utf-8")


#: A word longer than this gets break opportunities (zero-width spaces) every ``_PIECE``
#: characters, so that a run's long identifier or path wraps instead of leaving the page.
_LONG_WORD, _PIECE = 40, 30
_WORD = re.compile(rf"\S{{{_LONG_WORD + 1},}}")


def breakable(value: Any) -> Any:
    """``value`` (text, or lists of text) with break opportunities inside over-long words."""
    if isinstance(value, str):
        return _WORD.sub(
            lambda m: "\u200b".join(
                m.group(0)[i : i + _PIECE] for i in range(0, len(m.group(0)), _PIECE)
            ),
            value,
        )
    if isinstance(value, (list, tuple)):
        return [breakable(v) for v in value]
    return value


#: The text fields of a block, shown as text (paths and prose are left as they are).
_TEXT_FIELDS = frozenset({"text", "caption", "header", "rows", "source"})


def _block(block: Block, markup: dict[str, str]) -> dict[str, Any]:
    data: dict[str, Any] = {"kind": block.kind}
    for field in fields(block):
        value = getattr(block, field.name)
        if isinstance(value, Figure):
            value = _figure(value)
        elif field.name in _TEXT_FIELDS and block.kind != "code":
            value = breakable(value)
        data[field.name] = value
    if isinstance(block, Figure):
        data = _figure(block)
    if isinstance(block, Prose):
        data["markup"] = markup[block.source]
    return data


def _figure(figure: Figure) -> dict[str, Any]:
    return {
        "kind": "figure",
        "path": figure.path,
        "caption": figure.caption,
        "width_in": min(figure.width_in, TEXT_WIDTH_IN),
    }


def _section(section: Section, markup: dict[str, str]) -> dict[str, Any]:
    return {
        "title": section.title,
        "command": section.command,
        "notice": section.notice,
        "item": section.item,
        "question": None if section.question is None else _block(section.question, markup),
        "answer": [_block(b, markup) for b in section.answer],
        "blocks": [_block(b, markup) for b in section.blocks],
        "subsections": [_section(s, markup) for s in section.subsections],
    }


def document(report: Report) -> dict[str, Any]:
    """The report as the JSON the Typst template lays out."""
    from orlcli.report.prose import rendered

    markup = rendered([p.source for p in report.prose()], "typst")
    return {
        "title": report.title,
        "notice": report.notice,
        "facts": [list(fact) for fact in report.facts],
        "text_width_in": TEXT_WIDTH_IN,
        "sections": [_section(s, markup) for s in report.sections],
    }


def render_pdf(report: Report, run_dir: Path) -> bytes:
    """The report as a PDF; images are read from ``run_dir``."""
    import typst

    source = json.dumps(document(report), ensure_ascii=False)
    try:
        # typst's stubs tie root's type to input's: a directory's path, beside the source's bytes
        pdf = typst.compile(  # type: ignore[call-overload]
            _template().encode("utf-8"),
            root=str(Path(run_dir).resolve()),
            format="pdf",
            sys_inputs={"report": source},
            ignore_system_fonts=True,
            timestamp=int(_run_date(report.date).timestamp()),
        )
    except RuntimeError as error:
        raise TypesetError(f"Typst could not typeset the report: {error}") from error
    return bytes(pdf)


def _run_date(text: str | None) -> datetime.datetime:
    """The run's start as the PDF's date (the epoch when not recorded)."""
    epoch = datetime.datetime(1970, 1, 1, tzinfo=datetime.UTC)
    if not text:
        return epoch
    try:
        date = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        return epoch
    return date if date.tzinfo else date.replace(tzinfo=datetime.UTC)
