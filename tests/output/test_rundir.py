"""The run directory: one run at a time, outputs committed only when the run succeeds.

Every test checks a directory before and after a run that fails, is interrupted or is
refused: apart from the lock file (and a sweep's trial log, written in place so that
``--resume`` finds it), nothing changes, byte for byte.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from pathlib import Path

import pytest
from orltest import load_summary, orl_command

from orlcli.cli.app import app
from orlcli.errors import ConfigError
from orlcli.output.rundir import LOCK_NAME, STAGING_NAME, RunDir, default_run_dir

#: A quick gauss run (about a second without figures).
GAUSS = ["gauss", "--dim", "3", "--samples", "2000"]
#: A quick doublepole sweep: 40 random-search trials.
QUICK = [
    "doublepole",
    "--optimizer",
    "random",
    "--theta-max",
    "10",
    "--trials",
    "40",
    "--budget",
    "300",
    "--workers",
    "1",
    "--no-plots",
]
#: A doublepole sweep that runs for several seconds: random search in a box too small to
#: balance, so every trial spends its whole budget.
SLOW = [
    "doublepole",
    "--optimizer",
    "random",
    "--theta-max",
    "0.001",
    "--trials",
    "3",
    "--budget",
    "1e6",
    "--workers",
    "1",
    "--no-plots",
    "-q",
]


def snapshot(directory: Path) -> dict[str, bytes | None]:
    """Every entry under ``directory`` but the lock file: file bytes, None for a directory."""
    entries: dict[str, bytes | None] = {}
    for path in sorted(directory.rglob("*")):
        relative = path.relative_to(directory).as_posix()
        if relative == LOCK_NAME:
            continue
        entries[relative] = None if path.is_dir() else path.read_bytes()
    return entries


def visible(directory: Path) -> set[str]:
    return {p.name for p in directory.iterdir()} - {LOCK_NAME}


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


# ----------------------------------------------------------------------------- the lock


def test_a_second_run_dir_on_a_locked_directory_names_the_holder(tmp_path: Path) -> None:
    first = RunDir(tmp_path / "run")
    first.open("gauss")
    try:
        assert (
            f"in use by orl gauss (pid {os.getpid()})" in (tmp_path / "run" / LOCK_NAME).read_text()
        )
        with pytest.raises(ConfigError) as info:
            RunDir(tmp_path / "run").open("doublepole", force=True)
        assert info.value.option == "--out"
        assert f"in use by orl gauss (pid {os.getpid()})" in info.value.message()
    finally:
        first.abandon()
        first.close()
    assert not (tmp_path / "run").exists()  # created by the run, left empty: gone


def test_the_lock_file_goes_once_released(tmp_path: Path) -> None:
    run = RunDir(tmp_path)
    run.open("gauss")
    run.abandon()
    run.close()
    assert not (tmp_path / LOCK_NAME).exists()
    again = RunDir(tmp_path)
    again.open("gauss")  # free again
    again.abandon()
    again.close()


def test_a_lock_file_removed_under_a_run_is_taken_again(tmp_path: Path, monkeypatch) -> None:
    """A run that opened the lock file just before its holder removed it locks the new one."""
    import orlcli.output.rundir as rundir

    first = RunDir(tmp_path)
    first.open("gauss")
    # opened while the first run holds it; the second run takes the handle over and closes it
    stale = open(tmp_path / LOCK_NAME, "a+")  # noqa: SIM115
    first.abandon()
    first.close()  # removes the file the stale handle still points to
    opened = []
    real_open = open

    def open_once_stale(path, *args, **kwargs):
        if Path(path).name == LOCK_NAME and not opened:
            opened.append(path)
            return stale
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(rundir, "open", open_once_stale, raising=False)
    second = RunDir(tmp_path)
    second.open("shape")
    try:
        assert (tmp_path / LOCK_NAME).exists()
        assert opened
        assert "orl shape" in (tmp_path / LOCK_NAME).read_text()
    finally:
        second.abandon()
        second.close()


@pytest.mark.slow
def test_a_second_run_into_a_busy_out_exits_2_naming_the_holder(runner, tmp_path: Path) -> None:
    out = tmp_path / "busy"
    first = subprocess.Popen(
        [*orl_command(), *SLOW, "--seed", "1", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lock = out / LOCK_NAME
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and first.poll() is None:
            if lock.exists() and "pid" in lock.read_text():
                break
            time.sleep(0.05)
        assert first.poll() is None, "the first run ended before the test could start"
        second = runner.invoke(app, [*QUICK, "--seed", "2", "--force", "--out", str(out)])
        assert second.exit_code == 2, second.output
        line = one_line(second.stderr)
        assert "--out" in line
        assert f"in use by orl doublepole (pid {first.pid})" in line
        _, err = first.communicate(timeout=120)
    finally:
        first.kill()
    assert first.returncode == 0, err
    summary = load_summary(out)
    assert summary["seed"] == 1  # the first run's files, and only those
    assert visible(out) == set(summary["files"])


# ----------------------------------------------------------------------------- default names


def test_default_run_dirs_in_the_same_second_are_distinct(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(time, "strftime", lambda *_args: "20250101-120000")
    made: list[Path] = []

    def make() -> None:
        made.append(default_run_dir("gauss", tmp_path / "runs"))

    threads = [threading.Thread(target=make) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    names = sorted(p.name for p in made)
    assert len(set(names)) == 8
    assert "gauss-20250101-120000" in names
    assert "gauss-20250101-120000-2" in names
    assert all(p.is_dir() for p in made)


def test_two_runs_in_the_same_second_get_their_own_default_dirs(
    runner, tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setattr(time, "strftime", lambda *_args: "20250101-120000")
    monkeypatch.chdir(tmp_path)
    for seed in ("1", "2"):
        result = runner.invoke(app, [*GAUSS, "--no-plots", "-q", "--seed", seed])
        assert result.exit_code == 0, result.output
    first, second = (
        tmp_path / "runs/gauss-20250101-120000",
        tmp_path / "runs/gauss-20250101-120000-2",
    )
    assert load_summary(first)["seed"] == 1
    assert load_summary(second)["seed"] == 2


def test_a_failed_run_leaves_no_default_dir(runner, tmp_path: Path, monkeypatch) -> None:
    import orlcli.experiments.gauss as engine
    from orlcli.errors import RunError

    def failing(config, **options):
        raise RunError("the samples diverged")

    monkeypatch.setattr(engine, "run_gauss", failing)
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, [*GAUSS, "-q", "--seed", "1"])
    assert result.exit_code == 1
    assert one_line(result.stderr) == "orl gauss: error: the samples diverged"
    assert list((tmp_path / "runs").glob("gauss-*")) == []


# ----------------------------------------------------------------------------- failed runs


@pytest.fixture(scope="module")
def gauss_run(tmp_path_factory) -> Path:
    """A finished gauss run with its figures, to copy (it is never changed)."""
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("gauss") / "run"
    result = CliRunner().invoke(app, [*GAUSS, "-q", "--seed", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert any(name.endswith(".png") for name in load_summary(out)["files"])
    return out


def copy_of(run: Path, tmp_path: Path) -> Path:
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    return copy


def test_a_directory_in_the_way_changes_nothing(gauss_run: Path, runner, tmp_path: Path) -> None:
    # A file of the new run cannot be written: its name is taken by a directory.
    out = copy_of(gauss_run, tmp_path)
    (out / "covariance_zw.csv").unlink()
    (out / "covariance_zw.csv").mkdir()
    (out / "covariance_zw.csv" / "mine.txt").write_text("a user's file\n")
    before = snapshot(out)
    argv = [*GAUSS, "-q", "--seed", "2", "--no-plots", "--force", "--out", str(out)]
    result = runner.invoke(app, argv)
    assert result.exit_code == 1, result.output
    line = one_line(result.stderr)
    assert "covariance_zw.csv" in line
    assert "nothing was changed" in line
    assert "Traceback" not in result.output
    assert snapshot(out) == before  # byte for byte, and nothing new
    assert not (out / STAGING_NAME).exists()


def test_force_removes_the_last_runs_files_and_keeps_the_users(
    gauss_run: Path, runner, tmp_path: Path
) -> None:
    out = copy_of(gauss_run, tmp_path)
    old_files = set(load_summary(out)["files"])
    (out / "notes.txt").write_text("my notes\n")
    (out / "mine").mkdir()
    (out / "mine" / "figure.png").write_bytes(b"not orl's")
    result = runner.invoke(
        app, [*GAUSS, "-q", "--seed", "2", "--no-plots", "--force", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    new_files = set(load_summary(out)["files"])
    assert not any(name.endswith(".png") for name in new_files)
    assert {name for name in old_files - new_files if (out / name).exists()} == set()
    assert visible(out) == new_files | {"notes.txt", "mine"}
    assert (out / "notes.txt").read_text() == "my notes\n"
    assert (out / "mine" / "figure.png").read_bytes() == b"not orl's"
    assert not (out / STAGING_NAME).exists()


def test_force_removes_nothing_outside_the_directory(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me\n")
    listed = ["../victim.txt", str(victim), "", ".", 7]
    (out / "summary.json").write_text(json.dumps({"files": listed}))
    result = runner.invoke(
        app, [*GAUSS, "-q", "--seed", "2", "--no-plots", "--force", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert victim.read_text() == "keep me\n"


def test_an_interrupted_write_leaves_the_directory_as_it_was(
    gauss_run: Path, runner, tmp_path: Path, monkeypatch
) -> None:
    # The CSVs are written, then the figures are interrupted: nothing reaches the directory.
    import orlcli.output.figures_gauss as figures_gauss

    def interrupted(_result):
        raise KeyboardInterrupt

    monkeypatch.setattr(figures_gauss, "figures", interrupted)
    out = copy_of(gauss_run, tmp_path)
    before = snapshot(out)
    result = runner.invoke(app, [*GAUSS, "-q", "--seed", "2", "--force", "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert "interrupted" in one_line(result.stderr)
    assert "resume" not in result.stderr
    assert snapshot(out) == before
    fresh = tmp_path / "fresh"
    result = runner.invoke(app, [*GAUSS, "-q", "--seed", "2", "--out", str(fresh)])
    assert result.exit_code == 130
    assert not fresh.exists()  # a new directory with nothing finished goes again


def test_an_interrupted_sweep_changes_only_its_trial_log_and_resumes(
    runner, tmp_path: Path, monkeypatch
) -> None:
    import orlcli.experiments.doublepole as engine

    reference = tmp_path / "reference"
    result = runner.invoke(app, [*QUICK, "-q", "--seed", "2", "--out", str(reference)])
    assert result.exit_code == 0, result.output
    out = tmp_path / "run"
    result = runner.invoke(app, [*QUICK, "-q", "--seed", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    (out / "notes.txt").write_text("my notes\n")
    before = snapshot(out)

    real = engine.run_trial
    calls: list[int] = []

    def interrupted_after_three(spec):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(1)
        return real(spec)

    monkeypatch.setattr(engine, "run_trial", interrupted_after_three)
    result = runner.invoke(app, [*QUICK, "-q", "--seed", "2", "--force", "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert one_line(result.stderr).endswith(f"resume with: orl doublepole --resume {out}")
    after = snapshot(out)
    log = after.pop("trials.jsonl")
    assert after == {k: v for k, v in before.items() if k != "trials.jsonl"}
    assert log is not None
    lines = log.decode().splitlines()
    assert json.loads(lines[0])["seed"] == 2
    assert len(lines) == 1 + 3

    monkeypatch.setattr(engine, "run_trial", real)
    result = runner.invoke(
        app, ["doublepole", "-q", "--no-plots", "--workers", "1", "--resume", str(out)]
    )
    assert result.exit_code == 0, result.output
    csvs = [name for name in load_summary(reference)["files"] if name.endswith(".csv")]
    assert "trials.csv" in csvs
    for name in csvs:
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    assert (out / "notes.txt").read_text() == "my notes\n"
    assert load_summary(out)["seed"] == 2
