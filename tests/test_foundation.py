"""Shared conventions: number parsing, atomic writes, run directories, exit codes, seeding."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import typer

from orlcli.cli.app import app
from orlcli.cli.options import parse_count, parse_count_list, parse_float_list, parse_seed
from orlcli.errors import ConfigError, check_range
from orlcli.output import atomic
from orlcli.output.rundir import check_run_dir
from orlcli.parallel import run_tasks
from orlcli.progress import Phase
from orlcli.seeding import child_sequences, generator


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e6", 1_000_000), ("100000", 100_000), ("1_000", 1000), ("2.0", 2), ("1E3", 1000)],
)
def test_parse_count_accepts_user_notation(text: str, value: int) -> None:
    assert parse_count(text) == value


@pytest.mark.parametrize("text", ["1.5", "abc", "", "inf", "nan", "1e-3"])
def test_parse_count_rejects_non_integers(text: str) -> None:
    with pytest.raises(typer.BadParameter):
        parse_count(text)


def test_list_parsers() -> None:
    assert parse_count_list("1,3,1e2") == [1, 3, 100]
    assert parse_float_list("0.5, 1,2e-3") == [0.5, 1.0, 0.002]
    for bad in ("1,,2", ",", "1,x"):
        with pytest.raises(typer.BadParameter):
            parse_float_list(bad)
    with pytest.raises(typer.BadParameter):
        parse_seed("-1")
    with pytest.raises(typer.BadParameter):
        parse_seed(str(2**32))


def test_config_error_names_the_option() -> None:
    error = ConfigError("test_episodes", "an integer >= 1", 0)
    assert error.option == "--test-episodes"
    assert error.message() == "--test-episodes accepts an integer >= 1 (got 0)"


def test_check_range_refuses_outside_and_nan() -> None:
    check_range("runs", 1, 1, 10, "an integer from 1 to 10")
    check_range("runs", 10, 1, 10, "an integer from 1 to 10")
    for bad in (0, 11, math.nan):
        with pytest.raises(ConfigError) as caught:
            check_range("runs", bad, 1, 10, "an integer from 1 to 10")
        assert caught.value.field == "runs"
        assert caught.value.accepts == "an integer from 1 to 10"


def test_a_phase_names_its_part_of_the_run() -> None:
    seen = []

    class Recorder:
        def start(self, description: str, total: int) -> None:
            seen.append(("start", description, total))

        def advance(self, n: int = 1) -> None:
            seen.append(("advance", n))

        def note(self, text: str) -> None:
            seen.append(("note", text))

    phase = Phase(Recorder(), "Table 1")
    phase.start("trials", 3)
    phase.advance(2)
    phase.note("resuming")
    assert seen == [("start", "Table 1: trials", 3), ("advance", 2), ("note", "resuming")]


def test_atomic_write_leaves_old_file_when_interrupted(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "data.csv"
    atomic.write_text(target, "old complete content\n")

    def explode(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", explode)
    with pytest.raises(KeyboardInterrupt):
        atomic.write_text(target, "new content that never lands\n" * 1000)
    monkeypatch.undo()
    assert target.read_text() == "old complete content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.csv"]  # no temporary left


def test_csv_cells_are_byte_stable() -> None:
    text = atomic.csv_text(["a", "b", "c", "d"], [[0.1, True, None, np.float64(1 / 3)]])
    assert text == "a,b,c,d\n0.1,true,,0.3333333333333333\n"


def test_check_run_dir(tmp_path: Path) -> None:
    check_run_dir(tmp_path / "new" / "deeper", force=False)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(ConfigError) as info:
        check_run_dir(tmp_path / "full", force=False)
    assert info.value.option == "--out"
    check_run_dir(tmp_path / "full", force=True)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError):
        check_run_dir(tmp_path / "file", force=True)
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_child_sequences_are_stable_and_distinct() -> None:
    a = [generator(s).random() for s in child_sequences(7, 3)]
    b = [generator(s).random() for s in child_sequences(7, 3)]
    c = [generator(s).random() for s in child_sequences(7, 3, 1)]
    assert a == b
    assert len(set(a)) == 3
    assert a != c


@pytest.mark.slow
def test_executor_order_and_workers_agree() -> None:
    import math

    seen: list[int] = []
    serial = run_tasks(
        math.factorial, list(range(6)), workers=1, on_result=lambda i, r: seen.append(i)
    )
    parallel = run_tasks(math.factorial, list(range(6)), workers=2)
    assert serial == parallel == [1, 1, 2, 6, 24, 120]
    assert sorted(seen) == list(range(6))


def test_root_help_and_version(runner) -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "gauss" in result.output
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip().startswith("orl ")


@pytest.mark.slow
def test_help_does_not_import_heavy_libraries() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from orlcli.cli.app import app\n"
        "heavy = [m for m in ('torch', 'gymnasium', 'matplotlib', 'numba', 'dask', 'cma')"
        " if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


@pytest.mark.slow
def test_ctrl_c_exits_130_and_leaves_nothing_half_written(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "interrupted"
    code = (
        "import time, orlcli.experiments.gauss as g\n"
        "def slow(config, **options):\n"
        "    open({!r}, 'w').close()\n"
        "    time.sleep(60)\n"
        "g.run_gauss = slow\n"
        "from orlcli.cli.app import main\n"
        "main()\n"
    ).format(str(tmp_path / "started"))
    process = subprocess.Popen(
        [sys.executable, "-c", code, "gauss", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not (tmp_path / "started").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "Traceback" not in stderr
    # An interrupted run leaves the directory as it was: this one was new and gauss had
    # finished nothing, so it is gone (a sweep keeps its trial log; the sweep tests check it).
    assert not out.exists()


def test_written_files_have_normal_permissions(tmp_path: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    path = atomic.write_text(tmp_path / "x.txt", "x")
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would, not mkstemp's 0600


@pytest.mark.slow
def test_executor_stops_promptly_and_keeps_finished_results() -> None:
    import time

    seen: list[int] = []
    started = time.monotonic()
    with pytest.raises(TypeError):
        # time.sleep("x") fails at once; the 60 s task must be stopped, not waited for.
        run_tasks(time.sleep, [0, "x", 60], workers=2, on_result=lambda i, r: seen.append(i))
    assert time.monotonic() - started < 30
    assert 0 in seen
