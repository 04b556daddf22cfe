"""``orl shape`` through Typer's runner and as a real subprocess: outputs, exit codes, errors."""

from __future__ import annotations

import csv
import json
import os
import resource
import subprocess
from pathlib import Path

import numpy as np
import pytest
from orltest import load_summary, orl_command, run_orl

from orlcli.cli.app import app

# R' of 6-state RiverSwim, gamma = 0.98, Phi = s/2 (s = 1..6), worked out by hand
# (see tests/mdp/test_shaping.py): left -(0.02 s + 0.98)/2 for s >= 2, right below
HAND = {
    1: (0.04, 0.186),
    2: (-0.51, 0.1515),
    3: (-0.52, 0.1415),
    4: (-0.53, 0.1315),
    5: (-0.54, 0.1215),
    6: (-0.55, 0.744),
}


def _check_assignment_summary(summary: dict) -> None:
    results = summary["results"]
    assert summary["command"] == "shape"
    assert results["states"] == [1, 2, 3, 4, 5, 6]
    assert results["index_base"] == 1
    assert results["phi"] == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    for s, (left, right) in HAND.items():
        assert results["shaped_reward"][s - 1] == pytest.approx([left, right], abs=1e-12)
    assert results["reward"][0] == [0.05, 0.0]
    assert results["reward"][5] == [0.0, 1.0]
    assert results["optimal_policy"] == ["right"] * 6
    assert results["shaped_optimal_policy"] == ["right"] * 6
    assert results["policy_invariant"] is True
    assert 0 <= results["value_identity_max_error"] < 1e-12
    assert results["identities_hold"] is True


def test_json_through_runner(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(
        app, ["shape", "--states", "6", "--phi", "s/2", "--json", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    _check_assignment_summary(summary)
    assert summary["config"]["phi"] == "s/2"
    assert summary["config"]["index_base"] == 1
    assert load_summary(out) == summary
    assert {"rewards.csv", "values.csv", "rewards.png", "summary.json"} <= set(summary["files"])
    with open(out / "rewards.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    # the five required columns first and in this order, then the numbering of "state"
    assert rows[0][:5] == ["state", "action", "reward", "shaped_reward", "phi"]
    assert rows[0] == ["state", "action", "reward", "shaped_reward", "phi", "index_base"]
    assert {row[5] for row in rows[1:]} == {"1"}
    assert len(rows) == 1 + 12
    assert rows[1][:2] == ["1", "left"]
    assert float(rows[1][3]) == pytest.approx(0.04)
    assert rows[12][:2] == ["6", "right"]
    assert float(rows[12][3]) == pytest.approx(0.744)
    assert float(rows[12][4]) == 3.0


@pytest.mark.slow
def test_real_subprocess_default_run_dir(tmp_path: Path) -> None:
    done = run_orl("shape", "--states", "6", "--phi", "s/2", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)  # stdout is the summary and nothing else
    _check_assignment_summary(summary)
    run_dirs = list((tmp_path / "runs").iterdir())
    assert len(run_dirs) == 1
    assert run_dirs[0].name.startswith("shape-")
    assert (run_dirs[0] / "rewards.csv").is_file()


def test_table_output_names_the_index_base(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["shape", "--no-plots", "--out", str(tmp_path / "t")])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert "states numbered from 1 (--index-base 1)" in text
    assert "R'(s,right)" in text
    assert "0.744" in text
    assert "-0.51" in text
    assert "V*_M' = V*_M - Phi" in text
    assert "holds" in text
    assert "pi*_M  = right right right right right right" in text
    assert "index base 1: all identities hold" in text


def test_index_base_zero(runner, tmp_path: Path) -> None:
    one = runner.invoke(app, ["shape", "--json", "--no-plots", "--out", str(tmp_path / "a")])
    zero = runner.invoke(
        app, ["shape", "--index-base", "0", "--json", "--no-plots", "--out", str(tmp_path / "b")]
    )
    assert one.exit_code == zero.exit_code == 0
    r1, r0 = json.loads(one.stdout)["results"], json.loads(zero.stdout)["results"]
    assert r0["index_base"] == 0
    assert r0["states"] == [0, 1, 2, 3, 4, 5]
    shift = np.array(r0["shaped_reward"]) - np.array(r1["shaped_reward"])
    np.testing.assert_allclose(shift, (1 - 0.98) / 2, atol=1e-12)
    table = runner.invoke(
        app, ["shape", "--index-base", "0", "--no-plots", "--out", str(tmp_path / "c")]
    )
    assert "states numbered from 0 (--index-base 0)" in table.stdout


def test_vstar_potential(runner, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["shape", "--phi", "vstar", "--no-plots", "--out", str(tmp_path / "v")]
    )
    assert result.exit_code == 0, result.output
    assert "Phi = V*_M gives V*_M' = 0" in result.stdout
    summary = load_summary(tmp_path / "v")["results"]
    assert summary["vstar_potential_zero_value"] is True
    assert summary["shaped_value_max_abs"] < 1e-12
    np.testing.assert_allclose(summary["phi"], summary["v_star"], atol=0)


@pytest.mark.parametrize(
    ("phi", "fragment"),
    [
        ("__import__('os').system('touch {marker}')", "attribute access '.system' is not allowed"),
        ("open('{marker}', 'w')", "function 'open' is not allowed"),
        ("s + y", "name 'y' is not allowed"),
        ("log(s - 1)", "Phi = -inf at state s = 1"),
        ("s ** 500", "exponents of ** at most 100"),
        ("s/2 # [/bad]", "comments ('#') are not allowed at column 5"),
        ("s/2 # $\\nope$", "comments ('#') are not allowed at column 5"),
        ("log(s, 0)", "base b > 0 and b != 1"),
        ("0x10 * s", "number '0x10' is not a decimal literal"),
        ("(", "syntax error: '(' was never closed at column 1"),
    ],
)
def test_bad_phi_exit_2_one_line_nothing_run(
    runner, tmp_path: Path, phi: str, fragment: str
) -> None:
    marker = tmp_path / "marker"
    out = tmp_path / "never"
    result = runner.invoke(
        app, ["shape", "--phi", phi.replace("{marker}", str(marker)), "--out", str(out)]
    )
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("orl shape: error: --phi accepts")
    assert fragment in lines[0]
    assert not marker.exists()
    assert not out.exists()
    assert result.stdout == ""


@pytest.mark.slow
def test_hostile_phi_in_a_real_subprocess(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    done = run_orl("shape", "--phi", f"__import__('os').system('touch {marker}')", cwd=tmp_path)
    assert done.returncode == 2
    assert "attribute access '.system' is not allowed at column 17" in done.stderr
    assert not marker.exists()
    assert not (tmp_path / "runs").exists()


def _write_mdp(tmp_path: Path, P, R, **names) -> Path:
    path = tmp_path / "mdp.json"
    path.write_text(json.dumps({"P": P, "R": R, **names}))
    return path


def test_mdp_file(runner, tmp_path: Path) -> None:
    path = _write_mdp(
        tmp_path,
        [[[0.5, 0.5], [1.0, 0.0]], [[0.0, 1.0], [0.5, 0.5]]],
        [[0.0, 1.0], [2.0, 0.0]],
        states=["low", "high"],
        actions=["wait", "work"],
    )
    out = tmp_path / "m"
    result = runner.invoke(
        app,
        [
            "shape",
            "--mdp",
            str(path),
            "--phi",
            "10*s",
            "--gamma",
            "0.9",
            "--no-plots",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "low" in result.stdout
    assert "R'(s,work)" in result.stdout
    summary = load_summary(out)["results"]
    assert summary["mdp"] == str(path)
    assert summary["state_names"] == ["low", "high"]
    # R'(1, wait) = 0 + 0.9 * (0.5*10 + 0.5*20) - 10 = 3.5 (s numbered 1, 2)
    assert summary["shaped_reward"][0][0] == pytest.approx(3.5)
    assert summary["policy_invariant"] is True


@pytest.mark.parametrize(
    ("P", "R", "fragments"),
    [
        (
            [[[0.5, 0.4]], [[0.0, 1.0]]],
            [[0.0], [1.0]],
            ["P[0][0]", "state 0", "action 0", "sums to 0.9"],
        ),
        ([[[1.0, 0.0]], [[-0.5, 1.5]]], [[0.0], [1.0]], ["P[1][0][0]", "state 1", "action 0"]),
        ([[[1.0, 0.0]], [[0.0, 1.0]]], [[0.0], [1.0, 2.0]], ["R[1]", "state 1", "1 rewards"]),
        (
            [[[1.0, 0.0]], [[0.0, 1.0]]],
            [[0.0], [1e308]],
            ["R[1][0]", "state 1", "action 0", "|R| <= 1e12"],
        ),
    ],
)
def test_mdp_validation_exit_2(runner, tmp_path: Path, P, R, fragments) -> None:
    path = _write_mdp(tmp_path, P, R)
    out = tmp_path / "never"
    result = runner.invoke(app, ["shape", "--mdp", str(path), "--out", str(out)])
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "\n" not in line
    assert line.startswith("orl shape: error: --mdp accepts")
    for fragment in fragments:
        assert fragment in line, line
    assert not out.exists()


def test_states_with_mdp_is_refused(runner, tmp_path: Path) -> None:
    path = _write_mdp(tmp_path, [[[1.0]]], [[0.0]])
    result = runner.invoke(app, ["shape", "--mdp", str(path), "--states", "4"])
    assert result.exit_code == 2
    assert "--states accepts no value together with --mdp" in result.stderr


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--gamma", "1"], "--gamma"),
        (["--index-base", "2"], "--index-base"),
        (["--states", "1.5"], "--states"),
        (["--runs", "0", "--learn"], "--runs"),
        (["--workers", "0", "--learn"], "--workers"),
        (["--workers", "257", "--learn"], "--workers"),
    ],
)
def test_bad_options_exit_2(runner, tmp_path: Path, args, option: str) -> None:
    result = runner.invoke(app, ["shape", *args, "--out", str(tmp_path / "never")])
    assert result.exit_code == 2
    assert option in result.stderr
    assert not (tmp_path / "never").exists()


def test_failed_identity_exits_1(runner, tmp_path: Path, monkeypatch) -> None:
    import orlcli.mdp.shaping as shaping

    real = shaping.shaping_term

    def broken(P, gamma, phi):  # an action-dependent bonus is not potential-based
        term = real(P, gamma, phi)
        term[:, 0] += 5.0
        return term

    monkeypatch.setattr(shaping, "shaping_term", broken)
    result = runner.invoke(app, ["shape", "--no-plots", "--out", str(tmp_path / "f")])
    assert result.exit_code == 1
    assert "FAILS" in result.stdout
    assert "AN IDENTITY FAILED" in result.stdout
    summary = load_summary(tmp_path / "f")["results"]
    assert summary["policy_invariant"] is False
    assert summary["identities_hold"] is False


def _learn(runner, out: Path, *extra: str):
    args = ["--learn", "--runs", "3", "--steps", "2e3", "--seed", "11", "--json", "--out", str(out)]
    result = runner.invoke(app, ["shape", *args, *extra])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_learn_is_deterministic_and_writes_its_files(runner, tmp_path: Path) -> None:
    first = _learn(runner, tmp_path / "a")
    second = _learn(runner, tmp_path / "b", "--no-plots")
    assert first["results"] == second["results"]
    for name in ("learning_curves.csv", "learning_runs.csv", "rewards.csv", "values.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert "learning.png" in first["files"]
    assert "learning.png" not in second["files"]
    assert "trials.jsonl" in first["files"]
    assert (tmp_path / "a" / "trials.jsonl").is_file()
    learning = first["results"]["learning"]
    assert [s["name"] for s in learning["settings"]] == ["Phi = 0", "Phi = s/2", "Phi = V*"]
    assert learning["checkpoints"][-1] == 2000
    with open(tmp_path / "a" / "learning_runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 9
    assert {r["setting"] for r in rows} == {"Phi = 0", "Phi = s/2", "Phi = V*"}


def test_learn_table(runner, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        [
            "shape",
            "--learn",
            "--runs",
            "2",
            "--steps",
            "1000",
            "--no-plots",
            "--out",
            str(tmp_path / "t"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "Q-learning: 2 runs x 1000 steps" in result.stdout
    assert "Phi = V*" in result.stdout
    assert "settled" in result.stdout
    assert "Phi = 0   │ 0/2" in result.stdout  # the unshaped learner has not settled


def test_values_csv_states_its_numbering(runner, tmp_path: Path) -> None:
    for base in ("0", "1"):
        out = tmp_path / base
        args = ["shape", "--index-base", base, "--no-plots", "--quiet", "--out", str(out)]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        with open(out / "values.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert [row["state"] for row in rows] == [str(int(base) + s) for s in range(6)]
        assert {row["index_base"] for row in rows} == {base}
        with open(out / "rewards.csv", newline="") as handle:
            assert {row["index_base"] for row in csv.DictReader(handle)} == {base}


def test_large_potential_does_not_make_a_worse_action_optimal(runner, tmp_path: Path) -> None:
    # Phi = 1e7 s: the old tolerance 1e-5 * max|Phi| = 600 exceeded the gap of left at
    # state 1 (0.36 below right), so left counted as optimal and invariance held trivially.
    # (At the default 1e-8 float64 cannot verify this Phi: refused, see below.)
    args = ["shape", "--phi", "1e7*s", "--tolerance", "1e-5", "--json", "--no-plots"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "b")])
    assert result.exit_code == 0, result.output
    results = json.loads(result.stdout)["results"]
    assert results["optimal_actions"] == [["right"]] * 6
    assert results["shaped_optimal_actions"] == [["right"]] * 6
    assert results["policy_invariant"] is True
    assert results["tolerance"] < 1e-3
    assert "max|Q*_M|" in results["tolerance_rule"]
    assert "eps" in results["tolerance_rule"]


@pytest.mark.parametrize("phi", ["1e307*s", "1e7*s", "vstar"])
def test_potentials_float64_cannot_verify_exit_2(runner, tmp_path: Path, phi: str) -> None:
    # --phi 1e307*s printed "all identities hold" with a tolerance of 4e295 while pi*_M' was
    # all left and pi*_M all right
    out = tmp_path / "never"
    extra = ["--gamma", "0.9999999"] if phi == "vstar" else []
    result = runner.invoke(app, ["shape", "--phi", phi, *extra, "--out", str(out)])
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert "\n" not in line
    assert line.startswith("orl shape: error: --phi accepts a potential")
    assert "float64" in line
    assert "--tolerance" in line
    assert "rounding" in line
    assert "holds" not in result.stdout
    assert not out.exists()


@pytest.mark.parametrize(
    "name", ["a\x1b[31mred", "two\nlines", "tab\there", "csi\x9bm", "bell\x07", "rtl\u202e"]
)
@pytest.mark.parametrize("key", ["states", "actions"])
def test_control_characters_in_names_never_reach_the_terminal_or_files(
    runner, tmp_path: Path, key: str, name: str
) -> None:
    # ESC sequences once reached stdout and values.csv raw, and a newline split the table
    names = {"states": ["low", "high"], "actions": ["wait", "work"]}
    names[key][1] = name
    path = _write_mdp(
        tmp_path, [[[0.5, 0.5], [1.0, 0.0]], [[0.0, 1.0], [0.5, 0.5]]], [[0, 1], [2, 0]], **names
    )
    out = tmp_path / "never"
    result = runner.invoke(app, ["shape", "--mdp", str(path), "--learn", "--out", str(out)])
    assert result.exit_code == 2
    line = result.stderr_bytes.decode().rstrip("\n")
    assert line.isprintable(), repr(line)  # escaped: no ESC, newline or other control byte
    assert line.startswith(f"orl shape: error: --mdp accepts a JSON MDP file with '{key}' names")
    assert f"{key}[1] {name!r}" in line
    assert "index" in line
    assert result.stdout_bytes == b""
    assert not out.exists()


def test_an_integer_too_large_for_a_float_exits_2(runner, tmp_path: Path) -> None:
    # a 5000-digit literal made the JSON decoder raise ValueError: "internal error", exit 70
    path = tmp_path / "big.json"
    path.write_text('{"P": [[[1]]], "R": [[' + "1" * 5000 + "]]}")
    result = runner.invoke(app, ["shape", "--mdp", str(path), "--out", str(tmp_path / "never")])
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "\n" not in line
    assert line.startswith("orl shape: error: --mdp accepts")
    assert "R[0][0]" in line
    assert "internal error" not in line
    assert len(line) < 300


def _run_limited(*args: str, timeout: float) -> subprocess.CompletedProcess:
    """``orl`` in a child that may use at most 2 GB, killed after ``timeout`` seconds."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    return subprocess.run(
        [*orl_command(), *args], capture_output=True, text=True, timeout=timeout, preexec_fn=limit
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["/dev/zero", "fifo"])
def test_devices_and_fifos_are_refused_at_once(tmp_path: Path, kind: str) -> None:
    # /dev/zero grew to 4 GB in 10 s, and a FIFO hung waiting for a writer
    path = Path(kind) if kind.startswith("/") else tmp_path / "pipe.json"
    if kind == "fifo":
        os.mkfifo(path)
    elif not path.exists():
        pytest.skip(f"no {kind}")
    out = tmp_path / "never"
    done = _run_limited("shape", "--mdp", str(path), "--out", str(out), timeout=60)
    assert done.returncode == 2, done.stderr
    assert "a regular file (not a FIFO, device or directory)" in done.stderr
    assert not out.exists()


def test_user_text_is_not_markup_or_mathtext(runner, tmp_path: Path) -> None:
    # names from the file reach rich tables and matplotlib titles, legends and tick labels
    path = _write_mdp(
        tmp_path,
        [[[0.5, 0.5], [1.0, 0.0]], [[0.0, 1.0], [0.2, 0.8]]],
        [[0.0, 1.0], [2.0, 0.5]],
        states=["[/bad]", "$\\nope$"],
        actions=["$\\nope$", "[/x]"],
    )
    out = tmp_path / "evil"
    args = ["shape", "--mdp", str(path), "--learn", "--runs", "2", "--steps", "300"]
    result = runner.invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "R(s,$\\nope$)" in result.stdout
    assert "R'(s,[/x])" in result.stdout
    assert "[/bad]" in result.stdout
    assert (out / "rewards.png").stat().st_size > 0
    assert (out / "learning.png").stat().st_size > 0


def test_figures_do_not_accumulate_in_pyplot(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orlcli.experiments.shape import ShapeConfig, run_shape
    from orlcli.output.figures_shape import figures

    result = run_shape(ShapeConfig(learn=True, runs=2, steps=200))
    before = len(plt.get_fignums())
    for _ in range(3):
        assert [name for name, _ in figures(result)] == ["rewards.png", "learning.png"]
    assert len(plt.get_fignums()) == before
    assert [name for name, _ in figures(run_shape(ShapeConfig()))] == ["rewards.png"]


def test_deeply_nested_mdp_file_exits_2_without_a_run_dir(runner, tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    out = tmp_path / "never"
    result = runner.invoke(app, ["shape", "--mdp", str(path), "--out", str(out)])
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "\n" not in line
    assert line.startswith("orl shape: error: --mdp accepts")
    assert "nesting too deep" in line
    assert not out.exists()


def test_no_trial_log_without_learn(runner, tmp_path: Path) -> None:
    out = tmp_path / "plain"
    result = runner.invoke(app, ["shape", "--json", "--no-plots", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "trials.jsonl" not in json.loads(result.stdout)["files"]
    assert not (out / "trials.jsonl").exists()


LEARN = ["shape", "--learn", "--runs", "3", "--steps", "2e3", "--no-plots", "--json"]
CSVS = ("rewards.csv", "values.csv", "learning_curves.csv", "learning_runs.csv")


def _partial_copy(full: Path, target: Path, finished: int) -> None:
    """``target`` as an interrupted run of ``full`` left it: the log header and some runs."""
    lines = (full / "trials.jsonl").read_text().splitlines()
    target.mkdir()
    (target / "trials.jsonl").write_text("\n".join(lines[: 1 + finished]) + "\n")


def test_resume_after_a_partial_log_gives_byte_identical_csvs(runner, tmp_path: Path) -> None:
    full = tmp_path / "full"
    done = runner.invoke(app, [*LEARN, "--seed", "31", "--out", str(full)])
    assert done.exit_code == 0, done.output
    partial = tmp_path / "partial"
    _partial_copy(full, partial, finished=1)
    resumed = runner.invoke(app, [*LEARN, "--resume", str(partial)])  # the seed comes from the log
    assert resumed.exit_code == 0, resumed.output
    for name in CSVS:
        assert (partial / name).read_bytes() == (full / name).read_bytes(), name
    assert json.loads(resumed.stdout)["results"] == json.loads(done.stdout)["results"]
    assert load_summary(partial)["seed"] == 31
    lines = (partial / "trials.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["key"] for x in lines[1:]) == ["run-0", "run-1", "run-2"]


def test_an_interrupted_run_resumes_to_the_same_csvs(runner, tmp_path: Path, monkeypatch) -> None:
    import orlcli.experiments.shape as engine

    full = tmp_path / "full"
    assert runner.invoke(app, [*LEARN, "--seed", "5", "--out", str(full)]).exit_code == 0
    real, calls = engine.run_learning_trial, []

    def interrupted(trial):
        calls.append(trial.run)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(trial)

    monkeypatch.setattr(engine, "run_learning_trial", interrupted)
    cut = tmp_path / "cut"
    stopped = runner.invoke(app, [*LEARN, "--seed", "5", "--out", str(cut)])
    assert stopped.exit_code == 130
    assert "interrupted" in stopped.stderr
    monkeypatch.setattr(engine, "run_learning_trial", real)
    resumed = runner.invoke(app, ["shape", "--resume", str(cut)])  # the options come from the log
    assert resumed.exit_code == 0, resumed.output
    assert calls == [0, 1, 2]  # runs 0 and 1 were logged before the interruption
    for name in CSVS:
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name
    assert load_summary(cut)["results"] == load_summary(full)["results"]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--steps", "3e3"], "--steps 3000 (the run used 2000)"),
        (["--seed", "32"], "the interrupted run's seed 31"),
        (["--out", "elsewhere"], "--out accepts nothing together with --resume"),
    ],
)
def test_resume_refuses_other_options(runner, tmp_path: Path, extra, fragment) -> None:
    full = tmp_path / "full"
    assert runner.invoke(app, [*LEARN, "--seed", "31", "--out", str(full)]).exit_code == 0
    partial = tmp_path / "partial"
    _partial_copy(full, partial, finished=1)
    before = sorted(p.name for p in partial.iterdir())
    result = runner.invoke(app, [*LEARN, "--resume", str(partial), *extra])
    assert result.exit_code == 2
    assert fragment in result.stderr, result.stderr
    assert sorted(p.name for p in partial.iterdir() if p.name != ".orl.lock") == before


def test_resume_checks_the_logged_options_without_learn(runner, tmp_path: Path) -> None:
    full = tmp_path / "full"
    assert runner.invoke(app, [*LEARN, "--seed", "31", "--out", str(full)]).exit_code == 0
    partial = tmp_path / "partial"
    _partial_copy(full, partial, finished=1)
    log = partial / "trials.jsonl"
    header, *trials = log.read_text().splitlines()
    bare = {k: v for k, v in json.loads(header).items() if k != "arguments"}
    log.write_text("\n".join([json.dumps(bare), *trials]) + "\n")  # a log without the command line
    result = runner.invoke(app, ["shape", "--no-plots", "--resume", str(partial)])
    assert result.exit_code == 2
    assert "learn" in result.stderr, result.stderr
    assert "differs" in result.stderr, result.stderr
    assert not (partial / "rewards.csv").exists()
    assert not (partial / "summary.json").exists()
    plain = tmp_path / "plain"
    assert runner.invoke(app, ["shape", "--no-plots", "--out", str(plain)]).exit_code == 0
    again = runner.invoke(app, ["shape", "--no-plots", "--resume", str(plain)])
    assert again.exit_code == 2
    assert "trials.jsonl" in again.stderr


def test_unreachable_dask_exits_2_before_anything_is_written(
    runner, tmp_path: Path, closed_port: int
) -> None:
    out = tmp_path / "never"
    args = [*LEARN, "--dask", f"tcp://127.0.0.1:{closed_port}", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert result.stderr.startswith("orl shape: error: --dask accepts")
    assert not out.exists()
    bad = runner.invoke(app, [*LEARN, "--dask", "localhost", "--out", str(out)])
    assert bad.exit_code == 2
    assert "--dask accepts" in bad.stderr
    assert not out.exists()


@pytest.mark.slow
def test_a_dask_run_equals_a_local_run(runner, tmp_path: Path, dask_scheduler: str) -> None:
    local = runner.invoke(app, [*LEARN, "--seed", "8", "--out", str(tmp_path / "local")])
    remote = runner.invoke(
        app, [*LEARN, "--seed", "8", "--dask", dask_scheduler, "--out", str(tmp_path / "dask")]
    )
    assert local.exit_code == remote.exit_code == 0, remote.output
    assert json.loads(remote.stdout)["results"] == json.loads(local.stdout)["results"]
    for name in CSVS:
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()
