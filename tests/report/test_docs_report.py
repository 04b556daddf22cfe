"""The report committed in docs/ is what ``orl report`` makes of the committed run today.

docs/assignment/run holds the files of ``orl assignment --seed 2025 --report``
(without the trial logs and the per-evaluation CSVs, which the report does not
read). If the report code, its templates or the network's source change, these
tests fail until the committed report is regenerated.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from orlcli.report import write_report
from orlcli.report.reader import read_report
from orlcli.report.templating import render_markdown

ROOT = Path(__file__).resolve().parents[2]
RUN = ROOT / "docs" / "assignment" / "run"
REGENERATE = "run: orl report docs/assignment/run --format md,pdf"


def test_committed_markdown_report_is_current() -> None:
    assert render_markdown(read_report(RUN)) == (RUN / "report.md").read_text(), REGENERATE


@pytest.mark.slow
def test_committed_pdf_report_is_current(tmp_path: Path) -> None:
    from pypdf import PdfReader

    (fresh,) = write_report(RUN, tmp_path, ["pdf"])
    committed, regenerated = PdfReader(RUN / "report.pdf"), PdfReader(fresh)
    assert len(committed.pages) == len(regenerated.pages), REGENERATE
    for old, new in zip(committed.pages, regenerated.pages, strict=True):
        assert old.extract_text() == new.extract_text(), REGENERATE
        assert len(old.images) == len(new.images), REGENERATE


def test_the_docs_page_links_the_committed_report() -> None:
    page = (ROOT / "docs" / "assignment.md").read_text()
    assert "assignment/run/report.md" in page
    assert "assignment/run/report.pdf" in page
    assert "orl assignment --seed 2025 --report" in page
