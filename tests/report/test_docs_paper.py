"""docs/paper.md is the report of the committed ``orl paper`` run, and states how it was made.

docs/paper/run holds the files of the command the page states (without the trial log and
the per-trial and per-cell CSVs, which the report does not read). If the report code or its
templates change, these tests fail until the page is regenerated.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from orlcli.report import write_report
from orlcli.report.page import MARKER, embedded

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "paper.md"
RUN = ROOT / "docs" / "paper" / "run"
REGENERATE = "run: python -m orlcli.report.page docs/paper.md docs/paper/run"
#: Until the first run is committed, the page has its preamble only.
committed = pytest.mark.skipif(
    not (RUN / "summary.json").is_file(),
    reason="docs/paper/run is not committed yet: run the commands docs/paper.md states",
)


@committed
def test_the_page_is_the_report_of_the_committed_run() -> None:
    assert PAGE.read_text().count(MARKER) == 1
    assert PAGE.read_text() == embedded(PAGE, RUN), REGENERATE


@committed
def test_the_page_states_the_command_that_made_the_run() -> None:
    summary = json.loads((RUN / "summary.json").read_text())
    assert summary["command"] == "paper"
    assert summary["seed"] == 2008
    argv = summary["environment"]["argv"]
    typed = [a for a in argv if a not in ("--quiet", "--json")]
    assert f"$ {shlex.join(typed)}\n" in PAGE.read_text()
    assert f"$ {REGENERATE.removeprefix('run: ')}\n" in PAGE.read_text()


@pytest.mark.slow
@committed
def test_the_committed_pdf_report_is_current(tmp_path: Path) -> None:
    from pypdf import PdfReader

    (fresh,) = write_report(RUN, tmp_path, ["pdf"])
    committed, regenerated = PdfReader(RUN / "report.pdf"), PdfReader(fresh)
    again = "run: orl report docs/paper/run --format pdf"
    assert len(committed.pages) == len(regenerated.pages), again
    for old, new in zip(committed.pages, regenerated.pages, strict=True):
        assert old.extract_text() == new.extract_text(), again
        assert len(old.images) == len(new.images), again


@committed
def test_the_page_states_the_committed_cma_row() -> None:
    """The CMA-ES counts the page's findings quote are the committed run's Table 1."""
    import csv

    page = " ".join(PAGE.read_text().split(MARKER, 1)[0].split())
    with open(RUN / "table1.csv", newline="") as handle:
        rows = {r["label"]: r for r in csv.DictReader(handle) if r["optimizer"] == "cma"}
    assert {r["trials"] for r in rows.values()} == {"500"}
    low = [rows[f"cma sigma0={v}"]["successes"] for v in ("0.001", "0.01")]
    assert f"{low[0]} and {low[1]} of 500" in page
    for value in ("1", "10", "15", "20"):
        row = rows[f"cma sigma0={value}"]
        quoted = f"{value}, {row['successes']} against {row['paper_successes']}"
        assert quoted in page, quoted
        assert f"(p = {float(row['paper_p_value']):#.2g})" in page
    row = rows["cma sigma0=50"]
    assert f"ours is lower: {row['successes']} of 500" in page
    assert f"p = {float(row['paper_p_value']):#.2g}" in page


def test_the_page_states_the_findings_and_cites_shark() -> None:
    page = " ".join(PAGE.read_text().split(MARKER, 1)[0].split())
    for fact in (
        "0.46 to 0.29 (paper 0.288)",
        "0.40 to 0.24 (paper 0.322)",
        "p = 0.002",
        "0.23 at sigma0 = 10 and 0.19 at 50",
        "0.099 [0.093, 0.104]",
        "g = -9.8",
        "950 steps",
        "0.010000000000000002",
        "16a7cecf1c012ceaa406e3a5af54d1a6a47d5cda",
        "include/shark/ObjectiveFunctions/Benchmarks/PoleSimulators/DoublePole.h",
        "src/EALib/CMA.cpp",
    ):
        assert fact in page, fact
