"""The conventions users expect of every command: bounds, help, completion, progress, seeds."""

from __future__ import annotations

import os

import pytest
import typer
from orltest import run_orl

from orlcli.cli.app import app

COMMANDS = sorted(typer.main.get_command(app).commands)
WORKER_COMMANDS = ["assignment", "doublepole", "neuroevo", "riverswim", "shape"]


@pytest.mark.parametrize("command", ["doublepole", "neuroevo", "riverswim", "shape"])
@pytest.mark.parametrize("workers", ["0", "257", "1e30"])
def test_workers_is_bounded_everywhere(runner, command: str, workers: str, tmp_path) -> None:
    result = runner.invoke(app, [command, "--workers", workers, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2, result.output
    assert "--workers" in result.output
    assert not (tmp_path / "x").exists()


def test_gauss_refuses_a_repeated_m(runner, tmp_path) -> None:
    result = runner.invoke(app, ["gauss", "--m", "1,1", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "--m accepts distinct integers" in result.output


@pytest.mark.parametrize("command", COMMANDS)
def test_an_empty_out_is_refused_not_taken_as_here(runner, command, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, [command, "--out", ""])
    assert result.exit_code == 2, result.output
    assert "--out" in result.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "path", ["a" * 256, "/".join(["d" * 200] * 25)], ids=["long-component", "long-path"]
)
def test_over_long_paths_are_refused(runner, tmp_path, path: str) -> None:
    result = runner.invoke(app, ["gauss", "--out", str(tmp_path / path)])
    assert result.exit_code == 2, result.output
    assert "--out" in result.output


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (
            ["doublepole", "--optimizer", "randm"],
            "--optimizer accepts cma, random, nac (got 'randm'; did you mean 'random'?)",
        ),
        (
            ["doublepole", "--optimizer", "cma,nca"],
            "--optimizer accepts cma, random, nac (got 'nca'; did you mean 'nac'?)",
        ),
        (
            ["doublepole", "--cma-engine", "bach"],
            "--cma-engine accepts batch, pycma (got 'bach'; did you mean 'batch'?)",
        ),
        (
            ["neuroevo", "--start", "randm"],
            "--start accepts random, fixed (got 'randm'; did you mean 'random'?)",
        ),
        (
            ["riverswim", "--variant", "standard", "--variant", "uniform"],
            "--variant accepts standard, uniform-reward (got 'uniform'; did you mean "
            "'uniform-reward'?)",
        ),
        (
            ["riverswim", "--variant", "zzz"],
            "--variant accepts standard, uniform-reward (got 'zzz')",
        ),
    ],
)
def test_a_mistyped_choice_is_one_line_with_a_did_you_mean(runner, tmp_path, argv, line) -> None:
    result = runner.invoke(app, [*argv, "--seed", "1", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2, result.output
    assert result.stderr.strip().splitlines() == [f"orl {argv[0]}: error: {line}"]
    assert "Value error" not in result.stderr
    assert "is not one of" not in result.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_takes_config(runner, command: str) -> None:
    text = runner.invoke(app, [command, "--help"]).output
    assert "--config <file>" in text, command


def test_help_keeps_its_brackets_and_shows_no_bool_metavar(runner) -> None:
    result = runner.invoke(app, ["doublepole", "--help"])
    assert result.exit_code == 0
    assert 'pip install -e ".[dask]"' in " ".join(result.output.split())
    for command in COMMANDS:
        text = runner.invoke(app, [command, "--help"]).output
        assert "<bool>" not in text, command


@pytest.mark.slow
def test_shell_completion_is_offered_and_completes(tmp_path) -> None:
    help_text = run_orl("--help").stdout
    assert "--install-completion" in help_text
    assert "--show-completion" in help_text
    env = dict(os.environ, _ORL_COMPLETE="complete_bash", COMP_WORDS="orl gau", COMP_CWORD="1")
    import subprocess

    from orltest import orl_command

    done = subprocess.run(orl_command(), env=env, capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["gauss"]


@pytest.mark.slow
def test_a_drawn_seed_is_printed_so_the_run_can_be_repeated(tmp_path) -> None:
    done = run_orl(
        "gauss", "--dim", "2", "--samples", "200", "--no-plots", "--out", str(tmp_path / "g")
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("seed ")]
    assert len(lines) == 1
    seed = int(lines[0].split()[1].rstrip(","))
    assert f"pass --seed {seed} to repeat" in lines[0]
    from orltest import load_summary

    assert load_summary(tmp_path / "g")["seed"] == seed


@pytest.mark.slow
def test_a_given_seed_prints_no_seed_line(tmp_path) -> None:
    done = run_orl(
        "gauss",
        "--dim",
        "2",
        "--samples",
        "200",
        "--no-plots",
        "--seed",
        "4",
        "--out",
        str(tmp_path / "g"),
    )
    assert done.returncode == 0
    assert not any(line.startswith("seed ") for line in done.stderr.splitlines())


def test_gauss_reports_progress_over_its_samples() -> None:
    from orlcli.experiments.gauss import GaussConfig, run_gauss

    class Recorder:
        def __init__(self) -> None:
            self.total, self.done = 0, 0

        def start(self, description: str, total: int) -> None:
            self.total = total

        def advance(self, n: int = 1) -> None:
            self.done += n

        def note(self, text: str) -> None:
            pass

    progress = Recorder()
    run_gauss(GaussConfig(dim=3, samples=50_000, seed=1), progress=progress)
    assert progress.total == 50_000 * 3
    assert progress.done == progress.total


@pytest.mark.slow
def test_the_assignment_names_each_part_on_its_progress_bar() -> None:
    from orlcli.experiments.assignment import AssignmentConfig, run_assignment

    seen: list[str] = []

    class Recorder:
        def start(self, description: str, total: int) -> None:
            seen.append(description)

        def advance(self, n: int = 1) -> None:
            pass

        def note(self, text: str) -> None:
            pass

    run_assignment(AssignmentConfig(seed=1, quick=True), progress=Recorder())
    for part in ("part1_1-gauss", "part1_2-neuroevo", "part2-riverswim", "part3-shape"):
        assert any(d.startswith(f"{part}: ") for d in seen), seen
