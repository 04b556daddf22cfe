"""``orl assignment --quick`` runs every part through the real commands into one run directory."""

from __future__ import annotations

import json
from pathlib import Path

from orltest import load_summary

from orlcli.cli.app import app
from orlcli.cli.assignment import PARTS, AssignmentConfig


def test_quick_assignment_runs_every_part(runner, tmp_path: Path) -> None:
    out = tmp_path / "all"
    result = runner.invoke(
        app, ["assignment", "--quick", "--seed", "3", "--no-plots", "--json", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)  # parts' tables are not mixed into --json output
    assert summary["command"] == "assignment"
    parts = summary["results"]["parts"]
    assert list(parts) == [part for part, *_ in PARTS]
    for part, entry in parts.items():
        assert entry["exit_code"] == 0
        part_summary = load_summary(out / part)
        assert part_summary["command"] == entry["command"]
        assert part_summary["seed"] == AssignmentConfig(seed=3).part_seeds[part]
        for name in entry["files"]:
            assert (out / name).is_file()
    assert parts["part1_1-gauss"]["results"]["all_passed"] is True
    assert parts["part3-shape"]["results"]["policy_invariant"] is True
    assert parts["part2-riverswim"]["results"]["optimal_policy"] == ["right"] * 4
    assert set(summary["files"]) >= {f"{p}/summary.json" for p, *_ in PARTS}


def test_part_seeds_are_derived_and_distinct() -> None:
    seeds = AssignmentConfig(seed=1).part_seeds
    assert len(set(seeds.values())) == len(PARTS)
    assert seeds == AssignmentConfig(seed=1).part_seeds
    assert seeds != AssignmentConfig(seed=2).part_seeds
    args = AssignmentConfig(seed=1).part_arguments["part2-riverswim"]
    assert args[:3] == ["riverswim", "--variant", "standard"]
    assert "--horizon" in args and args[args.index("--horizon") + 1] == "1e6"
