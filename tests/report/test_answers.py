"""The report as a reference solution: every item of the assignment, answered in all three formats.

A grader's checklist on the committed ``orl assignment --seed 2025`` run: each item
appears in report.md, report.html and report.pdf with a question, an answer and
evidence, in the assignment's order; the math is typeset (no LaTeX source leaks into
what a reader sees); the answers' numbers are the run's.
"""

from __future__ import annotations

import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from orlcli.report import write_report
from orlcli.report.answers import ITEMS, answer, math, question
from orlcli.report.model import Prose, number

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "docs" / "assignment" / "run"
#: The items of the assignment that ask for an answer, as the assignment numbers them.
ASSIGNMENT_ITEMS = [
    "1.1.1(a)",
    "1.1.1(b)",
    "1.1.1(c)",
    "1.1.2(a)",
    "1.1.2(b)",
    "1.1.2(c)",
    "1.2.1",
    "1.2.2",
    "2(i)",
    "2(ii)",
    "2(iii)",
    "3(i)",
    "3(ii)",
    "3(iii)",
]
#: LaTeX or ASCII math that must never reach a reader as text.
LEAKS = ("$", "\\frac", "^T", "\\mathbf", "\\sum", "\\sigma", "\\lVert")


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> Path:
    """The committed assignment run, copied, with its three reports written anew."""
    run = tmp_path_factory.mktemp("answers") / "run"
    shutil.copytree(COMMITTED, run)
    for name in ("report.html", "report.md", "report.pdf"):
        (run / name).unlink(missing_ok=True)
    write_report(run)
    return run


def test_every_item_is_in_the_package_in_order() -> None:
    assert [item.number for item in ITEMS] == ASSIGNMENT_ITEMS
    for item in ITEMS:
        restated = question(item).source
        assert restated, item.number
        assert "{{" not in restated, item.number
        assert "\n\n" not in restated, item.number


def test_math_takes_numbers_only() -> None:
    assert math(0.5) == "0.5"
    assert math("3.2e-16") == r"3.2 \times 10^{-16}"
    assert math(float("inf")) == r"\infty"
    for bad in ("1}", "x", "[1, 2]", "1 \\\\", "$1$"):
        with pytest.raises(ValueError, match="not a number, cannot go into math"):
            math(bad)


def test_run_values_are_escaped_in_text() -> None:
    item = next(i for i in ITEMS if i.number == "1.2.1")
    text = answer(item, weights="*bold* $x$ <b>").source
    assert r"\*bold\* \$x\$ \<b\>" in text


def test_answers_quote_the_run(reports: Path) -> None:
    markdown = (reports / "report.md").read_text(encoding="utf-8")
    neuro = json.loads((reports / "part1_2-neuroevo" / "summary.json").read_text())["results"]
    river = json.loads((reports / "part2-riverswim" / "summary.json").read_text())["results"]
    shape = json.loads((reports / "part3-shape" / "summary.json").read_text())["results"]
    bias = neuro["by_architecture"]["bias"]
    quoted = [
        f"the mean was {number(bias['evaluations_mean']['estimate'])} evaluations",
        f"{number(neuro['comparison']['evaluations']['median_bias'])} evaluations with biases",
        number(river["variants"]["standard"]["final"]["q_error"]),
        f"median step of {number(river['variants']['uniform-reward']['settle_time']['median'])}",
        f"{number(shape['shaped_reward'][-1][1], 4)} at the right bank",
    ]
    for text in quoted:
        assert text in markdown, text


class _Items(HTMLParser):
    """The text of each item's question, answer and evidence in the HTML report."""

    def __init__(self) -> None:
        super().__init__()
        self.items: dict[str, dict[str, str]] = {}
        self.order: list[str] = []
        self._item: str | None = None
        self._part: str | None = None
        self._depth = 0
        self._hidden = 0

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        if tag == "section" and "data-item" in attributes:
            self._item = attributes["data-item"]
            self.order.append(self._item)
            self.items[self._item] = {"question": "", "answer": "", "evidence": ""}
        elif tag == "div" and self._item and attributes.get("class") in self.items[self._item]:
            self._part, self._depth = attributes["class"], 0
        if self._part and tag == "div":
            self._depth += 1
        if tag == "annotation":
            self._hidden += 1

    def handle_endtag(self, tag):
        if tag == "annotation":
            self._hidden -= 1
        if self._part and tag == "div":
            self._depth -= 1
            if self._depth == 0:
                self._part = None

    def handle_data(self, data):
        if self._item and self._part and not self._hidden:
            self.items[self._item][self._part] += data


def _visible_html_text(html: str) -> str:
    html = re.sub(r"<annotation[^>]*>.*?</annotation>", "", html, flags=re.S)
    html = re.sub(r"<(style|script)[^>]*>.*?</\1>", "", html, flags=re.S)
    html = re.sub(r'src="data:[^"]*"', "", html)
    return _without_prompts(re.sub(r"<[^>]+>", " ", html))


def _without_prompts(text: str) -> str:
    """Text less the shell prompts of the printed command lines ("$ orl ...")."""
    return re.sub(r"\$ orl\b", "", text)


def test_a_graders_checklist_in_html(reports: Path) -> None:
    html = (reports / "report.html").read_text(encoding="utf-8")
    parser = _Items()
    parser.feed(html)
    assert parser.order == ASSIGNMENT_ITEMS
    for number_, parts in parser.items.items():
        for part, text in parts.items():
            assert len(text.split()) >= 5, f"{number_}: empty {part}"
    assert html.count("<math") > 100  # typeset math, as MathML
    visible = _visible_html_text(html)
    for leak in LEAKS:
        assert leak not in visible, leak


def test_a_graders_checklist_in_markdown(reports: Path) -> None:
    markdown = (reports / "report.md").read_text(encoding="utf-8")
    positions = [markdown.index(f"**Question {n}.**") for n in ASSIGNMENT_ITEMS]
    assert positions == sorted(positions)
    for n, start, end in zip(
        ASSIGNMENT_ITEMS, positions, [*positions[1:], len(markdown)], strict=True
    ):
        body = markdown[start:end]
        question_text, _, rest = body.partition("**Answer.**")
        answer_text, _, evidence = rest.partition("**Evidence from this run.**")
        for part, text in (("question", question_text), ("answer", answer_text)):
            assert len(text.split()) > 8, f"{n}: empty {part}"
        assert "(part" in evidence or "![" in evidence, f"{n}: no evidence"
    # GitHub's math: $`...`$ inline and ```math blocks; no bare TeX outside them.
    assert markdown.count("``` math") > 20
    outside = re.sub(r"\$`.*?`\$", "", markdown)
    outside = re.sub(r"``` math\n.*?\n```", "", outside, flags=re.S)
    for leak in ("\\frac", "\\mathbf", "\\sum", "^T", "a a^T"):
        assert leak not in outside, leak


def _pdf_text(path: Path) -> str:
    from pypdf import PdfReader

    return "\n".join(page.extract_text() for page in PdfReader(path).pages)


@pytest.mark.slow
def test_a_graders_checklist_in_pdf(reports: Path) -> None:
    text = _pdf_text(reports / "report.pdf")
    at = 0
    for n in ASSIGNMENT_ITEMS:
        start = text.index(f"Question {n}", at)
        answer_at = text.index("Answer", start)
        evidence_at = text.index("Evidence from this run", answer_at)
        assert len(text[start:answer_at].split()) > 8, f"{n}: empty question"
        assert len(text[answer_at:evidence_at].split()) > 8, f"{n}: empty answer"
        at = evidence_at
    for leak in LEAKS:
        assert leak not in _without_prompts(text), leak
    for symbol in ("Σ", "σ", "∑", "‖"):
        assert symbol in text, symbol


def test_the_pdf_embeds_a_math_font(reports: Path) -> None:
    from pypdf import PdfReader

    fonts: set[str] = set()
    for page in PdfReader(reports / "report.pdf").pages:
        resources = page.get("/Resources") or {}
        for font in (resources.get("/Font") or {}).values():
            fonts.add(str(font.get_object().get("/BaseFont")))
    assert any("NewCMMath" in f for f in fonts), fonts


def test_one_source_per_formula() -> None:
    """The same formula in all three formats: MathML, GitHub math and Typst math."""
    from orlcli.report.prose import convert

    source = r"We have $\sum_{i=1}^m w_i^2$ and $$\frac{a^2 - v}{2v^2}$$"
    gfm, html, typst = (convert([source], to)[0] for to in ("gfm", "html", "typst"))
    assert r"$`\sum_{i=1}^m w_i^2`$" in gfm
    assert "``` math" in gfm
    assert "<math" in html
    assert "<msubsup><mo>∑</mo>" in html
    assert "<mfrac>" in html
    assert "sum_(i = 1)^m" in typst
    assert "frac(a^2 - v, 2 v^2)" in typst


def test_prose_cannot_inject_markup() -> None:
    from orlcli.report.prose import convert

    source = "<script>alert(1)</script> `x` \\begin{document} <b>b</b>"
    html = convert([source], "html")[0]
    assert "<script>" not in html
    assert "<b>" not in html
    assert "#" not in convert(["#set page(width: 1pt)"], "typst")[0].replace("\\#", "")


def test_every_answer_block_converts(reports: Path) -> None:
    from orlcli.report.reader import read_report

    report = read_report(reports)
    proses = report.prose()
    assert all(isinstance(p, Prose) for p in proses)
    assert len(proses) == 2 * len(ASSIGNMENT_ITEMS)


@pytest.mark.slow
def test_formulas_render_in_chromium(reports: Path, chromium: str, tmp_path: Path) -> None:
    """Every <math> element is laid out with a size, and a displayed formula is not blank."""
    from orltest import CHROMIUM_ARGS
    from PIL import Image, ImageStat
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto((reports / "report.html").resolve().as_uri(), wait_until="load")
            sizes = page.eval_on_selector_all(
                "math",
                "all => all.map(m => { const r = m.getBoundingClientRect();"
                " return [r.width, r.height]; })",
            )
            overflow = page.eval_on_selector_all(
                "main table",
                "all => all.filter(t => t.getBoundingClientRect().right > 1280).length",
            )
            formula = page.locator('.answer math[display="block"]').first
            formula.scroll_into_view_if_needed()
            formula.screenshot(path=str(tmp_path / "formula.png"))
        finally:
            browser.close()
    assert len(sizes) > 100
    assert all(width > 0 and height > 0 for width, height in sizes)
    assert overflow == 0  # every table fits 1280 px (cells wrap)
    shot = Image.open(tmp_path / "formula.png").convert("L")
    assert shot.width > 50
    assert ImageStat.Stat(shot).stddev[0] > 20


@pytest.mark.slow
def test_no_page_is_more_than_half_empty_except_before_a_part(
    reports: Path, pdftoppm: str, tmp_path: Path
) -> None:
    """The last ink on each page's text area is below its middle, unless a part starts next."""
    import subprocess

    import numpy as np
    from PIL import Image
    from pypdf import PdfReader

    pdf = reports / "report.pdf"
    subprocess.run(
        [pdftoppm, "-r", "30", "-gray", "-png", str(pdf), str(tmp_path / "p")], check=True
    )
    texts = [page.extract_text() for page in PdfReader(pdf).pages]
    pages = sorted(tmp_path.glob("p-*.png"))
    assert len(pages) == len(texts)
    for number_, page in enumerate(pages[:-1], start=1):
        ink = np.asarray(Image.open(page).convert("L")) < 200
        height = ink.shape[0]
        body = ink[int(height * 22 / 297) : int(height * (297 - 24) / 297)]  # the margins
        rows = np.flatnonzero(body.any(axis=1))
        filled = (rows.max() + 1) / body.shape[0] if rows.size else 0.0
        starts_a_part = re.match(r"^\d+ \S", texts[number_].lstrip()) is not None
        assert filled >= 0.5 or starts_a_part, f"page {number_} is {1 - filled:.0%} empty"
