"""``--render`` of both replay modes: the destination is checked before anything runs.

``orl neuroevo --evaluate FILE --render OUT`` and ``orl doublepole --replay THETA --render
OUT`` refuse (exit 2, one line naming ``--render``) a file they could not write, before the
re-test or the episode runs; an ffmpeg that fails while encoding is a run error (exit 1).
"""

from __future__ import annotations

import json
import os
import stat
import time
from pathlib import Path

import numpy as np
import pytest

from orlcli.cli.app import app
from orlcli.output import animation as an
from orlcli.policies.layout import policy_document

BALANCER = np.zeros(25)
BALANCER[0:4] = (0.05, 0.2, 1.0, 0.3)
BALANCER[20] = 1.0
MODES = ("evaluate", "replay")


@pytest.fixture
def nothing_runs(monkeypatch) -> None:
    """Make the engines of both modes fail loudly, should the check let them run."""
    import orlcli.experiments.neuroevo as neuroevo
    import orlcli.experiments.replay as replay

    def ran(*args, **kwargs):
        raise AssertionError("the run started although --render was refused")

    for module, name in (
        (neuroevo, "retest_policy"),
        (replay, "replay_policy"),
        (replay, "replay_linear"),
    ):
        monkeypatch.setattr(module, name, ran)


def argv_of(mode: str, tmp_path: Path, render: Path | str) -> list[str]:
    out = ["--out", str(tmp_path / "run"), "--seed", "1"]
    if mode == "evaluate":
        policy = tmp_path / "p.json"
        policy.write_text(json.dumps(policy_document(list(BALANCER), False, 7)))
        return ["neuroevo", "--evaluate", str(policy), "--render", str(render), *out]
    return ["doublepole", "--replay", "theta*", "--render", str(render), *out]


def assert_refused(runner, argv: list[str], needle: str, tmp_path: Path) -> str:
    started = time.monotonic()
    result = runner.invoke(app, argv)
    assert result.exit_code == 2, (argv, result.output)
    assert time.monotonic() - started < 10  # nothing ran: a 1000-frame GIF takes longer
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1, line
    assert "--render accepts" in line, line
    assert needle in line, line
    assert not (tmp_path / "run").exists()
    return line


@pytest.mark.parametrize("mode", MODES)
def test_render_under_a_regular_file_exits_2_before_the_run(
    runner, tmp_path: Path, mode: str, nothing_runs
) -> None:
    regular = tmp_path / "FILE"
    regular.write_text("a policy, say")
    for render in (regular / "x.gif", regular / "sub" / "x.gif"):
        line = assert_refused(runner, argv_of(mode, tmp_path, render), "not a directory", tmp_path)
        assert ".gif or .mp4" in line
        assert str(render) in line
    assert regular.read_text() == "a policy, say"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
@pytest.mark.parametrize("mode", MODES)
def test_render_into_proc_exits_2_before_the_run(
    runner, tmp_path: Path, mode: str, nothing_runs
) -> None:
    assert_refused(runner, argv_of(mode, tmp_path, "/proc/x.gif"), "can write (/proc:", tmp_path)


@pytest.mark.parametrize("mode", MODES)
def test_render_into_a_read_only_directory_exits_2_before_the_run(
    runner, tmp_path: Path, monkeypatch, mode: str, nothing_runs
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path, how, **kwargs):  # a read-only directory, as a user who is not root sees it
        if Path(path) == locked and how & os.W_OK:
            return False
        return real_access(path, how, **kwargs)

    monkeypatch.setattr(an.os, "access", access)
    needle = f"can write ({locked}: Permission denied)"
    assert_refused(runner, argv_of(mode, tmp_path, locked / "x.gif"), needle, tmp_path)
    assert list(locked.iterdir()) == []


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes read-only directories"
)
@pytest.mark.parametrize("mode", MODES)
def test_render_into_a_chmod_read_only_directory_exits_2(
    runner, tmp_path: Path, mode: str, nothing_runs
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert_refused(runner, argv_of(mode, tmp_path, locked / "x.gif"), "can write", tmp_path)
    finally:
        locked.chmod(0o755)


@pytest.mark.parametrize("mode", MODES)
def test_render_suffix_and_directory_targets_exit_2_before_the_run(
    runner, tmp_path: Path, mode: str, nothing_runs
) -> None:
    (tmp_path / "dir.gif").mkdir()
    for render, needle in (
        (tmp_path / "x.txt", "a file name ending in .gif or .mp4"),
        (tmp_path / "x", "a file name ending in .gif or .mp4"),
        (tmp_path / "dir.gif", "not a directory"),
    ):
        assert_refused(runner, argv_of(mode, tmp_path, render), needle, tmp_path)


@pytest.mark.parametrize("mode", MODES)
def test_render_into_a_directory_to_be_made_is_accepted(runner, tmp_path: Path, mode: str) -> None:
    gif = tmp_path / "new" / "deeper" / "x.gif"
    argv = [*argv_of(mode, tmp_path, gif), "--max-frames", "3", "--quiet", "--no-plots"]
    if mode == "evaluate":
        argv += ["--test-episodes", "2"]
    result = runner.invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert gif.read_bytes().startswith(b"GIF89a")
    assert sorted(p.name for p in gif.parent.iterdir()) == ["x.gif"]  # no probe file left


def fake_ffmpeg(directory: Path, body: str, monkeypatch) -> None:
    script = directory / "bin" / "ffmpeg"
    script.parent.mkdir()
    script.write_text(f"#!/bin/sh\nfor out; do :; done\n{body}\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{script.parent}{os.pathsep}{os.environ['PATH']}")


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("exec sleep 1000", "did not finish encoding 3 frames in 0.5 s"),
        ("cat > /dev/null; exit 0", "exited 0 but wrote no file"),
        ('cat > /dev/null; echo junk > "$out"', "exited 0 but wrote not an MP4"),
    ],
    ids=["hangs", "writes-nothing", "writes-junk"],
)
@pytest.mark.parametrize("mode", MODES)
def test_a_failing_ffmpeg_exits_1_in_one_line(
    runner, tmp_path: Path, monkeypatch, mode: str, body: str, needle: str
) -> None:
    fake_ffmpeg(tmp_path, body, monkeypatch)
    monkeypatch.setattr(an, "FFMPEG_MIN_SECONDS", 0.5)
    monkeypatch.setattr(an, "FFMPEG_MAX_SECONDS", 0.5)
    mp4 = tmp_path / "x.mp4"
    argv = [*argv_of(mode, tmp_path, mp4), "--max-frames", "3", "--no-plots"]
    if mode == "evaluate":
        argv += ["--test-episodes", "2"]
    started = time.monotonic()
    result = runner.invoke(app, argv)
    assert result.exit_code == 1, result.output
    assert time.monotonic() - started < 30
    line = result.stderr.strip().splitlines()[-1]
    assert "error: ffmpeg" in line, result.stderr
    assert needle in line, result.stderr
    assert "internal error" not in result.stderr
    assert not mp4.exists()
