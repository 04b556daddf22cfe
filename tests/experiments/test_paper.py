"""The paper engine: its pieces equal their commands, one log for two sweeps, the statements."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest
from orltest import MemoryLog
from scipy import stats

from orlcli.errors import ConfigError
from orlcli.experiments.doublepole import SettingSummary, run_doublepole
from orlcli.experiments.landscape import run_landscape
from orlcli.experiments.paper import (
    CLAIMS,
    QUICK_BANNER,
    PaperConfig,
    PrefixedLog,
    check_statements,
    run_paper,
)
from orlcli.experiments.published import (
    PAPER_ALPHA,
    PAPER_CMA,
    PAPER_NAC_SIGMA,
    PAPER_RANDOM,
    PAPER_SIGMA0,
)
from orlcli.output.writers import csv_text

ROOT = Path(__file__).resolve().parents[2]


CONFIG = PaperConfig(trials=2, quick=True, seed=11)


@pytest.fixture(scope="module")
def logged():
    """A tiny paper run into an in-memory log, and the log."""
    log = MemoryLog()
    return run_paper(CONFIG, log=log), log


def by_file(result) -> dict[str, str]:
    return {t.file: csv_text(t) for t in result.tables()}


# ----------------------------------------------------------------------------- config


def test_defaults_are_the_papers_and_quick_is_tiny() -> None:
    full = PaperConfig()
    assert (full.trials, full.budget, full.grid) == (500, 10_000, 201)
    quick = PaperConfig(quick=True)
    assert (quick.trials, quick.budget, quick.grid) == (3, 300, 21)
    assert PaperConfig(quick=True, trials=7).trials == 7
    table1 = full.table1_config()
    assert table1.optimizers == ("cma", "random", "nac")
    assert len(table1.settings) == 10 + 12 + 40
    fig1d = full.fig1d_config()
    assert (fig1d.alpha, fig1d.nac_sigma, fig1d.start_radius) == ((0.01,), (1.0,), 0.1)


@pytest.mark.parametrize("trials", [0, 100_001, 1.5, True])
def test_a_bad_trial_count_is_refused(trials) -> None:
    with pytest.raises(ConfigError, match="trials"):
        PaperConfig(trials=trials)


def test_the_cma_options_reach_the_table1_sweep() -> None:
    config = PaperConfig(cma_engine="pycma", cma_active=True)
    assert config.table1_config().cma_engine == "pycma"
    assert config.table1_config().cma_active is True
    assert "--cma-active" in config.commands["table1"]
    with pytest.raises(ConfigError):
        PaperConfig(cma_engine="batch", cma_active=True)  # the batched engine has no active update


# ----------------------------------------------------------------------------- the pieces


def test_each_piece_equals_its_own_command(logged) -> None:
    """Table 1, Fig. 1d and Fig. 2 are the CSVs of ``orl doublepole`` and ``orl landscape``."""
    result, _ = logged
    files = by_file(result)
    table1 = {t.file: csv_text(t) for t in run_doublepole(CONFIG.table1_config()).tables()}
    assert files["table1.csv"] == table1["table1.csv"]
    assert files["comparisons.csv"] == table1["comparisons.csv"]
    fig1d = {t.file: csv_text(t) for t in run_doublepole(CONFIG.fig1d_config()).tables()}
    assert files["fig1d.csv"] == fig1d["table1.csv"]
    for table in run_landscape(CONFIG.landscape_config()).tables():
        assert files[table.file] == csv_text(table)
    # trials.csv and curves.csv hold both sweeps, each row naming its sweep
    trials = files["trials.csv"].splitlines()
    assert trials[0].startswith("sweep,optimizer,value,nac_sigma,trial,")
    assert sum(r.startswith("table1,") for r in trials) == 62 * 2
    assert sum(r.startswith("fig1d,") for r in trials) == 2
    body = [r.split(",", 1)[1] for r in trials[1:] if r.startswith("table1,")]
    assert body == table1["trials.csv"].splitlines()[1:]
    curves = files["curves.csv"].splitlines()
    assert {r.split(",", 1)[0] for r in curves[1:]} == {"table1", "fig1d"}


def test_one_log_holds_both_sweeps_without_a_collision(logged) -> None:
    _result, log = logged
    keys = list(log.appended)
    assert all(k.startswith(("table1/", "fig1d/")) for k in keys)
    # Fig. 1d's setting has the label of a grid setting; the prefixes keep them apart
    assert "table1/nac alpha=0.01 nac_sigma=1 #1" in keys
    assert "fig1d/nac alpha=0.01 nac_sigma=1 #1" in keys
    assert (
        log.appended["table1/nac alpha=0.01 nac_sigma=1 #1"]
        != (log.appended["fig1d/nac alpha=0.01 nac_sigma=1 #1"])
    )
    assert sum(k.startswith("fig1d/") for k in keys) == CONFIG.trials


@pytest.mark.slow
def test_a_resumed_run_reruns_nothing_and_gives_the_same_files(logged) -> None:
    result, log = logged
    again = MemoryLog(log.appended)
    resumed = run_paper(CONFIG, log=again)
    assert again.appended == {}
    assert by_file(resumed) == by_file(result)
    assert resumed.results() == result.results()
    # half the log: only the missing trials run, and the files are the same
    kept = dict(list(log.appended.items())[::2])
    partial = MemoryLog(kept)
    finished = run_paper(CONFIG, log=partial)
    assert set(partial.appended) == set(log.appended) - set(kept)
    assert by_file(finished) == by_file(result)


def test_prefixed_log_reads_and_writes_only_its_own_keys() -> None:
    inner = MemoryLog({"a/x": 1, "b/x": 2, "a/y": 3})
    view = PrefixedLog(inner, "a/")
    assert view.finished() == {"x": 1, "y": 3}
    view.append("z", 4)
    assert inner.appended == {"a/z": 4}


def test_results_are_json_and_say_quick(logged) -> None:
    result, _ = logged
    results = result.results()
    json.dumps(results, allow_nan=False)
    assert results["quick"] == QUICK_BANNER
    assert results["trials"] == 2
    assert results["budget"] == 300
    assert len(results["table1"]["settings"]) == 62
    assert results["fig1d"]["start_radius"] == 0.1
    assert [s["number"] for s in results["statements"]] == list(CLAIMS)
    assert results["statements_holding"] == sum(s["holds"] for s in results["statements"])
    assert results["commands"]["table1"][:3] == ["doublepole", "--optimizer", "cma,random,nac"]
    full = dataclasses.replace(result, config=PaperConfig(trials=2, seed=11))
    assert full.results()["quick"] is None


# ----------------------------------------------------------------------------- statements


def summary(optimizer: str, value: float, successes: int, trials: int = 500, nac_sigma=None):
    """A Table 1 row with only what the statements read."""
    return SettingSummary(
        optimizer, "p", value, nac_sigma, f"{optimizer} {value:g}", trials, successes,
        successes / trials, 0.0, 1.0, None, None, None, 900.0 if successes else None, 0.0,
        0, 0, 0,
    )  # fmt: skip


def paper_rows(cma: dict[float, int] | None = None) -> list[SettingSummary]:
    """The paper's own Table 1 (sigma0 = 5 and 25 illegible: set to 150) and eNAC counts."""
    counts = {**{s: 150 for s in PAPER_SIGMA0}, **PAPER_CMA, **(cma or {})}
    rows = [summary("cma", s, counts[s]) for s in PAPER_SIGMA0]
    rows += [summary("random", t, k) for t, k in PAPER_RANDOM.items()]
    solved = {(0.001, 100.0): 1, (0.01, 50.0): 2}
    rows += [
        summary("nac", a, solved.get((a, n), 0), nac_sigma=n)
        for a in PAPER_ALPHA
        for n in PAPER_NAC_SIGMA
    ]
    return rows


def chi2_p(a: int, b: int, n: int = 500) -> float:
    return stats.chi2_contingency([[a, n - a], [b, n - b]], correction=False)[1]


def test_the_papers_own_counts_satisfy_its_statements() -> None:
    statements = check_statements(paper_rows(), summary("nac", 0.01, 145, nac_sigma=1.0))
    assert [s.number for s in statements] == list(CLAIMS)
    assert all(s.holds for s in statements), [s.reading for s in statements if not s.holds]
    first = statements[0].cases
    # random theta_max = 5 (171) against CMA-ES sigma0 = 20 (141): the paper's chi-square test
    assert first[0].test == "chi-square"
    assert first[0].p_value == pytest.approx(chi2_p(171, 141))
    assert first[0].statistic == pytest.approx(
        stats.chi2_contingency([[171, 329], [141, 359]], correction=False)[0]
    )
    assert "171/500" in first[0].reading
    assert "141/500" in first[0].reading
    # theta_max = 25 (113) against the weakest CMA-ES setting (141 at sigma0 = 20)
    second = {c.case: c for c in statements[1].cases}
    at_25 = second["theta_max=25 against every sigma0"]
    assert at_25.p_value == pytest.approx(chi2_p(141, 113))
    assert at_25.p_value < 0.05
    assert "sigma0=20" in at_25.reading
    # eNAC's counts against the paper's: Fisher's test, consistent
    sixth = statements[5].cases
    assert [c.test for c in sixth] == ["Fisher"] * 3
    assert all(c.p_value == 1.0 for c in sixth)


@pytest.mark.slow
def test_a_statement_that_fails_says_where_with_its_numbers() -> None:
    rows = paper_rows(cma={20.0: 250, 0.001: 9})  # sigma0 = 20 no longer the worst
    statements = check_statements(rows, summary("nac", 0.01, 0, nac_sigma=1.0))
    first = statements[0]
    assert not first.holds
    assert first.reading.startswith("does not hold")
    worst = first.cases[-1]
    assert not worst.holds
    assert "9/500 at sigma0=0.001" in worst.reading
    assert all(not c.holds for c in first.cases[:3])  # 171, 182, 191 are below 250
    second = {c.case: c for c in statements[1].cases}
    at_25 = second["theta_max=25 against every sigma0"]
    assert not at_25.holds
    assert "sigma0=0.001" in at_25.reading
    assert "9/500" in at_25.reading
    seventh = statements[6].cases[0]  # near theta* no better than from theta = 0
    assert not seventh.holds
    assert seventh.test == "Fisher"
    assert seventh.p_value == 1.0


@pytest.mark.slow
def test_statement_4_compares_the_spreads_and_tests_equal_rates() -> None:
    rows = paper_rows()
    (case,) = check_statements(rows, summary("nac", 0.01, 145, nac_sigma=1.0))[3].cases
    cma = [r.successes for r in rows if r.optimizer == "cma"]
    chi2, p, _, _ = stats.chi2_contingency([[k, 500 - k] for k in cma], correction=False)
    assert case.statistic == pytest.approx(chi2)
    assert case.p_value == pytest.approx(p)
    assert case.holds
    assert "0.282-0.448" in case.reading
    assert "0.000-0.382" in case.reading


# ----------------------------------------------------------------------------- the docs


def test_the_from_python_snippet_of_the_docs_runs(tmp_path, monkeypatch) -> None:
    page = (ROOT / "docs" / "paper.md").read_text()
    section = page.split("## From Python", 1)[1]
    snippet = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    snippet = snippet.replace(
        "PaperConfig(seed=2008), workers=2", "PaperConfig(quick=True, trials=1)"
    )
    assert "quick=True" in snippet
    monkeypatch.chdir(tmp_path)
    exec(compile(snippet, "paper.md", "exec"), {})
    assert (tmp_path / "runs" / "paper-py" / "table1.csv").is_file()
