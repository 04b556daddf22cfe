"""The drawn-seed line: printed whenever a seed is drawn for a run that draws, --quiet or not."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from orlcli.cli.app import app


def _stderr(arguments: list[str]) -> str:
    result = CliRunner().invoke(app, arguments)
    assert result.exit_code == 0, result.output
    return result.stderr


def test_quiet_runs_still_say_which_seed_was_drawn(tmp_path: Path) -> None:
    argv = ["gauss", "--dim", "2", "--samples", "1e3", "--no-plots", "-q"]
    err = _stderr([*argv, "--out", str(tmp_path / "g")])
    assert "drawn; pass --seed" in err


def test_runs_that_draw_nothing_announce_no_seed(tmp_path: Path) -> None:
    err = _stderr(["shape", "--states", "4", "--no-plots", "-q", "--out", str(tmp_path / "s")])
    assert "drawn" not in err
    argv = ["gauss", "--dim", "2", "--samples", "1e3", "--seed", "3", "--no-plots"]
    err = _stderr([*argv, "--out", str(tmp_path / "x")])
    assert "drawn" not in err
