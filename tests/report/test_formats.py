"""The three reports of a quick assignment run, checked as a person would see them.

HTML in a real headless Chromium (every image loaded, no console error, the
headings, a screenshot that is not blank); the PDF through pypdf's text and
poppler's rendering; the Markdown's links.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
from orltest import CHROMIUM_ARGS

from orlcli.experiments.assignment import PARTS
from orlcli.report.answers import ITEMS
from orlcli.report.model import number

pytestmark = pytest.mark.slow

#: Each part's sections: its items of the assignment, then what follows them.
SUBSECTIONS = {
    command: [item.heading for item in ITEMS if item.command == command]
    for command in ("gauss", "neuroevo", "riverswim", "shape")
}
SUBSECTIONS["gauss"].append("How the claims are checked")
SUBSECTIONS["neuroevo"].append("Every trial")


def summary_of(run: Path, part: str = "") -> dict:
    return json.loads((run / part / "summary.json").read_text())


def key_numbers(run: Path) -> list[str]:
    """Numbers of each part's summary.json, as the report writes them."""
    gauss = summary_of(run, "part1_1-gauss")["results"]
    neuro = summary_of(run, "part1_2-neuroevo")["results"]
    river = summary_of(run, "part2-riverswim")["results"]
    shape = summary_of(run, "part3-shape")["results"]
    return [
        f"{sum(c['passed'] for c in gauss['claims'])} of {len(gauss['claims'])} claims",
        number(gauss["claims"][4]["observed"], 6),
        number(neuro["comparison"]["evaluations"]["p_value"], 3),
        number(neuro["by_architecture"]["nobias"]["test_mean_steps"]["estimate"]),
        number(river["variants"]["standard"]["final"]["q_error"]),
        number(river["comparison"]["rows"][0]["welch_p"], 3),
        number(river["q_star"][0][1], 6),
        number(shape["shaped_reward"][0][1], 6),
        number(shape["value_identity_max_error"], 3),
        number(shape["learning"]["settings"][2]["final_v_error_mean"], 4),
    ]


def headings(run: Path) -> list[str]:
    out = ["Overview"]
    for part in PARTS:
        out.append(part.title)
        out += SUBSECTIONS[part.command]
    return out


def test_every_part_opens_with_its_exact_command(assignment_run: Path) -> None:
    from orlcli.report.reader import read_report

    report = read_report(assignment_run)
    arguments = summary_of(assignment_run)["config"]["part_arguments"]
    assert [s.title for s in report.sections] == ["Overview", *(p.title for p in PARTS)]
    for part, section in zip(PARTS, report.sections[1:], strict=True):
        assert section.command == "orl " + " ".join(arguments[part.name])
        assert section.notice
        assert section.notice.startswith("orl assignment --quick")


def test_html_in_chromium(assignment_run: Path, chromium: str, tmp_path: Path) -> None:
    from PIL import Image, ImageStat
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.on("requestfailed", lambda request: errors.append(f"failed: {request.url}"))
            page.goto((assignment_run / "report.html").resolve().as_uri(), wait_until="load")
            images = page.eval_on_selector_all(
                "img", "all => all.map(i => [i.getAttribute('alt'), i.complete, i.naturalWidth])"
            )
            shown = page.eval_on_selector_all("h2, h3", "all => all.map(h => h.textContent)")
            remote = page.eval_on_selector_all(
                "[src], link[href]", "all => all.map(e => e.src || e.href)"
            )
            page.screenshot(path=str(tmp_path / "page.png"), full_page=True)
        finally:
            browser.close()
    pngs = [
        f for p in PARTS for f in summary_of(assignment_run, p.name)["files"] if f.endswith(".png")
    ]
    assert len(images) == len(pngs) + len(animations(assignment_run))  # the GIF plays in an <img>
    assert all(complete and width > 0 for _, complete, width in images), images
    assert all(src.startswith("data:") for src in remote), "the page must need no other file"
    assert errors == []
    for heading in headings(assignment_run):
        assert heading in shown, heading
    shot = Image.open(tmp_path / "page.png").convert("L")
    assert shot.height > 5000  # the whole page, not one screen
    assert ImageStat.Stat(shot).stddev[0] > 20  # text and figures, not a blank page


def test_pdf_text_figures_and_rendering(assignment_run: Path, pdftoppm: str, tmp_path) -> None:
    from PIL import Image, ImageStat
    from pypdf import PdfReader

    reader = PdfReader(assignment_run / "report.pdf")
    text = "\n".join(page.extract_text() for page in reader.pages)
    flat = " ".join(text.split())
    for heading in headings(assignment_run):
        assert heading in text, heading
    for value in key_numbers(assignment_run):
        assert value in flat, value
    summary = summary_of(assignment_run)
    assert f"orl assignment --quick --seed 7 --report --out {assignment_run}" in flat
    for fact in ("Seed 7", f"orl version {summary['version']}", summary["timing"]["started"]):
        assert fact in flat, fact
    assert "class MLPPolicy(nn.Module):" in text  # the network, read from the package
    assert "page 1 of" in flat
    assert f"page {len(reader.pages)} of {len(reader.pages)}" in flat
    images = sum(len(page.images) for page in reader.pages)
    pngs = [
        f for p in PARTS for f in summary_of(assignment_run, p.name)["files"] if f.endswith(".png")
    ]
    assert images == len(pngs) + len(animations(assignment_run))  # a filmstrip per animation
    box = reader.pages[0].mediabox
    assert (round(float(box.width)), round(float(box.height))) == (595, 842)  # A4 in points
    subprocess.run(
        [
            pdftoppm,
            "-png",
            "-r",
            "50",
            "-f",
            "1",
            "-l",
            "1",
            "-singlefile",
            str(assignment_run / "report.pdf"),
            str(tmp_path / "page1"),
        ],
        check=True,
        timeout=120,
    )
    page1 = Image.open(tmp_path / "page1.png").convert("L")
    assert ImageStat.Stat(page1).stddev[0] > 10  # the title page has text on it


def animations(run: Path) -> list[Path]:
    """The best-policy animations the report made (one per neuroevo or doublepole part)."""
    return sorted(run.glob("**/best_policy.gif"))


def test_markdown_links_resolve(assignment_run: Path) -> None:
    markdown = (assignment_run / "report.md").read_text()
    targets = re.findall(r"\]\(([^)\s]+)\)", markdown)
    anchors = set(re.findall(r'<a id="([^"]+)"></a>', markdown))
    files = [t for t in targets if not t.startswith("#") and not t.endswith(".csv")]
    tables = [t for t in targets if t.endswith(".csv")]  # a table links the CSV it shows
    assert {"part1_2-neuroevo/trials.csv", "part3-shape/values.csv"} <= set(tables)
    pngs = [
        f for p in PARTS for f in summary_of(assignment_run, p.name)["files"] if f.endswith(".png")
    ]
    assert len(files) == len(pngs) + len(animations(assignment_run))  # a link per animation
    for target in targets:
        if target.startswith("#"):
            assert target[1:] in anchors, target
        else:
            assert (assignment_run / target).is_file(), target
    for heading in headings(assignment_run):
        assert heading.replace("*", r"\*") in markdown, heading


def test_the_three_formats_say_the_same(assignment_run: Path) -> None:
    from pypdf import PdfReader

    html = (assignment_run / "report.html").read_text()
    markdown = (assignment_run / "report.md").read_text()
    pdf = " ".join(
        " ".join(
            page.extract_text() for page in PdfReader(assignment_run / "report.pdf").pages
        ).split()
    )
    for value in key_numbers(assignment_run):
        assert value in html, value
        assert value in markdown, value
        assert value in pdf, value
