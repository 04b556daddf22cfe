"""``orl assignment``: every part through its engine, into one run directory, as its command."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import pytest
from orltest import load_summary

from orlcli.cli.app import app
from orlcli.experiments.assignment import PARTS, AssignmentConfig


def _refusing(callback):
    """``callback``, as Typer sees it, that fails if called: a part re-entering the CLI."""

    @functools.wraps(callback)
    def refuse(*args, **kwargs):
        raise AssertionError(f"a part re-entered the command line: orl {callback.__name__}")

    refuse.refuses = True
    return refuse


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, dict]:
    """One quick assignment, run while every other command refuses to run.

    Each other command's function refuses, both as registered with Typer (so ``app`` builds
    refusing commands) and as its module's attribute.
    """
    from typer.testing import CliRunner

    out = tmp_path_factory.mktemp("assignment") / "all"
    with pytest.MonkeyPatch.context() as patch:
        for info in app.registered_commands:
            if info.name != "assignment":
                refuse = _refusing(info.callback)
                patch.setattr(sys.modules[info.callback.__module__], info.callback.__name__, refuse)
                patch.setattr(info, "callback", refuse)
        result = CliRunner().invoke(
            app, ["assignment", "--quick", "--seed", "3", "--no-plots", "--json", "--out", str(out)]
        )
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)  # parts' tables are not mixed into --json output


def test_quick_assignment_runs_every_part(quick_run) -> None:
    out, summary = quick_run
    assert summary["command"] == "assignment"
    parts = summary["results"]["parts"]
    assert list(parts) == [part.name for part in PARTS]
    for part, entry in parts.items():
        assert entry["exit_code"] == 0
        part_summary = load_summary(out / part)
        assert part_summary["command"] == entry["command"]
        assert part_summary["seed"] == AssignmentConfig(seed=3).part_seeds[part]
        assert part_summary["quick"].startswith("orl assignment --quick")
        for name in entry["files"]:
            assert (out / name).is_file()
    assert parts["part1_1-gauss"]["results"]["all_passed"] is True
    assert parts["part3-shape"]["results"]["policy_invariant"] is True
    assert parts["part2-riverswim"]["results"]["optimal_policy"] == ["right"] * 4
    assert set(summary["files"]) >= {f"{p.name}/summary.json" for p in PARTS}
    assert summary["results"]["quick"] is True


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(PARTS)))
def test_each_part_equals_its_own_command(quick_run, index: int, runner, tmp_path) -> None:
    """The recorded command line of a part, run on its own, gives the same config and files."""
    out, summary = quick_run
    part = PARTS[index]
    arguments = summary["results"]["parts"][part.name]["arguments"]
    alone = tmp_path / "alone"
    result = runner.invoke(app, [*arguments, "--out", str(alone)])
    assert result.exit_code == 0, result.output
    mine, theirs = load_summary(out / part.name), load_summary(alone)
    assert mine["config"] == theirs["config"]
    assert mine["results"] == theirs["results"]
    for name in theirs["files"]:
        if name.endswith(".csv"):
            assert (out / part.name / name).read_bytes() == (alone / name).read_bytes(), name


def test_the_assignment_calls_engines_not_the_command_line(quick_run) -> None:
    """``quick_run`` ran while every other command refused to run, and finished."""
    _, summary = quick_run
    names = {info.name for info in app.registered_commands}
    assert names >= {part.command for part in PARTS}  # each part's command was refused
    assert not any(getattr(info.callback, "refuses", False) for info in app.registered_commands)
    assert [entry["exit_code"] for entry in summary["results"]["parts"].values()] == [0] * len(
        PARTS
    )


def test_part_seeds_are_derived_and_distinct() -> None:
    seeds = AssignmentConfig(seed=1).part_seeds
    assert len(set(seeds.values())) == len(PARTS)
    assert seeds == AssignmentConfig(seed=1).part_seeds
    assert seeds != AssignmentConfig(seed=2).part_seeds
    args = AssignmentConfig(seed=1).part_arguments["part2-riverswim"]
    assert args[:3] == ["riverswim", "--variant", "standard"]
    assert "--horizon" in args
    assert args[args.index("--horizon") + 1] == "1e6"
