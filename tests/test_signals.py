"""Signals to a real ``orl doublepole --workers 2``: what is kept, what is said, what is left.

SIGTERM (as ``kill`` sends it, to the main process) and SIGINT (as Ctrl-C sends it, to
the whole process group) end the run with 143 / 130 and one line naming the resume
command; the finished trials stay in ``trials.jsonl`` and ``--resume`` then finishes
with the CSVs of an uninterrupted run. After SIGKILL, which nothing can catch, the
worker processes and multiprocessing's resource tracker end on their own.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from orltest import load_summary, orl_command, run_orl

from orlcli.output.rundir import LOCK_NAME

#: Random search in a box too small to balance: each trial spends its whole budget
#: (about half a second), one task per trial.
SWEEP = [
    "doublepole",
    "--optimizer",
    "random",
    "--theta-max",
    "0.001",
    "--trials",
    "12",
    "--budget",
    "200000",
    "--seed",
    "3",
    "--workers",
    "2",
    "--no-plots",
    "-q",
]

pytestmark = pytest.mark.slow


def start(*args: str, group: bool = False) -> subprocess.Popen:
    """``orl`` in a process of its own; ``group``: also in a process group of its own."""
    return subprocess.Popen(
        [*orl_command(), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONHASHSEED="0"),
        start_new_session=group,
    )


def trial_lines(log: Path) -> list[str]:
    try:
        lines = log.read_text().splitlines()
    except OSError:
        return []
    return [line for line in lines if '"kind":"trial"' in line]


def wait_for(condition, process: subprocess.Popen, what: str, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f"orl ended before {what}"
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.05)


def children(pid: int) -> dict[int, str]:
    """The child processes of ``pid`` (``pgrep -P``), with their command lines."""
    found = subprocess.run(["pgrep", "-a", "-P", str(pid)], capture_output=True, text=True)
    return {int(line.split()[0]): line for line in found.stdout.splitlines()}


def running(pid: int) -> bool:
    """Alive and not a zombie (a container's init may never reap an orphan)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_until_gone(pids, timeout: float = 5.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [pid for pid in pids if running(pid)]
        if not alive:
            return []
        time.sleep(0.05)
    return [pid for pid in pids if running(pid)]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("signals") / "whole"
    result = run_orl(*SWEEP, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


@pytest.mark.parametrize(
    ("signum", "code", "how", "group"),
    [
        (signal.SIGTERM, 143, "terminated (SIGTERM)", False),
        (signal.SIGINT, 130, "interrupted", True),
    ],
    ids=["SIGTERM", "SIGINT"],
)
def test_a_signal_keeps_the_finished_trials_and_resume_finishes_the_run(
    uninterrupted: Path, tmp_path: Path, signum: int, code: int, how: str, group: bool
) -> None:
    out = tmp_path / "cut"
    log = out / "trials.jsonl"
    process = start(*SWEEP, "--out", str(out), group=group)
    try:
        wait_for(lambda: len(trial_lines(log)) >= 2, process, "two finished trials")
        workers = children(process.pid)
        if group:
            os.killpg(process.pid, signum)
        else:
            process.send_signal(signum)
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == code, stderr
    assert stderr.strip().splitlines() == [
        f"orl doublepole: {how}; finished work was kept; resume with: orl doublepole --resume {out}"
    ]
    assert "Process SpawnProcess" not in stderr and "Traceback" not in stderr
    assert wait_until_gone(workers) == []
    kept = trial_lines(log)
    assert len(kept) >= 2
    assert {p.name for p in out.iterdir()} - {LOCK_NAME} == {"trials.jsonl"}

    resumed = run_orl("doublepole", "--no-plots", "-q", "--workers", "2", "--resume", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert trial_lines(log)[: len(kept)] == kept  # the finished trials were not run again
    assert len(trial_lines(log)) == 12
    summary = load_summary(uninterrupted)
    csvs = [name for name in summary["files"] if name.endswith(".csv")]
    assert "trials.csv" in csvs
    for name in csvs:
        assert (out / name).read_bytes() == (uninterrupted / name).read_bytes(), name
    assert load_summary(out)["results"] == summary["results"]


def test_after_sigkill_the_workers_and_the_resource_tracker_exit(tmp_path: Path) -> None:
    # Two quick trials (a box where random search balances), then two of about half a
    # minute each: once the quick ones are logged, both workers are inside a long one.
    argv = ["doublepole", "--optimizer", "random", "--theta-max", "10,0.001", "--trials", "2"]
    argv += ["--budget", "1e7", "--seed", "3", "--workers", "2", "--no-plots", "-q"]
    log = tmp_path / "killed" / "trials.jsonl"
    # No pipes: a worker that outlived orl would hold them open, and reading them would hang.
    process = subprocess.Popen(
        [*orl_command(), *argv, "--out", str(log.parent)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ, PYTHONHASHSEED="0"),
    )
    try:
        wait_for(lambda: len(trial_lines(log)) >= 2, process, "the two quick trials")
        left = children(process.pid)
        workers = [pid for pid, line in left.items() if "spawn_main" in line]
        assert len(workers) == 2 and all(running(pid) for pid in workers), left
        assert any("resource_tracker" in line for line in left.values()), left
        process.kill()
        process.wait(timeout=10)
    finally:
        process.kill()
        process.wait()
    survivors = wait_until_gone(left, timeout=5.0)
    assert survivors == [], [left[pid] for pid in survivors]
