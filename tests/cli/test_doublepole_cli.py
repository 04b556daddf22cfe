"""``orl doublepole`` end to end: files, numbers, workers, Dask, resume, bad input, the docs."""

from __future__ import annotations

import csv
import json
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from orltest import load_summary, run_orl

from orlcli.cli.app import app
from orlcli.experiments.published import paper_successes
from orlcli.output.rundir import LOCK_NAME
from orlcli.stats import wilson_interval

SWEEP = [
    "doublepole",
    "--optimizer",
    "cma,random,nac",
    "--sigma0",
    "1",
    "--theta-max",
    "5",
    "--alpha",
    "0.1",
    "--nac-sigma",
    "1",
    "--trials",
    "3",
    "--budget",
    "300",
    "--no-plots",
]
SEED = ["--seed", "5"]
CSVS = ("table1.csv", "comparisons.csv", "trials.csv", "curves.csv")
ISSUE_KEYS = {
    "optimizer",
    "parameter",
    "value",
    "trials",
    "successes",
    "success_rate",
    "ci_low",
    "ci_high",
    "paper_successes",
}


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> tuple[Path, dict]:
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("dp") / "run"
    result = CliRunner().invoke(app, [*SWEEP, *SEED, "--workers", "1", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


def test_sweep_writes_its_files_and_the_numbers_agree(sweep) -> None:
    out, summary = sweep
    assert summary == load_summary(out)
    assert summary["command"] == "doublepole"
    assert summary["seed"] == 5
    expected = {*CSVS, "trials.jsonl", "summary.json"}
    assert set(summary["files"]) == expected
    assert sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME) == sorted(expected)
    settings = summary["results"]["settings"]
    assert [(s["optimizer"], s["parameter"], s["value"]) for s in settings] == [
        ("cma", "sigma0", 1.0),
        ("random", "theta_max", 5.0),
        ("nac", "alpha", 0.1),
    ]
    trials = rows(out / "trials.csv")
    assert len(trials) == 9
    for s in settings:
        assert set(s) >= ISSUE_KEYS
        mine = [t for t in trials if t["optimizer"] == s["optimizer"]]
        assert [int(t["trial"]) for t in mine] == [1, 2, 3]
        solved = sum(t["solved"] == "true" for t in mine)
        assert s["trials"] == 3
        assert s["successes"] == solved
        assert s["success_rate"] == solved / 3
        assert (s["ci_low"], s["ci_high"]) == pytest.approx(wilson_interval(solved, 3))
        assert s["paper_successes"] == paper_successes(s["optimizer"], s["value"], s["nac_sigma"])
        assert s["best_steps_median"] == np.median([int(t["best_steps"]) for t in mine])
        for t in mine:
            episodes, best = int(t["episodes"]), int(t["best_steps"])
            if t["solved"] == "true":
                assert best == 1000
                assert episodes <= 300
                assert t["stop_reason"] == "solved"
            else:
                assert best < 1000
                assert episodes == 300
                assert t["stop_reason"] == "budget"
        if s["optimizer"] == "nac":
            assert s["nac_sigma"] == 1.0
    assert [s["paper_successes"] for s in settings] == [224, 171, 0]
    # table1.csv holds the same numbers
    table = rows(out / "table1.csv")
    assert [int(r["successes"]) for r in table] == [s["successes"] for s in settings]
    assert [float(r["ci_high"]) for r in table] == [s["ci_high"] for s in settings]
    # one comparison per (CMA-ES setting, other setting), the paper's chi-square tests
    comparisons = rows(out / "comparisons.csv")
    assert [(r["other"], float(r["other_value"])) for r in comparisons] == [
        ("random", 5.0),
        ("nac", 0.1),
    ]
    assert len(summary["results"]["comparisons"]) == 2
    totals = summary["results"]["totals"]
    assert totals["trials"] == 9
    assert totals["successes"] == sum(t["solved"] == "true" for t in trials)
    assert totals["episodes"] == sum(int(t["episodes"]) for t in trials)
    # Fig. 1's curves end, at the budget, at the median of each setting's best steps
    curves = rows(out / "curves.csv")
    for s in settings:
        mine = [c for c in curves if c["optimizer"] == s["optimizer"]]
        assert int(mine[0]["episode"]) == 1
        assert int(mine[-1]["episode"]) == 300
        assert float(mine[-1]["median"]) == s["best_steps_median"]
        medians = [float(c["median"]) for c in mine]
        assert medians == sorted(medians)  # best so far never falls
    # the resume log: the header, then one line per trial
    log = (out / "trials.jsonl").read_text().splitlines()
    # the header, the three CMA-ES trials as one batch of the batched engine, six trials
    assert json.loads(log[0])["kind"] == "header"
    assert len(log) == 1 + 1 + 6
    assert sorted(json.loads(x)["key"] for x in log[1:]) == sorted(
        ["cma sigma0=1 #1-3"]
        + [f"{label} #{t}" for label in ("random theta_max=5", "nac alpha=0.1 nac_sigma=1")
           for t in (1, 2, 3)]
    )  # fmt: skip


@pytest.mark.slow
def test_workers_do_not_change_results_in_a_real_process(sweep, tmp_path: Path) -> None:
    out, summary = sweep
    two = tmp_path / "w2"
    # a real process and a real pool; --json piped, and the figure this time
    done = run_orl(*[a for a in SWEEP if a != "--no-plots"], *SEED, "--workers", "2", "--json",
                   "--out", str(two))  # fmt: skip
    assert done.returncode == 0, done.stderr
    printed = json.loads(done.stdout)
    assert printed == load_summary(two)
    assert printed["results"] == summary["results"]
    for name in CSVS:
        assert (out / name).read_bytes() == (two / name).read_bytes(), name
    assert (two / "figure1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "figure1.png" in printed["files"]


# ----------------------------------------------------------------------------- Dask


@pytest.mark.slow
def test_a_sweep_through_dask_equals_a_local_run(
    sweep, dask_scheduler: str, runner, tmp_path
) -> None:
    out, summary = sweep
    remote = tmp_path / "dask"
    result = runner.invoke(
        app, [*SWEEP, *SEED, "--dask", dask_scheduler, "--json", "--out", str(remote)]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (out / name).read_bytes() == (remote / name).read_bytes(), name


def test_an_unreachable_dask_address_exits_2_quickly(
    runner, tmp_path: Path, closed_port: int
) -> None:
    address = f"tcp://127.0.0.1:{closed_port}"
    out = tmp_path / "never"
    started = time.monotonic()
    result = runner.invoke(app, [*SWEEP, *SEED, "--dask", address, "--out", str(out)])
    assert time.monotonic() - started < 15
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "--dask" in line
    assert address in line
    assert not out.exists()


# ----------------------------------------------------------------------------- resume


def test_resume_finishes_an_interrupted_sweep(sweep, runner, tmp_path: Path) -> None:
    out, summary = sweep
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    lines = (out / "trials.jsonl").read_text().splitlines()
    # the header, four finished trials and a torn fifth line; no summary, no CSVs
    (cut / "trials.jsonl").write_text("\n".join(lines[:5]) + "\n" + lines[5][:100])
    for name in (*CSVS, "summary.json"):
        (cut / name).unlink()
    result = runner.invoke(app, [*SWEEP, "--json", "--resume", str(cut)])  # seed from the log
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (out / name).read_bytes() == (cut / name).read_bytes(), name
    log = (cut / "trials.jsonl").read_text().splitlines()
    assert log[:5] == lines[:5]  # finished trials kept, not redone
    assert log[5] == lines[5][:100]  # the torn line stays, unread
    redone = [json.loads(x)["key"] for x in log[6:]]
    assert sorted(redone) == sorted(json.loads(x)["key"] for x in lines[5:])
    assert load_summary(cut)["seed"] == 5


def test_resume_alone_reuses_the_interrupted_runs_options(sweep, runner, tmp_path: Path) -> None:
    out, summary = sweep
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    lines = (out / "trials.jsonl").read_text().splitlines()
    (cut / "trials.jsonl").write_text("\n".join(lines[:3]) + "\n")
    for name in (*CSVS, "summary.json"):
        (cut / name).unlink()
    result = runner.invoke(app, ["doublepole", "--no-plots", "--json", "--resume", str(cut)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (out / name).read_bytes() == (cut / name).read_bytes(), name


def test_resume_refuses_a_different_run(sweep, runner, tmp_path: Path) -> None:
    out, _ = sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    changed = [a if a != "300" else "400" for a in SWEEP]  # --budget 400
    cases = [
        ([*changed, "--resume", str(copy)], "--resume"),
        ([*SWEEP, "--seed", "6", "--resume", str(copy)], "--resume"),
        ([*SWEEP, "--resume", str(tmp_path / "missing")], "--resume"),
        ([*SWEEP, "--resume", str(copy), "--out", str(tmp_path / "o")], "--out"),
    ]
    for argv, option in cases:
        result = runner.invoke(app, argv)
        assert result.exit_code == 2, (argv, result.output)
        assert option in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--sigma0", ""], "--sigma0"),
        (["--sigma0", ","], "--sigma0"),
        (["--sigma0", "0"], "--sigma0"),
        (["--sigma0", "-1"], "--sigma0"),
        (["--sigma0", "1,1"], "--sigma0"),
        (["--sigma0", "1.0000001,1.0000002"], "--sigma0"),  # one label: would share trials
        (["--sigma0", "nan"], "--sigma0"),
        (["--theta-max", "0"], "--theta-max"),
        (["--theta-max", "5,abc"], "--theta-max"),
        (["--optimizer", "foo"], "--optimizer"),
        (["--optimizer", ""], "--optimizer"),
        (["--optimizer", "cma,cma"], "--optimizer"),
        (["--alpha", "abc"], "--alpha"),
        (["--nac-sigma", "0"], "--nac-sigma"),
        (["--trials", "0"], "--trials"),
        (["--trials", "1.5"], "--trials"),
        (["--budget", "0"], "--budget"),
        (["--nac-episodes", "3"], "--nac-episodes"),
        (["--dask", "localhost"], "--dask"),
    ],
)
def test_bad_options_exit_2_and_leave_nothing(runner, tmp_path: Path, argv, option) -> None:
    out = tmp_path / "never"
    # with --seed, so the only line on stderr is the error (a drawn seed is announced)
    result = runner.invoke(app, ["doublepole", *argv, *SEED, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert option in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_help_names_every_option(runner) -> None:
    result = runner.invoke(app, ["doublepole", "--help"])
    assert result.exit_code == 0
    for option in (
        "--optimizer",
        "--sigma0",
        "--theta-max",
        "--alpha",
        "--nac-sigma",
        "--nac-episodes",
        "--start-radius",
        "--trials",
        "--budget",
        "--max-redraws",
        "--cma-stop",
        "--workers",
        "--dask",
        "--resume",
        "--seed",
        "--out",
        "--json",
        "--plots",
    ):
        assert option in result.stdout, option


def test_the_table_never_cuts_a_setting_label(runner, tmp_path: Path) -> None:
    """In a narrow terminal the labels wrap or fold, but every character stays (no "…")."""
    argv = ["doublepole", "--optimizer", "random,nac", "--theta-max", "0.001,0.01"]
    argv += ["--alpha", "0.0001", "--nac-sigma", "100", "--trials", "1", "--budget", "9"]
    out = ["--no-plots", "--quiet", "--out", str(tmp_path / "r")]
    result = runner.invoke(app, [*argv, *out], env={"COLUMNS": "60"})  # a narrow terminal
    assert result.exit_code == 0, result.output
    cells = [line.split("│")[1].strip() for line in result.stdout.splitlines() if "│" in line]
    first_column = "".join(cells).replace(" ", "")
    assert "…" not in first_column
    expected = "randomtheta_max=0.001randomtheta_max=0.01nacalpha=0.0001nac_sigma=100"
    assert first_column == expected


# ----------------------------------------------------------------------------- docs


@pytest.mark.slow
def test_the_from_python_snippet_of_the_docs_runs_and_matches_the_cli(
    runner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    page = (Path(__file__).resolve().parents[2] / "docs" / "doublepole.md").read_text()
    section = page.split("## From Python", 1)[1]
    snippet = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(snippet, "docs/doublepole.md", "exec"), {})
    assert capsys.readouterr().out == "3\n"  # seed 1: all three solve without active update
    argv = ["doublepole", "--optimizer", "cma", "--sigma0", "1", "--trials", "3", "--seed", "1"]
    cli = tmp_path / "cli"
    result = runner.invoke(app, [*argv, "--workers", "1", "--no-plots", "--out", str(cli)])
    assert result.exit_code == 0, result.output
    library = tmp_path / "runs" / "doublepole-py"
    names = ("table1.csv", "trials.csv", "curves.csv")
    assert sorted(p.name for p in library.iterdir()) == sorted(names)  # no comparisons: CMA alone
    for name in names:
        assert (library / name).read_bytes() == (cli / name).read_bytes(), name


#: summary.json's ``environment.kernel`` of a double-pole sweep, spelled out: a change of
#: the simulator's definition must change this test too.
SWEEP_KERNEL = {
    "doublepole": {
        "simulator": "Shark DoublePole, RK4 tau=0.01 s x2 per step, float64; "
        "sin/cos: glibc 2.36 __sincos_fma transcribed (libm for |x| >= 105414336)",
        "paths": ["vectorised, 4 lanes", "scalar"],
    }
}


def test_the_summary_names_the_double_pole_kernel(sweep) -> None:
    out, summary = sweep
    assert summary["environment"]["kernel"] == SWEEP_KERNEL
    assert "kernel" not in summary["results"]  # results stay the numbers alone
    assert load_summary(out)["environment"]["kernel"] == SWEEP_KERNEL


@pytest.mark.parametrize(
    ("argv", "paths"),
    [
        (["doublepole", "--replay", "theta*", "--no-plots"], ["scalar"]),
        (["landscape", "--grid", "5", "--max-steps", "50", "--no-plots"], ["vectorised, 4 lanes"]),
    ],
    ids=["replay", "landscape"],
)
def test_every_double_pole_command_names_its_kernel(
    runner, tmp_path: Path, argv: list[str], paths: list[str]
) -> None:
    result = runner.invoke(app, [*argv, "--out", str(tmp_path / "run"), "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    kernel = json.loads(result.stdout)["environment"]["kernel"]
    assert kernel == {"doublepole": {**SWEEP_KERNEL["doublepole"], "paths": paths}}


def test_commands_without_the_double_pole_name_no_kernel(runner, tmp_path: Path) -> None:
    argv = ["gauss", "--dim", "2", "--samples", "200", "--seed", "1", "--no-plots"]
    result = runner.invoke(app, [*argv, "--out", str(tmp_path / "g"), "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    assert "kernel" not in json.loads(result.stdout)["environment"]
