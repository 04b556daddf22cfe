"""The PDF report: A4, a title page naming the run, contents, numbered pages, tables, figures.

Drawn with fpdf2 (pure Python, no system libraries). Text is set in DejaVu Sans,
the TrueType font matplotlib ships (a dependency already), so symbols such as
sigma, <= and theta* print as themselves; where those font files are missing the
core PDF fonts are used and the few non-Latin-1 symbols are spelt out
(``TRANSLITERATION``), deliberately rather than as question marks.
"""

from __future__ import annotations

import datetime
import importlib.util
import struct
from pathlib import Path
from typing import Any

from fpdf import FPDF, FontFace
from fpdf.enums import TableBordersLayout, XPos, YPos

from orlcli.report.model import Block, Figure, Media, Report, Section, Table

#: Spellings of the symbols a report may hold, for the core fonts (Latin-1 only).
TRANSLITERATION = {
    "σ": "sigma",
    "θ": "theta",
    "Φ": "Phi",
    "φ": "phi",
    "π": "pi",
    "γ": "gamma",
    "ε": "eps",
    "α": "alpha",
    "λ": "lambda",
    "μ": "mu",
    "Σ": "Sum",
    "≤": "<=",
    "≥": ">=",
    "≠": "!=",
    "‖": "||",
    "–": "-",
    "—": "-",
    "’": "'",
    "‘": "'",
    "“": '"',
    "”": '"',
    "…": "...",
    "∞": "inf",
    "→": "->",
    "−": "-",
}

PAGE_W, MARGIN = 210.0, 16.0
CONTENT_W = PAGE_W - 2 * MARGIN
INK, MUTED, RULE, TINT, WARN = (
    (29, 35, 43),
    (91, 102, 114),
    (214, 219, 225),
    (244, 246, 248),
    (
        156,
        42,
        0,
    ),
)
#: Pixels per millimetre at which figures print at most (matplotlib's PNGs are ~120 dpi).
PIXELS_PER_MM = 120 / 25.4
MAX_FIGURE_H = 200.0


def _dejavu() -> dict[str, Path] | None:
    """matplotlib's DejaVu fonts, found without importing matplotlib; None if absent."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations))) / "mpl-data" / "fonts" / "ttf"
    files = {
        "": "DejaVuSans.ttf",
        "B": "DejaVuSans-Bold.ttf",
        "I": "DejaVuSans-Oblique.ttf",
        "BI": "DejaVuSans-BoldOblique.ttf",
        "mono": "DejaVuSansMono.ttf",
    }
    paths = {style: folder / name for style, name in files.items()}
    return paths if all(p.is_file() for p in paths.values()) else None


class ReportPDF(FPDF):
    """An A4 document whose footer names the report and numbers the pages."""

    def __init__(self, report: Report, fonts: dict[str, Path] | None) -> None:
        super().__init__(orientation="portrait", unit="mm", format="A4")
        self.report = report
        self.unicode = fonts is not None
        if fonts is not None:
            for style in ("", "B", "I", "BI"):
                self.add_font("DejaVu", style, str(fonts[style]))
            self.add_font("DejaVuMono", "", str(fonts["mono"]))
            self.sans, self.mono = "DejaVu", "DejaVuMono"
        else:
            self.sans, self.mono = "helvetica", "courier"
        self.set_margins(MARGIN, MARGIN, MARGIN)
        self.set_auto_page_break(True, margin=MARGIN + 4)
        self.set_text_color(*INK)
        self.set_draw_color(*RULE)

    def text_of(self, text: str) -> str:
        """``text`` as the current fonts can print it."""
        if self.unicode:
            return text
        plain = "".join(TRANSLITERATION.get(ch, ch) for ch in text)
        return plain.encode("latin-1", "replace").decode("latin-1")

    def footer(self) -> None:
        self.set_y(-MARGIN)
        self.set_font(self.sans, "", 8)
        self.set_text_color(*MUTED)
        line = f"{self.report.title} - page {self.page_no()} of {{nb}}"
        self.cell(0, 5, self.text_of(line), align="C")
        self.set_text_color(*INK)

    # ------------------------------------------------------------------ text

    def paragraph(self, text: str, size: float = 10, style: str = "", color=INK, h=None) -> None:
        self.set_font(self.sans, style, size)
        self.set_text_color(*color)
        self.multi_cell(
            0,
            h or size * 0.5,
            self.text_of(text),
            align="L",
            new_x=XPos.LMARGIN,
            new_y=YPos.NEXT,
        )
        self.set_text_color(*INK)

    def preformatted(self, text: str, size: float, fill=TINT, color=INK) -> None:
        self.set_font(self.mono, "", size)
        self.set_fill_color(*fill)
        self.set_text_color(*color)
        self.multi_cell(
            0,
            size * 0.45,
            self.text_of(text),
            fill=True,
            padding=(1.5, 2.5),
            new_x=XPos.LMARGIN,
            new_y=YPos.NEXT,
        )
        self.set_text_color(*INK)
        self.set_fill_color(255, 255, 255)

    def gap(self, mm: float = 2.5) -> None:
        self.ln(mm)


# ----------------------------------------------------------------------------- blocks


def _heading(pdf: ReportPDF, section: Section, depth: int) -> None:
    if depth == 1:
        if pdf.get_y() > pdf.t_margin + 0.1:  # the contents leave a fresh page behind
            pdf.add_page()
    elif pdf.will_page_break(14 + _kept_height(section.blocks[0] if section.blocks else None)):
        pdf.add_page()  # a heading stays with the start of what follows it
    else:
        pdf.gap(3)
    pdf.start_section(pdf.text_of(section.title), level=depth - 1, strict=False)
    size = {1: 16, 2: 12.5}.get(depth, 11)
    pdf.paragraph(section.title, size=size, style="B", h=size * 0.55)
    if depth == 1:
        pdf.set_draw_color(*RULE)
        pdf.line(MARGIN, pdf.get_y() + 1, PAGE_W - MARGIN, pdf.get_y() + 1)
        pdf.gap(3)
    if section.command:
        pdf.preformatted(f"$ {section.command}", 8.5, fill=INK, color=TINT)
        pdf.gap(2)
    if section.notice:
        pdf.paragraph(section.notice, size=9.5, style="B", color=WARN)
        pdf.gap(2)


def _column_widths(pdf: ReportPDF, table: Table) -> list[float]:
    """Column widths as a browser lays out a table: no word is broken while there is room.

    Each column gets at least its longest word and at most its longest line; the room
    between is shared in proportion to what each column would still take.
    """
    pad = 2.8
    shortest, longest = [], []
    for i, head in enumerate(table.header):
        cells = [pdf.text_of(row[i]) for row in table.rows]
        words = [w for c in cells for w in c.split()]
        pdf.set_font(style="B")
        head_words = [pdf.get_string_width(w) for w in pdf.text_of(head).split()] or [0.0]
        pdf.set_font(style="")
        word = max([max(head_words), *(pdf.get_string_width(w) for w in words)])
        line = max([max(head_words), *(pdf.get_string_width(c) for c in cells)])
        shortest.append(word + pad)
        longest.append(line + pad)
    if sum(longest) <= CONTENT_W:
        return longest
    if sum(shortest) >= CONTENT_W:
        return [CONTENT_W * w / sum(shortest) for w in shortest]
    spare = (CONTENT_W - sum(shortest)) / (sum(longest) - sum(shortest))
    return [lo + (hi - lo) * spare for lo, hi in zip(shortest, longest, strict=True)]


def _table_font(table: Table) -> float:
    return 8 if len(table.header) <= 6 else 7


def _kept_height(block: Block | None) -> float:
    """The height a block needs on its page before it starts (its unbreakable start)."""
    if isinstance(block, Table):  # a short table whole, a long one with its first rows
        return min((len(block.rows) + 2) * (_table_font(block) * 0.5 + 1.6) + 12, 70)
    if isinstance(block, Figure):
        return _figure_size(block)[1] + 10
    return 20


def _table(pdf: ReportPDF, table: Table) -> None:
    size = _table_font(table)
    if pdf.will_page_break(_kept_height(table)):
        pdf.add_page()
    pdf.paragraph(table.caption, size=9, style="B", h=4.5)
    pdf.paragraph(f"({table.source})", size=7.5, color=MUTED, h=3.8)
    pdf.gap(1)
    pdf.set_font(pdf.sans, "", size)
    widths = _column_widths(pdf, table)
    align = tuple("RIGHT" if numeric else "LEFT" for numeric in table.numeric)
    with pdf.table(
        width=sum(widths),
        col_widths=tuple(widths),
        text_align=align,
        align="LEFT",
        line_height=size * 0.5,
        borders_layout=TableBordersLayout.HORIZONTAL_LINES,
        headings_style=FontFace(emphasis="BOLD", fill_color=TINT),
        padding=(0.8, 1.2),
    ) as grid:
        for cells in (table.header, *table.rows):
            row = grid.row()
            for cell in cells:
                row.cell(pdf.text_of(cell))
    pdf.gap(3)


def _figure_size(figure: Figure) -> tuple[float, float]:
    """Width and height on the page, in mm: at most the text width and ``MAX_FIGURE_H``."""
    width = min(CONTENT_W, figure.width / PIXELS_PER_MM)
    height = width * figure.height / figure.width
    if height > MAX_FIGURE_H:
        width, height = width * MAX_FIGURE_H / height, MAX_FIGURE_H
    return width, height


def _figure(pdf: ReportPDF, figure: Figure, run_dir: Path, caption: str | None = None) -> None:
    width, height = _figure_size(figure)
    if pdf.will_page_break(height + 10):
        pdf.add_page()
    pdf.image(
        str(run_dir / figure.path),
        x=MARGIN + (CONTENT_W - width) / 2,
        w=width,
        h=height,
        alt_text=pdf.text_of(figure.caption),
    )
    pdf.gap(1)
    pdf.paragraph(f"{caption or figure.caption} ({figure.path})", size=8, color=MUTED, h=4)
    pdf.gap(3)


def _block(pdf: ReportPDF, block: Block, run_dir: Path) -> None:
    if block.kind == "text":
        pdf.paragraph(block.text)
        pdf.gap(2)
    elif block.kind == "quote":
        top = pdf.get_y()
        pdf.set_left_margin(MARGIN + 4)
        pdf.set_x(MARGIN + 4)
        pdf.paragraph(block.text, size=9.5, style="I", h=4.8)
        pdf.paragraph(f"from {block.source}", size=7.5, color=MUTED, h=3.8)
        pdf.set_left_margin(MARGIN)
        bottom = pdf.get_y()
        if pdf.page_no() and bottom > top:  # the bar of a quote split over pages is dropped
            pdf.set_draw_color(31, 95, 168)
            pdf.set_line_width(0.8)
            pdf.line(MARGIN + 1, top, MARGIN + 1, bottom)
            pdf.set_line_width(0.2)
            pdf.set_draw_color(*RULE)
        pdf.gap(2.5)
    elif block.kind == "code":
        pdf.paragraph(block.caption, size=8, style="I", color=MUTED, h=4)
        pdf.gap(1)
        pdf.preformatted(block.text, 7.5)
        pdf.gap(3)
    elif block.kind == "table":
        _table(pdf, block)
    elif block.kind == "figure":
        _figure(pdf, block, run_dir)
    elif block.kind == "media":
        _media(pdf, block, run_dir)


def _media(pdf: ReportPDF, media: Media, run_dir: Path) -> None:
    note = f"{media.caption}: {media.mime} file {media.path}; the HTML report plays it"
    still = media.still
    if still is None and media.mime == "image/gif":  # paper shows a GIF's first frame
        head = (run_dir / media.path).read_bytes()[:10]
        width, height = struct.unpack("<HH", head[6:10])
        still = Figure(media.path, media.caption, width, height) if width and height else None
    if still is not None:
        _figure(pdf, still, run_dir, caption=note)
    else:
        pdf.paragraph(note, size=9, style="I")
        pdf.gap(2)


def _title_page(pdf: ReportPDF, report: Report) -> None:
    pdf.add_page()
    pdf.set_y(45)
    pdf.paragraph(report.title, size=22, style="B", h=11)
    pdf.gap(4)
    if report.notice:
        pdf.paragraph(report.notice, size=11, style="B", color=WARN, h=6)
        pdf.gap(4)
    pdf.set_font(pdf.sans, "", 9.5)
    label_w = max(pdf.get_string_width(pdf.text_of(label)) for label, _ in report.facts) + 6
    with pdf.table(
        width=CONTENT_W,
        col_widths=(label_w, CONTENT_W - label_w),
        text_align=("LEFT", "LEFT"),
        first_row_as_headings=False,
        borders_layout=TableBordersLayout.HORIZONTAL_LINES,
        line_height=5,
        padding=(1.2, 1.5),
    ) as grid:
        for label, value in report.facts:
            row = grid.row()
            row.cell(pdf.text_of(label), style=FontFace(emphasis="BOLD"))
            row.cell(pdf.text_of(value))
    pdf.gap(6)
    pdf.paragraph(
        "Every number in this report is read from the run's summary.json and CSV files; "
        "each section opens with the command that produced it.",
        size=9,
        color=MUTED,
    )


def _contents(pdf: FPDF, outline: list[Any]) -> None:
    assert isinstance(pdf, ReportPDF)
    pdf.set_xy(MARGIN, MARGIN)
    pdf.paragraph("Contents", size=16, style="B", h=9)
    pdf.gap(3)
    for entry in outline:
        indent = 6 * entry.level
        size = 10.5 if entry.level == 0 else 9.5
        pdf.set_font(pdf.sans, "B" if entry.level == 0 else "", size)
        link = pdf.add_link(page=entry.page_number)
        pdf.set_x(MARGIN + indent)
        pdf.cell(CONTENT_W - indent - 12, size * 0.55, entry.name, link=link, new_x=XPos.RIGHT)
        pdf.cell(12, size * 0.55, str(entry.page_number), align="R", link=link)
        pdf.ln(size * 0.55 + (1.5 if entry.level == 0 else 0.6))


def render_pdf(report: Report, run_dir: Path) -> bytes:
    """The PDF of ``report``; figures are read from ``run_dir``. Equal inputs, equal bytes."""
    pdf = ReportPDF(report, _dejavu())
    pdf.set_title(pdf.text_of(report.title))
    pdf.set_author("orl report")
    pdf.set_creator("orl report")
    pdf.set_lang("en")
    pdf.set_creation_date(_run_date(report.date))
    _title_page(pdf, report)
    pdf.add_page()
    pdf.insert_toc_placeholder(_contents, pages=1, allow_extra_pages=True)
    for depth, section in report.walk():
        _heading(pdf, section, depth)
        for block in section.blocks:
            _block(pdf, block, run_dir)
    return bytes(pdf.output())


def _run_date(text: str | None) -> datetime.datetime:
    """The run's start as the PDF's creation date (the epoch when not recorded)."""
    if text:
        try:
            return datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
        except ValueError:
            pass
    return datetime.datetime(1970, 1, 1, tzinfo=datetime.UTC)
