"""The report as data: sections of blocks, every number already turned into text.

``orlcli.report.reader`` reads a run directory into a ``Report``; the renderers
(``html``, ``markdown``, ``pdf``) lay the same ``Report`` out, so the three formats
cannot say different things. A block holds text and paths only; a renderer escapes
the text for its format. Paths are relative to the run directory, in POSIX form.
``Prose`` is the one block with markup of its own: Markdown with LaTeX math, written
by the package (the answers to the assignment), converted once per format by
``orlcli.report.prose``.

Every number in a report comes from the run's files through ``number`` and its
siblings here, so one rule decides how a value reads in all three formats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

#: What a table cell says for a value the run recorded as null (JSON null, empty CSV cell).
MISSING = "n/a"


def number(value: Any, digits: int = 4) -> str:
    """A value as table text: integers in full, other floats to ``digits`` significant digits."""
    if value is None or value == "":
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            return value
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return MISSING if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    if 10**digits <= abs(value) < 1e15:  # more integer digits than asked: keep them all
        return f"{value:.0f}"
    return f"{value:.{digits}g}"


def interval(low: Any, high: Any, digits: int = 4) -> str:
    """``[low, high]``, or ``n/a`` when the run could not compute the interval."""
    if low is None or high is None:
        return MISSING
    return f"[{number(low, digits)}, {number(high, digits)}]"


def estimate(value: Any, low: Any = None, high: Any = None, digits: int = 4) -> str:
    """``estimate [low, high]``; just the estimate when the interval is missing."""
    text = number(value, digits)
    if value is None or low is None or high is None:
        return text
    return f"{text} {interval(low, high, digits)}"


def verdict(holds: Any) -> str:
    return MISSING if holds is None else ("pass" if holds else "FAIL")


# ----------------------------------------------------------------------------- blocks


@dataclass(frozen=True)
class Text:
    """A paragraph the report writes: a label or a count read from the run, never an answer."""

    text: str
    kind: ClassVar[str] = "text"


@dataclass(frozen=True)
class Prose:
    """Paragraphs the package writes (an answer, a derivation), with the run's numbers in them.

    ``source`` is Markdown with LaTeX math (``$...$`` inline, ``$$...$$`` displayed): the one
    source of every formula, rendered as MathML in HTML, as GitHub math in Markdown and by
    Typst in the PDF. Values from the run are escaped before they enter it.
    """

    source: str
    kind: ClassVar[str] = "prose"


@dataclass(frozen=True)
class Quote:
    """A sentence an engine wrote into the run (a verdict), quoted verbatim with its source."""

    text: str
    source: str  # where it was read, e.g. "part2-riverswim/summary.json: results.comparison"
    kind: ClassVar[str] = "quote"


@dataclass(frozen=True)
class Code:
    """A source excerpt, read from the installed package when the report is made."""

    text: str
    caption: str
    language: str = "python"
    kind: ClassVar[str] = "code"


@dataclass(frozen=True)
class Table:
    """A table of text cells; ``numeric`` marks right-aligned columns."""

    caption: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: tuple[bool, ...]
    source: str  # the file the cells were read from, relative to the run directory
    kind: ClassVar[str] = "table"

    def __post_init__(self) -> None:
        widths = {len(self.header), len(self.numeric), *(len(row) for row in self.rows)}
        if len(widths) != 1:
            raise ValueError(f"table {self.caption!r}: rows, header and numeric differ in width")


@dataclass(frozen=True)
class Figure:
    """A PNG of the run, with its pixel size and resolution (read from the file's header).

    Printed at its natural width (``width / dpi`` inches), at most the page's text width.
    """

    path: str
    caption: str
    width: int
    height: int
    dpi: float = 100.0
    kind: ClassVar[str] = "figure"

    @property
    def width_in(self) -> float:
        return self.width / self.dpi


@dataclass(frozen=True)
class Media:
    """Extra media beside the figures, e.g. an animation of a learned policy (GIF, MP4, WebM).

    HTML plays it, Markdown links it, the PDF shows ``still`` (a PNG frame) when there is
    one and names the file either way. Section builders add these; files of these types
    that no builder claims are collected under "Other figures and media".
    """

    path: str
    caption: str
    mime: str
    still: Figure | None = None
    kind: ClassVar[str] = "media"


Block = Text | Prose | Quote | Code | Table | Figure | Media


@dataclass(frozen=True)
class Section:
    """A heading, the command line that produced its content, its blocks and subsections."""

    anchor: str  # unique in the report; HTML ids and Markdown links use it
    title: str
    blocks: tuple[Block, ...] = ()
    subsections: tuple[Section, ...] = ()
    command: str | None = None
    notice: str | None = None  # a warning shown under the heading, e.g. "--quick" budgets
    #: An item of the assignment ("1.1.1(a)"): then the section reads question, answer,
    #: evidence, and ``blocks`` are the evidence.
    item: str | None = None
    question: Prose | None = None
    answer: tuple[Block, ...] = ()


@dataclass(frozen=True)
class Report:
    """A whole report: the title page's facts, then the sections in the run's order."""

    title: str
    facts: tuple[tuple[str, str], ...]  # (label, value) pairs of the title page
    sections: tuple[Section, ...]
    notice: str | None = None
    date: str | None = None  # the run's start, ISO-8601 UTC (timing.started), if recorded

    def prose(self) -> list[Prose]:
        """Every ``Prose`` block, questions and answers included, in reading order."""
        found: list[Prose] = []
        for _, section in self.walk():
            if section.question is not None:
                found.append(section.question)
            found += [b for b in (*section.answer, *section.blocks) if isinstance(b, Prose)]
        return found

    def walk(self) -> list[tuple[int, Section]]:
        """Every section with its depth (1 for a top-level section), in reading order."""
        out: list[tuple[int, Section]] = []

        def visit(section: Section, depth: int) -> None:
            out.append((depth, section))
            for sub in section.subsections:
                visit(sub, depth + 1)

        for section in self.sections:
            visit(section, 1)
        return out
