"""``--config FILE.toml`` on every command: defaults from the file, the command line wins,
one-line errors naming the file and the key, and the file's record in summary.json."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import time
from pathlib import Path

import pytest
import typer
from orltest import load_summary, orl_command

from orlcli.cli.app import app
from orlcli.cli.options import MAX_CONFIG_BYTES

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = sorted(typer.main.get_command(app).commands)
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))


def _file(tmp_path: Path, text: str, name: str = "orl.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_the_file_sets_defaults_and_summary_records_it(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, 'states = 4\nphi = "s/3"\nindex_base = 0\nplots = false\n')
    out = tmp_path / "run"
    result = runner.invoke(app, ["shape", "--config", str(config), "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["config"]["states"] == 4
    assert summary["config"]["phi"] == "s/3"
    assert summary["config"]["index_base"] == 0
    assert not any(name.endswith(".png") for name in summary["files"])  # plots = false
    assert summary["config_file"] == {
        "path": str(config),
        "sha256": hashlib.sha256(config.read_bytes()).hexdigest(),
        "set": {"states": 4, "phi": "s/3", "index-base": 0, "plots": False},
        "overridden": [],
    }
    assert load_summary(out) == summary
    # the other keys of summary.json are those of a run without --config
    assert list(summary)[:8] == [
        "command",
        "version",
        "config",
        "seed",
        "results",
        "files",
        "environment",
        "timing",
    ]
    assert summary["environment"]["argv"][:4] == ["orl", "shape", "--config", str(config)]


def test_the_command_line_overrides_the_file(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, "dim = 3\nsamples = 1e3\nseed = 7\n")
    out = tmp_path / "run"
    argv = ["gauss", "--config", str(config), "--dim", "2", "--no-plots", "--json"]
    result = runner.invoke(app, [*argv, "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["config"]["dim"] == 2  # typed
    assert summary["config"]["samples"] == 1000  # from the file, 1e3 as on the command line
    assert summary["seed"] == 7
    assert summary["config_file"]["set"] == {"samples": 1e3, "seed": 7}
    assert summary["config_file"]["overridden"] == ["dim"]


def test_a_run_without_config_has_no_config_file_key(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["shape", "--states", "4", "--no-plots", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "config_file" not in load_summary(out)


def test_arrays_are_comma_separated_lists(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, "dim = 2\nsamples = 1000\nm = [3]\nweights = [0.5, 1, 2]\n")
    out = tmp_path / "run"
    result = runner.invoke(
        app, ["gauss", "--config", str(config), "--no-plots", "--seed", "1", "--out", str(out)]
    )
    assert result.exit_code in (0, 1), result.output  # a Monte Carlo verdict, not bad input
    summary = load_summary(out)
    assert summary["config"]["m"] == [3]
    assert summary["config"]["weights"] == [0.5, 1.0, 2.0]  # --weights 0.5,1,2
    assert summary["config_file"]["set"]["weights"] == [0.5, 1, 2]


def test_an_array_repeats_a_repeatable_option(runner, tmp_path: Path) -> None:
    config = _file(
        tmp_path,
        'variant = ["standard", "uniform-reward"]\nstates = 3\nhorizon = 100\nruns = 1\n'
        "workers = 1\nplots = false\n",
    )
    out = tmp_path / "run"
    result = runner.invoke(app, ["riverswim", "--config", str(config), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert load_summary(out)["config"]["variants"] == ["standard", "uniform-reward"]


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_reads_a_config_file(runner, tmp_path: Path, command: str) -> None:
    config = _file(tmp_path, "not-an-option-of-any-command = 1\n")
    line = _one_error_line(runner.invoke(app, [command, "--config", str(config)]))
    assert line.startswith(f"orl {command}: error: --config {config}: unknown key ")
    assert list(tmp_path.iterdir()) == [config]  # nothing was run


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_the_example_files_are_valid(runner, path: Path) -> None:
    # --config is read first, so a bad key fails here; --help then runs nothing
    result = runner.invoke(app, [path.stem, "--config", str(path), "--help"])
    assert result.exit_code == 0, result.output


def test_an_unknown_key_is_one_line_with_a_did_you_mean(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, "stats = 4\n")
    line = _one_error_line(runner.invoke(app, ["shape", "--config", str(config)]))
    assert line == (
        f"orl shape: error: --config {config}: unknown key 'stats' "
        "(orl shape has no --stats; did you mean 'states'?)"
    )


def test_an_underscore_key_gets_a_did_you_mean_too(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, "test_episods = 4\n")
    line = _one_error_line(runner.invoke(app, ["neuroevo", "--config", str(config)]))
    assert "unknown key 'test_episods'" in line
    assert "did you mean 'test-episodes'?" in line


def test_a_key_of_another_command_points_to_help(runner, tmp_path: Path) -> None:
    config = _file(tmp_path, "sigma0 = 0.1\n")
    line = _one_error_line(runner.invoke(app, ["shape", "--config", str(config)]))
    assert "unknown key 'sigma0' (orl shape has no --sigma0; see orl shape --help)" in line


@pytest.mark.parametrize(
    ("command", "text", "needle"),
    [
        ("shape", 'states = "four"\n', "key 'states': 'four' is not a whole number"),
        ("shape", "states = true\n", "key 'states' accepts a whole number (got true)"),
        ("shape", "states = 4.5\n", "key 'states': 4.5 is not a whole number"),
        ("shape", 'gamma = "x"\n', "key 'gamma' accepts a number (got 'x')"),
        ("shape", "gamma = [0.5]\n", "key 'gamma' accepts a number (got [0.5])"),
        ("shape", 'learn = "yes"\n', "key 'learn' accepts true or false (got 'yes')"),
        ("shape", "plots = 1\n", "key 'plots' accepts true or false (got 1)"),
        ("shape", "phi = 1979-05-27\n", "key 'phi' accepts a string"),
        ("doublepole", "sigma0 = [true]\n", "key 'sigma0' accepts a string"),
        ("doublepole", "seed = 5e10\n", "key 'seed'"),
        ("landscape", "slice = [[2, [6]]]\n", "key 'slice' accepts an array"),
        ("neuroevo", "start = true\n", "key 'start' accepts one of random, fixed (got true)"),
        (
            "neuroevo",
            'start = "randm"\n',
            "key 'start' accepts random, fixed (got 'randm'; did you mean 'random'?)",
        ),
        (
            "doublepole",
            'optimizer = ["cma", "randm"]\n',
            "key 'optimizer' accepts cma, random, nac (got 'randm'; did you mean 'random'?)",
        ),
        (
            "riverswim",
            'variant = ["muddy"]\n',
            "key 'variant' accepts standard, uniform-reward (got 'muddy')",
        ),
    ],
)
def test_a_value_of_the_wrong_type_names_the_key(
    runner, tmp_path: Path, command: str, text: str, needle: str
) -> None:
    config = _file(tmp_path, text)
    out = tmp_path / "never"
    line = _one_error_line(
        runner.invoke(app, [command, "--config", str(config), "--seed", "1", "--out", str(out)])
    )
    assert line.startswith(f"orl {command}: error: --config {config}: "), line
    assert needle in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[shape]\nstates = 4\n", "'shape' is a table; the keys of a config file are orl shape's"),
        ("states = 4\nstates = 5\n", "not valid TOML: Cannot overwrite a value"),
        ("states =\n", "not valid TOML: "),
        ("states = " + "9" * 5000 + "\n", "not valid TOML"),
        ("a = " + "[" * 50_000 + "]" * 50_000 + "\n", "not valid TOML"),
        ("index-base = 0\nindex_base = 1\n", "key 'index_base' repeats --index-base"),
        ('config = "other.toml"\n', "key 'config': --config is not set by a config file"),
    ],
    ids=["table", "duplicate", "syntax", "huge-integer", "deep", "two-spellings", "config"],
)
def test_a_malformed_file_is_one_line(runner, tmp_path: Path, text: str, needle: str) -> None:
    config = _file(tmp_path, text)
    line = _one_error_line(runner.invoke(app, ["shape", "--config", str(config)]))
    assert line.startswith(f"orl shape: error: --config {config}: "), line
    assert needle in line


def test_a_file_that_is_not_utf8_is_refused(runner, tmp_path: Path) -> None:
    config = tmp_path / "latin1.toml"
    config.write_bytes('phi = "é"\n'.encode("latin-1"))
    line = _one_error_line(runner.invoke(app, ["shape", "--config", str(config)]))
    assert "not UTF-8" in line


@pytest.mark.parametrize("what", ["directory", "missing", "too-large", "dev-zero", "fifo"])
def test_only_a_regular_file_of_bounded_size_is_read(runner, tmp_path: Path, what: str) -> None:
    path = {
        "directory": tmp_path,
        "missing": tmp_path / "missing.toml",
        "too-large": tmp_path / "large.toml",
        "dev-zero": Path("/dev/zero"),
        "fifo": tmp_path / "fifo.toml",
    }[what]
    if what == "too-large":
        path.write_text("# " + "x" * MAX_CONFIG_BYTES + "\nstates = 4\n")
    if what == "fifo":
        os.mkfifo(path)  # opening it to read would wait for a writer
    started = time.monotonic()
    line = _one_error_line(runner.invoke(app, ["shape", "--config", str(path)]))
    assert time.monotonic() - started < 10
    assert line.startswith("orl shape: error: --config accepts a TOML file of at most 1 MiB")
    assert str(path) in line


@pytest.mark.slow
def test_dev_zero_and_a_directory_fail_fast_as_a_real_process(tmp_path: Path) -> None:
    for path in ("/dev/zero", str(tmp_path)):
        done = subprocess.run(
            [*orl_command(), "gauss", "--config", path],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1
        assert "--config" in done.stderr


def test_a_config_value_that_differs_from_the_interrupted_run_is_refused(
    runner, tmp_path: Path
) -> None:
    config = _file(tmp_path, "states = 3\nhorizon = 100\nruns = 2\nworkers = 1\nplots = false\n")
    out = tmp_path / "run"
    argv = ["riverswim", "--config", str(config), "--seed", "1", "--out", str(out)]
    assert runner.invoke(app, argv).exit_code == 0
    # the recorded command line names the file: --resume alone reads it again
    again = runner.invoke(app, ["riverswim", "--resume", str(out), "--force"])
    assert again.exit_code == 0, again.output
    other = _file(tmp_path, "runs = 3\n", "other.toml")
    result = runner.invoke(app, ["riverswim", "--config", str(other), "--resume", str(out)])
    line = _one_error_line(result)
    assert "--runs 3 (the run used 2)" in line


def test_a_config_file_with_evaluate_sets_only_defaults(runner, tmp_path: Path) -> None:
    # the file's training options are defaults, not options typed beside --evaluate
    config = _file(tmp_path, "trials = 3\nbudget = 100\n")
    policy = tmp_path / "missing.json"
    result = runner.invoke(
        app, ["neuroevo", "--config", str(config), "--evaluate", str(policy), "--seed", "1"]
    )
    assert result.exit_code == 2
    assert "--evaluate" in result.stderr
    assert "trains nothing" not in result.stderr
