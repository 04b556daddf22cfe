"""``orl report`` and ``--report`` through the real command line."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orlcli.cli.app import app


def test_report_option_writes_the_three_files_after_the_summary(gauss_run: Path) -> None:
    for name in ("report.html", "report.md", "report.pdf"):
        assert (gauss_run / name).stat().st_size > 0, name
    summary = json.loads((gauss_run / "summary.json").read_text())
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", summary["timing"]["started"])
    assert summary["environment"]["argv"][:2] == ["orl", "gauss"]
    assert "--report" in summary["environment"]["argv"]
    assert not any(name.startswith("report.") for name in summary["files"])


@pytest.mark.slow
def test_report_option_changes_no_result(gauss_run: Path, tmp_path: Path) -> None:
    plain = tmp_path / "plain"
    arguments = ["gauss", "--dim", "3", "--samples", "2e3", "--seed", "5", "--quiet"]
    result = CliRunner().invoke(app, [*arguments, "--out", str(plain)])
    assert result.exit_code == 0, result.output
    mine = json.loads((gauss_run / "summary.json").read_text())
    theirs = json.loads((plain / "summary.json").read_text())
    assert mine["results"] == theirs["results"]
    assert mine["files"] == theirs["files"]
    for name in theirs["files"]:
        if name.endswith(".csv"):
            assert (gauss_run / name).read_bytes() == (plain / name).read_bytes()


def test_orl_report_formats_and_out(gauss_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "elsewhere" / "report"
    result = CliRunner().invoke(
        app, ["report", str(gauss_run), "--format", "md", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.split() == [str(out / "report.md")]
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (out / "report.md").read_text())
    assert links
    assert all((out / link).is_file() for link in links)
    assert (gauss_run / "report.md").read_text() != (out / "report.md").read_text()


def test_regenerating_in_place_gives_the_same_files(gauss_run: Path, copy_of) -> None:
    run = copy_of(gauss_run)
    before = {
        name: (run / name).read_bytes() for name in ("report.html", "report.md", "report.pdf")
    }
    result = CliRunner().invoke(app, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert {name: (run / name).read_bytes() for name in before} == before


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["report", "{missing}"], "DIR: expected a run directory holding summary.json"),
        (["report", "{run}", "--format", "html,docx"], "--format: accepts a comma-separated list"),
        (["report", "{run}", "--format", ""], "--format"),
    ],
)
def test_bad_input_exits_2_with_one_line(gauss_run, tmp_path, arguments, message) -> None:
    filled = [a.format(missing=tmp_path / "none", run=gauss_run) for a in arguments]
    result = CliRunner().invoke(app, filled)
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1


@pytest.mark.slow
def test_help_does_not_load_the_report_libraries() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from orlcli.cli.app import app\n"
        "loaded = ('jinja2', 'typst', 'pypandoc', 'PIL', 'orlcli.report')\n"
        "print(','.join(m for m in loaded if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_from_python(gauss_run: Path, copy_of) -> None:
    """The docs page's "From Python" lines."""
    from orlcli.report import write_report
    from orlcli.report.reader import read_report

    run = copy_of(gauss_run)
    assert [s.title for s in read_report(str(run)).sections] == ["orl gauss: Facts about Gaussians"]
    assert write_report(str(run), formats=["md"]) == [run / "report.md"]


def test_a_run_without_figures_says_so(tmp_path: Path) -> None:
    out = tmp_path / "plain"
    arguments = ["gauss", "--dim", "3", "--samples", "2e3", "--seed", "5", "--no-plots"]
    result = CliRunner().invoke(app, [*arguments, "--report", "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    markdown = (out / "report.md").read_text()
    assert "The run wrote none of its figures" in markdown
    assert "![" not in markdown
