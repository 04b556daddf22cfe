"""One exit code per outcome, so a script can tell them apart (the table of docs/cli.md).

0 success; 1 a failed check or a failed run (``RunError``); 2 bad input; 70 an internal
error (a bug), whose traceback ``ORL_DEBUG=1`` shows; 130 SIGINT; 143 SIGTERM. Each case
runs ``orl gauss`` (quick) with its engine replaced where the outcome must be forced.
"""

from __future__ import annotations

import dataclasses
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from orlcli.cli.app import app

GAUSS = ["gauss", "--dim", "3", "--samples", "2000", "--seed", "1", "--no-plots", "-q"]


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


def replace_engine(monkeypatch: pytest.MonkeyPatch, run) -> None:
    import orlcli.experiments.gauss as engine

    monkeypatch.setattr(engine, "run_gauss", run)


def test_0_when_every_claim_holds(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, [*GAUSS, "--out", str(tmp_path / "ok")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "ok" / "summary.json").exists()


def test_1_when_a_check_fails(runner, tmp_path: Path, monkeypatch) -> None:
    import orlcli.experiments.gauss as engine

    real = engine.run_gauss

    def one_claim_fails(config, **options):
        result = real(config, **options)
        failed = dataclasses.replace(result.claims[0], passed=False)
        return dataclasses.replace(result, claims=[failed, *result.claims[1:]])

    replace_engine(monkeypatch, one_claim_fails)
    out = tmp_path / "failed"
    result = runner.invoke(app, [*GAUSS, "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert (out / "summary.json").exists()  # a failed check is still a finished run


def test_1_when_the_run_fails(runner, tmp_path: Path, monkeypatch) -> None:
    from orlcli.errors import RunError

    def diverges(config, **options):
        raise RunError("the covariance estimate diverged")

    replace_engine(monkeypatch, diverges)
    out = tmp_path / "diverged"
    result = runner.invoke(app, [*GAUSS, "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert one_line(result.stderr) == "orl gauss: error: the covariance estimate diverged"
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--dim", "0"], "--dim"),
        (["--samples", "1.5"], "--samples"),
        (["--out", ""], "--out"),
        (["--out", "x" * 256], "--out"),
        (["--no-such-option"], "--no-such-option"),
    ],
)
def test_2_for_bad_input(runner, tmp_path: Path, monkeypatch, argv, option) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, [*GAUSS, *argv])
    assert result.exit_code == 2, result.output
    assert option in one_line(result.stderr)
    assert list(tmp_path.iterdir()) == []


def test_70_for_an_internal_error_and_orl_debug_shows_its_traceback(
    runner, tmp_path: Path, monkeypatch
) -> None:
    def bug(config, **options):
        return 1 / 0

    replace_engine(monkeypatch, bug)
    monkeypatch.delenv("ORL_DEBUG", raising=False)
    out = tmp_path / "bug"
    result = runner.invoke(app, [*GAUSS, "--out", str(out)])
    assert result.exit_code == 70, result.output
    line = one_line(result.stderr)
    assert line.startswith("orl gauss: error: internal error: ZeroDivisionError")
    assert "ORL_DEBUG=1" in line
    assert not out.exists()

    monkeypatch.setenv("ORL_DEBUG", "1")
    result = runner.invoke(app, [*GAUSS, "--out", str(out)])
    assert result.exit_code == 70, result.output
    assert "Traceback (most recent call last)" in result.stderr
    assert "return 1 / 0" in result.stderr  # the line of the bug
    assert result.stderr.strip().splitlines()[-1].startswith("orl gauss: error: internal error")


def test_130_for_an_interruption(runner, tmp_path: Path, monkeypatch) -> None:
    def interrupted(config, **options):
        raise KeyboardInterrupt

    replace_engine(monkeypatch, interrupted)
    result = runner.invoke(app, [*GAUSS, "--out", str(tmp_path / "cut")])
    assert result.exit_code == 130, result.output
    assert one_line(result.stderr) == "orl gauss: interrupted; finished work was kept"


def test_143_for_sigterm(runner, tmp_path: Path, monkeypatch) -> None:
    from orlcli.cli.app import Terminated

    def terminated(config, **options):
        raise Terminated  # what the SIGTERM handler raises in the main thread

    replace_engine(monkeypatch, terminated)
    result = runner.invoke(app, [*GAUSS, "--out", str(tmp_path / "cut")])
    assert result.exit_code == 143, result.output
    assert one_line(result.stderr) == "orl gauss: terminated (SIGTERM); finished work was kept"


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_real_signal_gives_its_exit_code(tmp_path: Path, signum: int, code: int) -> None:
    # The engine signals its own process, so no timing is involved.
    program = (
        "import os, orlcli.experiments.gauss as g\n"
        f"g.run_gauss = lambda config, **options: os.kill(os.getpid(), {int(signum)})\n"
        "from orlcli.cli.app import main\n"
        "main()\n"
    )
    out = tmp_path / "cut"
    done = subprocess.run(
        [sys.executable, "-c", program, *GAUSS, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


# ----------------------------------------------------------------------------- --resume input


def _deep(depth: int) -> str:
    return "[" * depth + "]" * depth


RESUME_LOGS = {
    "not UTF-8": b'{"kind":"header","command":"doublepole","seed":1}\n\xff\xfe\xfa\n',
    "nested 100k deep": (_deep(100_000) + "\n").encode(),
    "a header nested 100k deep": (
        '{"kind":"header","command":"doublepole","seed":1,"config":' + _deep(100_000) + "}\n"
    ).encode(),
}


@pytest.mark.parametrize("content", list(RESUME_LOGS.values()), ids=list(RESUME_LOGS))
def test_2_for_a_resume_log_that_cannot_be_read(runner, tmp_path: Path, content: bytes) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "trials.jsonl").write_bytes(content)
    result = runner.invoke(app, ["doublepole", "-q", "--resume", str(run)])
    assert result.exit_code == 2, result.output
    assert "--resume" in one_line(result.stderr)
    assert sorted(p.name for p in run.iterdir()) == ["trials.jsonl"]
    assert (run / "trials.jsonl").read_bytes() == content


@pytest.mark.parametrize("kind", ["a directory", "a FIFO"])
def test_2_for_a_resume_log_that_is_not_a_file(runner, tmp_path: Path, kind: str) -> None:
    import os

    run = tmp_path / "run"
    run.mkdir()
    if kind == "a directory":
        (run / "trials.jsonl").mkdir()
    else:
        os.mkfifo(run / "trials.jsonl")  # reading it would block forever
    result = runner.invoke(app, ["doublepole", "-q", "--resume", str(run)])
    assert result.exit_code == 2, result.output
    assert "--resume" in one_line(result.stderr)
    assert sorted(p.name for p in run.iterdir()) == ["trials.jsonl"]
