"""``orl riverswim`` through Typer's runner and as a real subprocess."""

from __future__ import annotations

import csv
import json
import shutil
import time
from pathlib import Path

import pytest
from orltest import load_summary, run_orl
from typer.testing import CliRunner

from orlcli.cli.app import app

TINY = ["--horizon", "2000", "--runs", "2", "--record", "log:20,every:500", "--seed", "3"]
BOTH = ["--variant", "standard", "--variant", "uniform-reward"]


def test_json_summary_files_and_csv(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["riverswim", *TINY, *BOTH, "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["command"] == "riverswim"
    assert summary["seed"] == 3
    config = summary["config"]
    assert config["horizon"] == 2000
    assert config["variants"] == ["standard", "uniform-reward"]
    assert (config["states"], config["gamma"], config["epsilon"], config["alpha"]) == (
        4,
        0.98,
        0.15,
        0.1,
    )
    res = summary["results"]
    assert res["optimal_policy"] == ["right"] * 4
    assert len(res["q_star"]) == 4
    assert res["recording"]["spec"] == "log:20,every:500"
    for name in ("standard", "uniform-reward"):
        assert set(res["variants"][name]["final"]) == {"q_error", "policy_diff", "return_loss"}
    assert res["comparison"]["statement"]
    assert set(summary["files"]) == {
        "metrics.csv",
        "q_error.png",
        "policy_diff.png",
        "return_loss.png",
        "trials.jsonl",
        "summary.json",
    }
    for name in summary["files"]:
        assert (out / name).is_file()
    assert load_summary(out) == summary
    with open(out / "metrics.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["variant", "run", "t", "q_error", "policy_diff", "return_loss"]
    n_times = len(res["recording"]["times"])
    assert len(rows) == 1 + 2 * 2 * n_times
    assert rows[1][:3] == ["standard", "0", "1"]
    assert rows[-1][:3] == ["uniform-reward", "1", "2000"]
    last = [r for r in rows[1:] if r[0] == "standard" and r[2] == "2000"]
    mean = sum(float(r[3]) for r in last) / len(last)
    assert mean == pytest.approx(res["variants"]["standard"]["final"]["q_error"])


def test_table_output_names_the_comparison(runner, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["riverswim", *TINY, *BOTH, "--no-plots", "--quiet", "--out", str(tmp_path / "t")]
    )
    assert result.exit_code == 0, result.output
    for needle in (
        "Q*(s, right)",
        "Part (iii)",
        "Welch",
        "M-W p",
        "Mann-Whitney",
        "runs per variant",
    ):
        assert needle in result.stdout
    assert not list((tmp_path / "t").glob("*.png"))


def test_default_variant_alone_has_no_comparison(runner, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["riverswim", *TINY, "--no-plots", "--json", "--out", str(tmp_path / "one")]
    )
    assert result.exit_code == 0, result.output
    res = json.loads(result.stdout)["results"]
    assert list(res["variants"]) == ["standard"]
    assert res["comparison"] is None


@pytest.mark.slow
def test_same_seed_same_bytes_any_workers(runner, tmp_path: Path) -> None:
    outs = []
    for i, workers in enumerate(("1", "2", "1")):
        out = tmp_path / f"r{i}"
        args = ["riverswim", *TINY, *BOTH, "--no-plots", "--workers", workers, "--out", str(out)]
        if i == 2:
            args[args.index("3")] = "4"  # another seed
        assert runner.invoke(app, args).exit_code == 0
        outs.append(out)
    csv0, csv1, csv2 = ((o / "metrics.csv").read_bytes() for o in outs)
    assert csv0 == csv1
    assert csv0 != csv2
    assert load_summary(outs[0])["results"] == load_summary(outs[1])["results"]


@pytest.mark.slow
def test_real_subprocess_json_is_pipeable(tmp_path: Path) -> None:
    done = run_orl("riverswim", *TINY, "--json", "--no-plots", "--out", str(tmp_path / "p"))
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["results"]["states"] == 4


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--states", "1"], "--states"),
        (["--states", "2.5"], "'--states'"),
        (["--gamma", "1"], "--gamma"),
        (["--gamma", "0"], "--gamma"),
        (["--epsilon", "1.5"], "--epsilon"),
        (["--epsilon", "-0.1"], "--epsilon"),
        (["--alpha", "-1"], "--alpha"),
        (["--horizon", "0"], "--horizon"),
        (["--horizon", "1.5e0"], "'--horizon'"),
        (["--variant", "muddy"], "--variant accepts standard, uniform-reward (got 'muddy')"),
        (["--runs", "0"], "--runs"),
        (["--record", "log:1"], "--record"),
        (["--record", "every:"], "--record"),
        (["--workers", "0"], "--workers"),
        # upper bounds, NaN, infinities and huge numbers
        (["--states", "1001"], "--states"),
        (["--states", "2e4"], "--states"),
        (["--states", "1e9"], "--states"),
        (["--states", "-5"], "--states"),
        (["--states", "inf"], "'--states'"),
        (["--horizon", "1e30"], "--horizon"),
        (["--horizon", "1000000001"], "--horizon"),
        (["--horizon", "nan"], "'--horizon'"),
        (["--horizon", "9" * 5000], "'--horizon'"),
        (["--runs", "1e12"], "--runs"),
        (["--runs", "10001"], "--runs"),
        (["--runs", "2001", "--states", "1000"], "--runs"),  # runs x states: visit counts
        (["--gamma", "nan"], "--gamma"),
        (["--gamma", "inf"], "--gamma"),
        (["--gamma", "-inf"], "--gamma"),
        (["--gamma", "1e-400"], "--gamma"),  # rounds to 0
        (["--gamma", "0.9999999"], "--gamma"),  # I - gamma P numerically singular
        (["--epsilon", "nan"], "--epsilon"),
        (["--epsilon", "inf"], "--epsilon"),
        (["--alpha", "nan"], "--alpha"),
        (["--alpha", "inf"], "--alpha"),
        (["--alpha", "1e308"], "--alpha"),
        (["--alpha", "1e10"], "--alpha"),
        (["--record", "log:1e30"], "--record"),
        (["--record", "log:1e400"], "--record"),
        (["--record", "log:nan"], "--record"),
        (["--record", "every:inf"], "--record"),
        (["--record", "every:1e30"], "--record"),
        (["--record", "every:" + "9" * 5000], "--record"),
        (["--record", "every:1"], "--record"),  # 1e6 + 201 times at the default T = 1e6
        (["--record", "log:100000", "--runs", "101"], "--record"),  # 1e7 over all runs
        (["--workers", "1e12"], "--workers"),
        (["--workers", "257"], "--workers"),
        (["--dask", "localhost"], "--dask"),
        (["--resume", ""], "--resume"),
        (["--seed", "1e30"], "'--seed'"),
        (["--seed", "nan"], "'--seed'"),
        (["--seed", "-1"], "'--seed'"),
    ],
)
def test_bad_input_exit_2_one_line_no_run_dir(
    runner, tmp_path: Path, args: list[str], needle: str
) -> None:
    out = tmp_path / "never"
    # with a seed, so the only line on stderr is the error (a drawn seed is announced)
    seed = [] if "--seed" in args else ["--seed", "0"]
    result = runner.invoke(app, ["riverswim", *args, *seed, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("orl riverswim: error:")
    assert needle in lines[0]
    assert "Traceback" not in result.stderr
    assert not out.exists()


@pytest.mark.slow
def test_bad_input_in_a_real_subprocess(tmp_path: Path) -> None:
    done = run_orl("riverswim", "--gamma", "1.2", "--seed", "0", "--out", str(tmp_path / "x"))
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "orl riverswim: error: --gamma accepts a discount above 0 and at most 0.999999 (got 1.2)"
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--horizon", "1e30"], "--horizon accepts an integer from 1 to 1e9 (e.g. 1e6)"),
        (["--states", "1e9"], "--states accepts an integer from 2 to 1000"),
        (["--runs", "1e12"], "--runs accepts an integer from 1 to 10000"),
    ],
)
def test_huge_counts_exit_2_at_once_in_a_real_subprocess(
    tmp_path: Path, args: list[str], message: str
) -> None:
    """These used to overflow (exit 1), fail allocating after creating the run directory,
    or hang spawning 1e12 seed sequences."""
    out = tmp_path / "never"
    done = run_orl("riverswim", *args, "--seed", "0", "--out", str(out), timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().startswith(f"orl riverswim: error: {message} (got ")
    assert not out.exists()


def test_the_bounds_themselves_are_accepted(runner, tmp_path: Path) -> None:
    """Largest gamma, alpha and every:K, the smallest horizon: a run, not an error."""
    out = tmp_path / "edge"
    args = ["--gamma", "0.999999", "--alpha", "1e9", "--horizon", "1", "--runs", "1"]
    args += ["--record", "log:2,every:1e9", "--workers", "1", "--seed", "0"]
    result = runner.invoke(app, ["riverswim", *args, "--no-plots", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    res = json.loads(result.stdout)["results"]
    assert res["recording"]["times"] == [1]
    assert res["solver"]["max_bellman_residual"] < 1e-6


# ----------------------------------------------------------------------------- resume and Dask


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> tuple[Path, dict]:
    """A finished two-variant run (2 runs each), serially, without figures."""
    out = tmp_path_factory.mktemp("riverswim") / "local"
    args = ["riverswim", *TINY, *BOTH, "--no-plots", "--workers", "1", "--json"]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


def test_the_trial_log_holds_one_line_per_run(local_run) -> None:
    out, summary = local_run
    lines = [json.loads(x) for x in (out / "trials.jsonl").read_text().splitlines()]
    assert lines[0]["kind"] == "header"
    assert lines[0]["seed"] == 3
    keys = sorted(x["key"] for x in lines[1:])
    assert keys == ["standard-0", "standard-1", "uniform-reward-0", "uniform-reward-1"]
    assert summary["files"][0] == "trials.jsonl"


def test_resume_after_a_partial_log_gives_the_same_bytes(local_run, runner, tmp_path) -> None:
    out, summary = local_run
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    lines = (out / "trials.jsonl").read_text().splitlines()
    # the header, two finished runs and a torn third line; no CSV, no summary
    (cut / "trials.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:80])
    for name in ("metrics.csv", "summary.json"):
        (cut / name).unlink()
    result = runner.invoke(app, ["riverswim", "--json", "--resume", str(cut)])  # options: the log's
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    assert (cut / "metrics.csv").read_bytes() == (out / "metrics.csv").read_bytes()
    log = (cut / "trials.jsonl").read_text().splitlines()
    assert log[:3] == lines[:3]  # finished runs kept, not redone
    redone = sorted(json.loads(x)["key"] for x in log[4:])
    assert redone == sorted(json.loads(x)["key"] for x in lines[3:])
    assert load_summary(cut)["seed"] == 3


def test_resume_refuses_a_different_run(local_run, runner, tmp_path: Path) -> None:
    out, _ = local_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    cases = [
        (["--horizon", "3000", "--resume", str(copy)], "--resume"),
        (["--seed", "4", "--resume", str(copy)], "--resume"),
        (["--resume", str(tmp_path / "missing")], "--resume"),
        (["--resume", str(copy), "--out", str(tmp_path / "o")], "--out"),
    ]
    for argv, option in cases:
        result = runner.invoke(app, ["riverswim", *argv])
        assert result.exit_code == 2, (argv, result.output)
        assert option in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_runs_through_dask_equal_a_local_run(local_run, dask_scheduler, runner, tmp_path) -> None:
    out, summary = local_run
    remote = tmp_path / "dask"
    args = ["riverswim", *TINY, *BOTH, "--no-plots", "--json", "--dask", dask_scheduler]
    result = runner.invoke(app, [*args, "--out", str(remote)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    assert (remote / "metrics.csv").read_bytes() == (out / "metrics.csv").read_bytes()


def test_an_unreachable_dask_address_exits_2_quickly(runner, tmp_path, closed_port) -> None:
    address = f"tcp://127.0.0.1:{closed_port}"
    out = tmp_path / "never"
    started = time.monotonic()
    result = runner.invoke(app, ["riverswim", *TINY, "--dask", address, "--out", str(out)])
    assert time.monotonic() - started < 15
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "--dask" in line
    assert address in line
    assert not out.exists()
