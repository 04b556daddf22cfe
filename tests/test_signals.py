"""Signals to a real ``orl``: what is kept, what is said, what is left.

SIGTERM (as ``kill`` sends it, to the main process) and SIGINT (as Ctrl-C sends it, to
the whole process group) end the run with 143 / 130 and one line naming the resume
command; the finished trials stay in ``trials.jsonl`` and ``--resume`` then finishes
with the CSVs of an uninterrupted run. After SIGKILL, which nothing can catch, the
worker processes and multiprocessing's resource tracker end on their own.

SIGTERM ends a run that way whatever it is computing: at 20 random moments of an
``orl riverswim`` and of an ``orl doublepole`` run, also while a numba-compiled kernel
returns its result (raising there used to crash the process with SIGSEGV).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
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
    assert "Process SpawnProcess" not in stderr
    assert "Traceback" not in stderr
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
        assert len(workers) == 2, left
        assert all(running(pid) for pid in workers), left
        assert any("resource_tracker" in line for line in left.values()), left
        process.kill()
        process.wait(timeout=10)
    finally:
        process.kill()
        process.wait()
    survivors = wait_until_gone(left, timeout=5.0)
    assert survivors == [], [left[pid] for pid in survivors]


# ----------------------------------------------------------------------------- any moment

#: A numba kernel returning a NamedTuple, called in a loop, SIGTERM at random moments: the
#: handler used to raise inside numba's callback as it boxed the result (a segfault).
KERNEL_LOOP = textwrap.dedent(
    """
    import os, random, signal, threading
    from typing import NamedTuple
    from numba import njit
    from orlcli.cli.app import Terminated, on_signal

    class State(NamedTuple):
        t: int
        x: float

    @njit
    def step(state, n):
        x = state.x
        for _ in range(n):
            x = 0.5 * x + 1.0
        return State(state.t + 1, x)

    signal.signal(signal.SIGTERM, on_signal)
    step(State(0, 0.0), 1)
    rng = random.Random(5)
    caught = 0
    for _ in range(200):
        timer = threading.Timer(rng.uniform(0.001, 0.01), os.kill, (os.getpid(), signal.SIGTERM))
        state = State(0, 0.0)
        try:
            timer.start()
            while True:
                state = step(state, 20000)
        except Terminated:
            caught += 1
        timer.join()
    print(caught)
    """
)


def test_sigterm_while_a_compiled_kernel_returns_its_result_raises_terminated() -> None:
    done = subprocess.run(
        [sys.executable, "-c", KERNEL_LOOP], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    assert done.stdout.split() == ["200"]


#: Runs of a few seconds: CE-OPO runs (a compiled chunk loop in this process, returning a
#: NamedTuple per chunk), random search and eNAC trials, in this process or in two workers.
RIVERSWIM = ["riverswim", "--runs", "3", "--horizon", "1e6", "--workers", "1", "--seed", "1"]
DOUBLEPOLE = ["doublepole", "--optimizer", "random,nac", "--theta-max", "0.001"]
DOUBLEPOLE += ["--alpha", "0.01", "--nac-sigma", "1", "--trials", "3", "--budget", "50000"]
DOUBLEPOLE += ["--seed", "3"]
#: (extra options, SIGTERM to the whole process group as Slurm sends it) by turns.
DOUBLEPOLE_WAYS = [
    (["--workers", "1"], False),
    (["--workers", "2"], False),
    (["--workers", "2"], True),
]
MOMENTS = 20


def computing_time(argv: list[str], out: Path) -> tuple[float, int]:
    """Seconds from the trial log's creation to its last trial, in an uninterrupted run;
    and the number of trials."""
    log = out / "trials.jsonl"
    process = start(*argv, "-q", "--out", str(out))
    try:
        wait_for(log.exists, process, "the trial log", timeout=60)
        begun = time.monotonic()
        lines = 0
        while process.poll() is None:
            if len(trial_lines(log)) > lines:
                lines, last = len(trial_lines(log)), time.monotonic()
            time.sleep(0.02)
        _, stderr = process.communicate()
    finally:
        process.kill()
    assert process.returncode == 0, stderr
    return last - begun, len(trial_lines(log))


def terminate_at(argv: list[str], out: Path, moment: float, group: bool, trials: int) -> str:
    """SIGTERM ``moment`` seconds after the trial log appears, while trials still run:
    what went wrong, or "" when nothing did."""
    for attempt in range(4):
        target = out / f"attempt-{attempt}"
        log = target / "trials.jsonl"
        process = start(*argv, "-q", "--out", str(target), group=group)
        try:
            wait_for(log.exists, process, "the trial log", timeout=60)
            time.sleep(moment)
            if process.poll() is not None or len(trial_lines(log)) == trials:
                moment /= 2  # no trial left to interrupt (a faster run): an earlier moment
                continue
            workers = children(process.pid)
            if group:
                os.killpg(process.pid, signal.SIGTERM)
            else:
                process.send_signal(signal.SIGTERM)
            _, stderr = process.communicate(timeout=60)
        finally:
            process.kill()
            process.communicate()
        command = argv[0]
        expected = [
            f"orl {command}: terminated (SIGTERM); finished work was kept; "
            f"resume with: orl {command} --resume {target}"
        ]
        left = wait_until_gone(workers)
        if process.returncode != 143 or stderr.strip().splitlines() != expected or left:
            return f"at {moment:.2f} s: exit {process.returncode}, workers left {left}: {stderr}"
        return ""
    return f"at {moment:.2f} s: the trials kept finishing before the signal"


def test_sigterm_at_any_moment_ends_with_143_and_the_resume_hint(tmp_path: Path) -> None:
    runs = [("riverswim", RIVERSWIM, False)] * MOMENTS  # (name, argv, SIGTERM to the group)
    for k in range(MOMENTS):
        extra, group = DOUBLEPOLE_WAYS[k % len(DOUBLEPOLE_WAYS)]
        runs.append(("doublepole", [*DOUBLEPOLE, *extra], group))
    distinct = list({tuple(argv) for _, argv, _ in runs})
    rng = random.Random(2025)
    with ThreadPoolExecutor(2) as pool:  # two runs at a time: one core each, mostly
        whole = [(list(argv), tmp_path / f"whole-{i}") for i, argv in enumerate(distinct)]
        timed = dict(zip(distinct, pool.map(lambda a: computing_time(*a), whole), strict=True))
        jobs = []
        for i, (name, argv, group) in enumerate(runs):
            # One moment in each twentieth of the trials' time, up to 85% of it: the
            # compiled kernels load, trials start and end, results are logged.
            length, trials = timed[tuple(argv)]
            k = i % MOMENTS
            moment = (k + rng.random()) / MOMENTS * 0.85 * length
            jobs.append((argv, tmp_path / f"{name}-{k}", moment, group, trials))
        outcomes = list(pool.map(lambda job: terminate_at(*job), jobs))
    failures = [f"{job[0][0]} {why}" for job, why in zip(jobs, outcomes, strict=True) if why]
    assert failures == [], "\n".join(failures)
