"""``orl neuroevo`` end to end: files, policies replayed in gymnasium, workers, Dask, resume."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from orltest import gymnasium_episode, load_summary, run_orl

from orlcli.cli.app import app
from orlcli.policies.mlp import parse_policy_document

CSVS = ("trials.csv", "generations.csv", "train_episodes.csv", "test_episodes.csv")
POLICY_KEYS = {
    "architecture",
    "hidden_weight",
    "hidden_bias",
    "output_weight",
    "output_bias",
    "solved_on_reset_seed",
}
TRIAL_KEYS = {
    "bias",
    "trial",
    "seed",
    "solved",
    "evaluations",
    "generations",
    "test_mean_steps",
    "policy_file",
    "stop_reason",
}


def gym_steps(doc: dict, seed: int) -> int:
    vector, bias, _ = parse_policy_document(doc)
    return gymnasium_episode(vector, bias, seed).steps


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def compare_run(tmp_path_factory):
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("ne") / "run"
    result = CliRunner().invoke(
        app,
        [
            "neuroevo",
            "--compare",
            "--trials",
            "2",
            "--budget",
            "300",
            "--test-episodes",
            "10",
            "--workers",
            "1",
            # seed 4: bias-1 solves (at evaluation 184), bias-2 runs out of budget
            "--seed",
            "4",
            "--json",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


def test_compare_writes_results_files_and_policies(compare_run) -> None:
    out, summary = compare_run
    assert summary == load_summary(out)
    assert summary["command"] == "neuroevo"
    assert summary["seed"] == 4
    expected = {
        *CSVS,
        "trials.jsonl",
        "curves.png",
        "distributions.png",
        "summary.json",
        *(f"policies/{a}-{t}.json" for a in ("bias", "nobias") for t in (1, 2)),
    }
    assert set(summary["files"]) == expected
    for name in expected:
        assert (out / name).is_file(), name
    trials = summary["results"]["trials"]
    assert [(t["bias"], t["trial"]) for t in trials] == [
        (True, 1),
        (True, 2),
        (False, 1),
        (False, 2),
    ]
    assert all(set(t) == TRIAL_KEYS for t in trials)
    assert set(summary["results"]["by_architecture"]) == {"bias", "nobias"}
    by = summary["results"]["by_architecture"]
    assert by["bias"]["parameters"] == 31
    assert by["nobias"]["parameters"] == 25
    for arch, t in (("bias", trials[:2]), ("nobias", trials[2:])):
        assert by[arch]["solved"] == sum(x["solved"] for x in t)
    comparison = summary["results"]["comparison"]
    assert comparison["evaluations"]["quantity"] == "evaluations to solve"
    assert "Mann-Whitney" in comparison["reading"]
    # CSVs agree with the summary
    table = rows(out / "trials.csv")
    assert [int(r["evaluations"]) for r in table] == [t["evaluations"] for t in trials]
    assert [float(r["test_mean_steps"]) for r in table] == [t["test_mean_steps"] for t in trials]
    for t in trials:
        n_train = [
            r
            for r in rows(out / "train_episodes.csv")
            if r["architecture"] == ("bias" if t["bias"] else "nobias")
            and int(r["trial"]) == t["trial"]
        ]
        assert len(n_train) == t["evaluations"]
        if not t["solved"]:
            assert t["stop_reason"] in ("budget",) or t["stop_reason"].startswith("pycma:")
            assert t["stop_reason"] != "budget" or t["evaluations"] == 300


def test_policy_files_have_the_schema_and_replay_in_gymnasium(compare_run) -> None:
    out, summary = compare_run
    solved = 0
    solved_with_bias = 0
    for t in summary["results"]["trials"]:
        doc = json.loads((out / t["policy_file"]).read_text())
        assert set(doc) == POLICY_KEYS
        assert doc["architecture"] == {
            "inputs": 4,
            "hidden": 5,
            "activation": "tanh",
            "bias": t["bias"],
        }
        assert np.shape(doc["hidden_weight"]) == (5, 4)
        assert np.shape(doc["output_weight"]) == (1, 5)
        if t["bias"]:
            assert len(doc["hidden_bias"]) == 5
            assert len(doc["output_bias"]) == 1
        else:
            assert doc["hidden_bias"] is None
            assert doc["output_bias"] is None
        if t["solved"]:
            solved += 1
            solved_with_bias += t["bias"]
            # every solution, with or without bias, balances 500 steps in plain gymnasium
            assert gym_steps(doc, doc["solved_on_reset_seed"]) == 500
        else:
            assert doc["solved_on_reset_seed"] is None
        # the recorded test episodes are gymnasium's
        tests = [
            r
            for r in rows(out / "test_episodes.csv")
            if r["architecture"] == ("bias" if t["bias"] else "nobias")
            and int(r["trial"]) == t["trial"]
        ]
        assert len(tests) == 10
        if not t["bias"]:
            assert all(r["mirror_steps"] == r["steps"] for r in tests)
        for r in tests[:3]:
            assert gym_steps(doc, int(r["reset_seed"])) == int(r["steps"])
    assert solved >= 3  # both bias-free trials solve within a few dozen evaluations
    assert solved_with_bias >= 1  # and a with-bias solution was replayed too


def test_evaluate_a_saved_policy(compare_run, runner, tmp_path: Path) -> None:
    out, summary = compare_run
    trial = next(t for t in summary["results"]["trials"] if t["solved"])
    policy = out / trial["policy_file"]
    ev = tmp_path / "ev"
    result = runner.invoke(
        app,
        [
            "neuroevo",
            "--evaluate",
            str(policy),
            "--test-episodes",
            "15",
            "--seed",
            "2",
            "--json",
            "--out",
            str(ev),
        ],
    )
    assert result.exit_code == 0, result.output
    res = json.loads(result.stdout)["results"]
    assert res["replay_steps"] == 500
    assert res["test"]["episodes"] == 15
    episodes = rows(ev / "test_episodes.csv")
    assert len(episodes) == 15
    assert res["test"]["mean"] == pytest.approx(np.mean([int(r["steps"]) for r in episodes]))
    doc = json.loads(policy.read_text())
    assert gym_steps(doc, int(episodes[0]["reset_seed"])) == int(episodes[0]["steps"])


@pytest.mark.slow
def test_workers_do_not_change_results(runner, tmp_path: Path) -> None:
    args = [
        "neuroevo",
        "--no-bias",
        "--trials",
        "4",
        "--seed",
        "21",
        "--test-episodes",
        "20",
        "--no-plots",
        "--quiet",
    ]
    one, two = tmp_path / "w1", tmp_path / "w2"
    result = runner.invoke(app, [*args, "--workers", "1", "--out", str(one)])
    assert result.exit_code == 0, result.output
    done = run_orl(*args, "--workers", "2", "--out", str(two))  # a real process, a real pool
    assert done.returncode == 0, done.stderr
    assert "Trials" in done.stdout
    assert done.stderr == ""
    for name in (*CSVS, *(f"policies/nobias-{t}.json" for t in range(1, 5))):
        assert (one / name).read_bytes() == (two / name).read_bytes(), name
    assert load_summary(one)["results"] == load_summary(two)["results"]


def test_resume_after_interruption(runner, tmp_path: Path) -> None:
    args = [
        "neuroevo",
        "--no-bias",
        "--trials",
        "4",
        "--test-episodes",
        "10",
        "--no-plots",
        "--workers",
        "1",
        "--quiet",
    ]
    full = tmp_path / "full"
    assert runner.invoke(app, [*args, "--seed", "7", "--out", str(full)]).exit_code == 0
    # simulate an interruption: the log holds the header, two trials and a torn third line
    lines = (full / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 5
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "trials.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:200])
    result = runner.invoke(app, [*args, "--resume", str(cut)])  # seed comes from the log
    assert result.exit_code == 0, result.output
    for name in CSVS:
        assert (full / name).read_bytes() == (cut / name).read_bytes(), name
    assert load_summary(full)["results"] == load_summary(cut)["results"]
    # the times of the trials from the log are the interrupted run's
    tasks = load_summary(cut)["timing"]["tasks"]
    logged = {json.loads(x)["key"]: json.loads(x)["wall_s"] for x in lines[1:3]}
    assert set(tasks) == {f"nobias-{t}" for t in range(1, 5)}
    assert {key: tasks[key] for key in logged} == logged
    log = (cut / "trials.jsonl").read_text().splitlines()
    assert log[:3] == lines[:3]  # finished trials were kept, not redone
    keys = [json.loads(x)["key"] for x in log[4:]]
    assert sorted(keys) == ["nobias-3", "nobias-4"]


def test_resume_refuses_a_different_run(runner, tmp_path: Path) -> None:
    run = tmp_path / "r"
    base = [
        "neuroevo",
        "--no-bias",
        "--trials",
        "1",
        "--test-episodes",
        "2",
        "--no-plots",
        "--workers",
        "1",
        "--quiet",
    ]
    assert runner.invoke(app, [*base, "--seed", "3", "--out", str(run)]).exit_code == 0
    cases = [
        ([*base[:2], "--trials", "2", *base[4:], "--resume", str(run)], "--resume"),
        ([*base, "--seed", "4", "--resume", str(run)], "--resume"),
        ([*base, "--resume", str(tmp_path / "missing")], "--resume"),
        ([*base, "--resume", str(tmp_path)], "--resume"),
        ([*base, "--resume", str(run), "--out", str(tmp_path / "o")], "--out"),
    ]
    for argv, option in cases:
        result = runner.invoke(app, argv)
        assert result.exit_code == 2, (argv, result.output)
        assert option in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--budget", "0"], "--budget"),
        (["--trials", "0"], "--trials"),
        (["--trials", "1.5"], "--trials"),
        (["--start", "sideways"], "--start"),
        (["--popsize", "1"], "--popsize"),
        (["--sigma0", "0"], "--sigma0"),
        (["--sigma0", "1e308"], "--sigma0"),  # pycma used to fail an assertion (exit 1)
        (["--sigma0", "nan"], "--sigma0"),
        (["--workers", "0"], "--workers"),
        (["--test-episodes", "0"], "--test-episodes"),
        (["--dask", "localhost"], "--dask"),
    ],
)
def test_bad_options_exit_2_and_leave_nothing(runner, tmp_path: Path, argv, option) -> None:
    out = tmp_path / "never"
    result = runner.invoke(app, ["neuroevo", *argv, "--out", str(out)])
    assert result.exit_code == 2
    assert option in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def _policy_text(kind: str) -> str | None:
    good = {
        "architecture": {"inputs": 4, "hidden": 5, "activation": "tanh", "bias": False},
        "hidden_weight": [[0.1] * 4] * 5,
        "hidden_bias": None,
        "output_weight": [[0.1] * 5],
        "output_bias": None,
        "solved_on_reset_seed": None,
    }
    if kind == "not json":
        return "{not json"
    if kind == "wrong shape":
        return json.dumps({**good, "hidden_weight": [[0.1] * 4] * 4})
    if kind == "missing key":
        return json.dumps({k: v for k, v in good.items() if k != "output_weight"})
    if kind == "binary":
        return None
    text = json.dumps(good)
    if kind == "deeply nested":  # RecursionError in the JSON parser
        return text.replace(
            '"hidden_bias": null', '"hidden_bias": ' + "[" * 100_000 + "]" * 100_000
        )
    if kind == "long number":  # beyond Python's 4300-digit limit: ValueError, not JSONDecodeError
        return text.replace('"hidden_bias": null', '"hidden_bias": ' + "1" * 5000)
    if kind == "huge integer weight":  # a valid int that overflows a float
        return json.dumps({**good, "output_weight": [[10**400] + [0.1] * 4]})
    if kind == "NaN weight":
        return text.replace("0.1", "NaN", 1)
    if kind == "infinite weight":
        return text.replace("0.1", "1e400", 1)
    if kind == "no solved seed":
        return json.dumps({k: v for k, v in good.items() if k != "solved_on_reset_seed"})
    if kind == "seed too large":
        return json.dumps({**good, "solved_on_reset_seed": 2**32})
    if kind == "too large":
        return text[:-1] + ', "padding": "' + "x" * 1_100_000 + '"}'
    return text


BAD_POLICY_KINDS = [
    "not json",
    "wrong shape",
    "missing key",
    "binary",
    "missing",
    "directory",
    "deeply nested",
    "long number",
    "huge integer weight",
    "NaN weight",
    "infinite weight",
    "no solved seed",
    "seed too large",
    "too large",
    "fifo",
]


@pytest.mark.parametrize("kind", BAD_POLICY_KINDS)
def test_bad_policy_files_exit_2(runner, tmp_path: Path, kind: str) -> None:
    path = tmp_path / "policy.json"
    if kind == "binary":
        path.write_bytes(b"\xff\xfe\x00\x81")
    elif kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)  # opening it would block forever
    elif kind != "missing":
        path.write_text(_policy_text(kind))
    out = tmp_path / "never"
    result = runner.invoke(app, ["neuroevo", "--evaluate", str(path), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "--evaluate" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_dev_zero_is_refused_without_reading_it(runner, tmp_path: Path) -> None:
    out = tmp_path / "never"
    result = runner.invoke(app, ["neuroevo", "--evaluate", "/dev/zero", "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "--evaluate" in result.stderr
    assert "regular file" in result.stderr
    assert not out.exists()


def test_evaluate_refuses_training_options(runner, tmp_path: Path) -> None:
    path = tmp_path / "policy.json"
    path.write_text(_policy_text("good"))
    out = tmp_path / "never"
    base = ["neuroevo", "--evaluate", str(path), "--out", str(out)]
    result = runner.invoke(app, [*base, "--trials", "3", "--budget", "5", "--compare"])
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "--evaluate" in line
    assert "--trials" in line
    assert "--budget" in line
    assert "--compare" in line
    assert "--sigma0" not in line  # only what was given is named
    for extra in (
        ["--resume", str(tmp_path)],
        ["--no-bias"],
        ["--sigma0", "0.01"],  # even a value equal to the default was given explicitly
        ["--workers", "1"],
        ["--dask", "tcp://127.0.0.1:8786"],
    ):
        result = runner.invoke(app, [*base, *extra])
        assert result.exit_code == 2, (extra, result.output)
        assert extra[0].split("/")[0].replace("--no-", "--") in result.stderr.replace("--no-", "--")
    assert not out.exists()


@pytest.mark.parametrize("plots", ["--plots", "--no-plots"])
def test_evaluate_takes_every_shared_option(runner, tmp_path: Path, plots: str) -> None:
    path = tmp_path / "policy.json"
    path.write_text(_policy_text("good"))
    out = tmp_path / "ev"
    out.mkdir()
    (out / "stale.txt").write_text("x")  # so --force is needed, and used
    shared = ["--seed", "5", "--out", str(out), "--force", "--json", "--quiet", plots]
    argv = ["neuroevo", "--evaluate", str(path), "--test-episodes", "3", *shared]
    result = runner.invoke(app, argv)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)  # --json: the summary and nothing else
    assert summary["seed"] == 5
    assert summary["results"]["test"]["episodes"] == 3
    assert load_summary(out) == summary
    assert (out / "test_episodes.csv").is_file()
    assert not list(out.glob("*.png"))  # a re-test draws no figure either way
    assert result.stderr == ""  # --quiet


@pytest.mark.slow
def test_a_run_where_no_trial_solves_writes_its_summary_and_both_figures(tmp_path: Path) -> None:
    out = tmp_path / "run"
    done = run_orl("neuroevo", "--trials", "3", "--budget", "300", "--seed", "1", "--out", str(out))
    assert done.returncode == 0, done.stderr
    summary = load_summary(out)
    assert summary["results"]["by_architecture"]["bias"]["solved"] == 0  # still the repro
    assert {"curves.png", "distributions.png", "summary.json"} <= set(summary["files"])
    for name in ("curves.png", "distributions.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG")


@pytest.mark.slow
def test_example_script_runs_orl_without_it_on_path(monkeypatch) -> None:
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "examples" / "part1_2_neuroevo.py"
    spec = importlib.util.spec_from_file_location("part1_2_neuroevo", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module.shutil, "which", lambda _name: None)
    launcher = module.orl_launcher()
    assert launcher[0] == sys.executable
    done = subprocess.run([*launcher, "neuroevo", "--help"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "--evaluate" in done.stdout


def test_good_hand_written_policy_is_accepted(runner, tmp_path: Path) -> None:
    path = tmp_path / "policy.json"
    path.write_text(_policy_text("good"))
    out = tmp_path / "ev"
    result = runner.invoke(
        app,
        [
            "neuroevo",
            "--evaluate",
            str(path),
            "--test-episodes",
            "3",
            "--seed",
            "1",
            "--json",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"]["replay_steps"] is None


def test_help_names_every_option(runner) -> None:
    result = runner.invoke(app, ["neuroevo", "--help"])
    assert result.exit_code == 0
    for option in (
        "--bias",
        "--no-bias",
        "--compare",
        "--start",
        "--sigma0",
        "--popsize",
        "--budget",
        "--trials",
        "--test-episodes",
        "--workers",
        "--dask",
        "--resume",
        "--evaluate",
        "--seed",
        "--out",
        "--json",
        "--plots",
    ):
        assert option in result.stdout, option


@pytest.mark.slow
def test_copying_a_finished_run_and_resuming_changes_nothing(
    compare_run, runner, tmp_path: Path
) -> None:
    out, summary = compare_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    result = runner.invoke(
        app,
        [
            "neuroevo",
            "--compare",
            "--trials",
            "2",
            "--budget",
            "300",
            "--test-episodes",
            "10",
            "--workers",
            "1",
            "--json",
            "--resume",
            str(copy),
        ],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["results"] == summary["results"]
    for name in CSVS:
        assert (out / name).read_bytes() == (copy / name).read_bytes()


@pytest.mark.slow
def test_a_dask_run_equals_a_local_run_and_resumes(runner, dask_scheduler, tmp_path: Path) -> None:
    args = [
        *("neuroevo", "--compare", "--trials", "2", "--budget", "300"),
        *("--test-episodes", "10", "--seed", "4", "--no-plots", "--quiet"),
    ]
    local, remote = tmp_path / "local", tmp_path / "remote"
    assert runner.invoke(app, [*args, "--workers", "1", "--out", str(local)]).exit_code == 0
    result = runner.invoke(app, [*args, "--dask", dask_scheduler, "--out", str(remote)])
    assert result.exit_code == 0, result.output
    policies = [f"policies/{a}-{t}.json" for a in ("bias", "nobias") for t in (1, 2)]
    for name in (*CSVS, *policies):
        assert (local / name).read_bytes() == (remote / name).read_bytes(), name
    assert load_summary(local)["results"] == load_summary(remote)["results"]
    # interrupted after two trials, finished on the cluster: the same files again
    lines = (remote / "trials.jsonl").read_text().splitlines()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "trials.jsonl").write_text("\n".join(lines[:3]) + "\n")
    result = runner.invoke(app, ["neuroevo", "--dask", dask_scheduler, "--resume", str(cut)])
    assert result.exit_code == 0, result.output
    for name in CSVS:
        assert (local / name).read_bytes() == (cut / name).read_bytes(), name
    assert load_summary(local)["results"] == load_summary(cut)["results"]


@pytest.mark.slow
def test_an_unreachable_dask_scheduler_is_refused_before_anything_is_written(
    runner, closed_port: int, tmp_path: Path
) -> None:
    out = tmp_path / "never"
    address = f"tcp://127.0.0.1:{closed_port}"
    argv = ["neuroevo", "--trials", "1", "--seed", "1", "--dask", address, "--out", str(out)]
    result = runner.invoke(app, argv)
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "--dask" in line
    assert address in line
    assert not out.exists()
