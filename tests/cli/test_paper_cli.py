"""``orl paper`` end to end: files, the report, resume from a partial log, Dask, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from orltest import load_summary

from orlcli.cli.app import app
from orlcli.experiments.paper import QUICK_BANNER
from orlcli.output.rundir import LOCK_NAME

QUICK = ["paper", "--quick", "--trials", "2"]
SEED = ["--seed", "4"]
CSVS = (
    "table1.csv",
    "fig1d.csv",
    "comparisons.csv",
    "statements.csv",
    "trials.csv",
    "curves.csv",
    "landscape_2_6.csv",
    "landscape_2_5.csv",
)
FIGURES = ("figure1.png", "figure1d.png", "figure2.png")
REPORTS = ("report.html", "report.md", "report.pdf")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, dict]:
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("paper") / "run"
    argv = [*QUICK, *SEED, "--workers", "1", "--json", "--out", str(out)]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


def test_one_run_writes_every_table_figure_and_the_report(quick_run) -> None:
    out, summary = quick_run
    assert summary == load_summary(out)
    assert summary["command"] == "paper"
    assert summary["seed"] == 4
    assert set(summary["files"]) == {*CSVS, *FIGURES, "trials.jsonl", "summary.json"}
    on_disk = {p.name for p in out.iterdir() if p.name != LOCK_NAME}
    assert on_disk == {*CSVS, *FIGURES, *REPORTS, "trials.jsonl", "summary.json"}
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    results = summary["results"]
    assert results["quick"] == QUICK_BANNER
    assert summary["config"]["quick"] is True
    assert summary["config"]["trials"] == 2
    assert summary["config"]["budget"] == 300
    # one trial log for both sweeps, keys filed under each sweep
    log = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert log[0]["kind"] == "header"
    assert log[0]["command"] == "paper"
    keys = [entry["key"] for entry in log[1:]]
    assert len(keys) == len(set(keys))
    assert {k.split("/", 1)[0] for k in keys} == {"table1", "fig1d"}
    statements = (out / "statements.csv").read_text().splitlines()
    assert statements[0] == "statement,case,test,statistic,p_value,holds,reading"
    cases = sum(len(s["cases"]) for s in results["statements"])
    assert len(statements) == 1 + cases


def test_the_report_has_table1_the_statements_and_the_figures(quick_run) -> None:
    out, summary = quick_run
    report = (out / "report.md").read_text()
    assert QUICK_BANNER in report
    for heading in (
        "Table 1: CMA-ES",
        "Table 1: random weight guessing",
        "Table 1: episodic NAC",
        "Figure 1d: eNAC near theta\\*",
        "The paper's statements, checked",
        "Figure 2: the fitness landscape around theta\\*",
    ):
        assert f"### {heading}" in report, heading
    for statement in summary["results"]["statements"]:
        assert f"#### Statement {statement['number']}" in report
        for case in statement["cases"]:
            verdict = "holds" if case["holds"] else "does not hold"
            assert case["reading"].startswith(verdict)
    for name in FIGURES:
        assert f"]({name})" in report
    # every Table 1 setting with the paper's count beside it
    first = summary["results"]["table1"]["settings"][0]
    assert f"| {first['successes']}/{first['trials']} |" in report
    assert "| 151/500 |" in report


@pytest.mark.slow  # a second whole run; resume in the quick loop: tests/experiments/test_paper.py
def test_resume_after_a_partial_log_gives_identical_files(quick_run, runner, tmp_path) -> None:
    out, summary = quick_run
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    lines = (out / "trials.jsonl").read_text().splitlines()
    # the header, a few finished tasks and a torn line; nothing else of the run
    (cut / "trials.jsonl").write_text("\n".join(lines[:8]) + "\n" + lines[8][:80])
    for path in cut.iterdir():
        if path.name != "trials.jsonl":
            path.unlink()
    result = runner.invoke(app, ["paper", "--workers", "1", "--json", "--resume", str(cut)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (cut / name).read_bytes() == (out / name).read_bytes(), name
    log = (cut / "trials.jsonl").read_text().splitlines()
    assert log[:8] == lines[:8]  # finished tasks kept, not rerun
    redone = sorted(json.loads(x)["key"] for x in log[9:])
    assert redone == sorted(json.loads(x)["key"] for x in lines[8:])


def test_resume_refuses_a_different_run(quick_run, runner, tmp_path) -> None:
    out, _ = quick_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    for argv in (
        ["paper", "--quick", "--trials", "3", "--resume", str(copy)],
        ["paper", "--seed", "5", "--resume", str(copy)],
    ):
        result = runner.invoke(app, argv)
        assert result.exit_code == 2, (argv, result.output)
        assert "--resume" in result.stderr
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before


@pytest.mark.slow
def test_a_run_through_dask_equals_a_local_run(
    quick_run, dask_scheduler: str, runner, tmp_path
) -> None:
    out, summary = quick_run
    remote = tmp_path / "dask"
    argv = [*QUICK, *SEED, "--dask", dask_scheduler, "--json", "--no-plots", "--out", str(remote)]
    result = runner.invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (remote / name).read_bytes() == (out / name).read_bytes(), name


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--trials", "0"], "--trials"),
        (["--trials", "1.5"], "--trials"),
        (["--workers", "0"], "--workers"),
        (["--dask", "localhost"], "--dask"),
    ],
)
def test_bad_options_exit_2_and_leave_nothing(runner, tmp_path, argv, option) -> None:
    out = tmp_path / "never"
    result = runner.invoke(app, ["paper", "--quick", *argv, *SEED, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert option in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_help_names_every_option(runner) -> None:
    result = runner.invoke(app, ["paper", "--help"])
    assert result.exit_code == 0
    for option in ("--trials", "--quick", "--workers", "--dask", "--resume", "--seed", "--out"):
        assert option in result.stdout, option
