"""``orl gauss`` through Typer's runner and as a real subprocess."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from orltest import load_summary, run_orl

from orlcli.cli.app import app

SUMMARY_KEYS = {"command", "version", "config", "seed", "results", "files", "environment", "timing"}


def test_json_summary_through_runner(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(
        app, ["gauss", "--samples", "2e3", "--seed", "1", "--json", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert set(summary) == SUMMARY_KEYS
    assert summary["command"] == "gauss"
    assert summary["seed"] == 1
    assert summary["config"]["samples"] == 2000
    assert summary["results"]["all_passed"] is True
    claim = summary["results"]["claims"][0]
    assert set(claim) == {"id", "statement", "theory", "observed", "tolerance", "passed"}
    assert set(summary["environment"]) >= {
        "python",
        "numpy",
        "torch",
        "gymnasium",
        "cma",
        "platform",
    }
    for name in summary["files"]:
        assert (out / name).is_file()
    assert {"claims.csv", "rank_by_m.csv", "likelihood.png", "rank.png", "summary.json"} <= set(
        summary["files"]
    )
    assert load_summary(out) == summary


@pytest.mark.slow
def test_real_subprocess_json_is_pipeable(tmp_path: Path) -> None:
    done = run_orl(
        "gauss", "--json", "--samples", "1e3", "--no-plots", "--out", str(tmp_path / "r")
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)  # stdout is the summary and nothing else
    assert summary["results"]["all_passed"] is True
    assert not any(name.endswith(".png") for name in summary["files"])


def test_table_output_and_exit_code(runner, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        ["gauss", "--dim", "3", "--samples", "1000", "--no-plots", "--out", str(tmp_path / "t")],
    )
    assert result.exit_code == 0
    assert "Gaussian facts" in result.stdout
    assert "passed: all claims hold" in result.stdout


def test_same_seed_byte_identical_files(tmp_path: Path, runner) -> None:
    for name in ("a", "b", "c"):
        seed = "9" if name != "c" else "10"
        result = runner.invoke(
            app,
            [
                "gauss",
                "--dim",
                "3",
                "--samples",
                "2000",
                "--seed",
                seed,
                "--no-plots",
                "--out",
                str(tmp_path / name),
            ],
        )
        assert result.exit_code == 0
    for csv in ("claims.csv", "rank_by_m.csv", "covariance_zw.csv"):
        assert (tmp_path / "a" / csv).read_bytes() == (tmp_path / "b" / csv).read_bytes()
    assert (tmp_path / "a" / "claims.csv").read_bytes() != (
        tmp_path / "c" / "claims.csv"
    ).read_bytes()
    results = [load_summary(tmp_path / n)["results"] for n in ("a", "b")]
    assert results[0] == results[1]


BAD_INPUT = [
    (["--samples", "-5"], "--samples"),
    (["--samples", "1.5"], "'--samples'"),
    (["--samples", "lots"], "'--samples'"),
    (["--dim", "0"], "--dim"),
    (["--m", "1,,2"], "'--m'"),
    (["--weights", "1,x"], "'--weights'"),
    (["--seed", "-3"], "'--seed'"),
    (["--nope"], "--nope"),
]


def _one_error_line(stderr: str, needle: str) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("orl gauss: error:")
    assert needle in lines[0]
    assert "Traceback" not in stderr


@pytest.mark.parametrize(("args", "needle"), BAD_INPUT)
def test_bad_input_exit_2_one_line_no_run_dir(
    runner, tmp_path: Path, args: list[str], needle: str
) -> None:
    out = tmp_path / "never"
    result = runner.invoke(app, ["gauss", *args, "--out", str(out)])
    assert result.exit_code == 2
    _one_error_line(result.stderr, needle)
    assert not out.exists()


@pytest.mark.slow
def test_bad_input_in_a_real_subprocess(tmp_path: Path) -> None:
    for args, needle in BAD_INPUT:
        out = tmp_path / "never"
        done = run_orl("gauss", *args, "--out", str(out))
        assert done.returncode == 2, args
        _one_error_line(done.stderr, needle)
        assert not out.exists()


def test_unwritable_and_non_empty_out(tmp_path: Path, runner) -> None:
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("x")
    done = runner.invoke(app, ["gauss", "--samples", "100", "--out", str(full)])
    assert done.exit_code == 2
    assert "--out" in done.stderr
    assert "--force" in done.stderr
    argv = ["gauss", "--samples", "100", "--no-plots", "--out", str(full), "--force"]
    assert runner.invoke(app, argv).exit_code == 0
    blocker = tmp_path / "file"
    blocker.write_text("x")
    done = runner.invoke(app, ["gauss", "--samples", "100", "--out", str(blocker / "sub")])
    assert done.exit_code == 2
    assert done.stderr.startswith("orl gauss: error: --out")


def test_failing_claim_exits_1(runner, tmp_path: Path, monkeypatch) -> None:
    import orlcli.experiments.gauss as gauss

    monkeypatch.setattr(gauss, "K_SE", 0.0)  # a zero tolerance makes sampling noise a failure
    result = runner.invoke(
        app, ["gauss", "--samples", "500", "--no-plots", "--out", str(tmp_path / "f"), "--json"]
    )
    assert result.exit_code == 1
    assert json.loads(result.stdout)["results"]["all_passed"] is False
