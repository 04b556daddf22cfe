"""``orl assignment``: the whole assignment in one call, one sub-directory per part.

Each part is the ordinary command (same parsing, same engine, same files), run
in this process into ``<out>/<part>`` with a seed derived from the run seed.
The top-level ``summary.json`` lists every part's exit code, headline results
and files, so one command reproduces the assignment's results end to end.
"""

from __future__ import annotations

import contextlib
import io
import json as jsonlib
from dataclasses import dataclass
from typing import Annotated, ClassVar

import typer

from orlcli.cli.common import RunContext, execute, seed_of
from orlcli.cli.options import (
    CommonOptions,
    ForceOption,
    JsonOption,
    OutOption,
    PlotsOption,
    QuietOption,
    SeedOption,
)

#: (part, command, the assignment's settings, smoke-test settings for --quick).
PARTS: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("part1_1-gauss", "gauss", ("--dim", "5", "--samples", "1e5"), ("--samples", "2e3")),
    (
        "part1_2-neuroevo",
        "neuroevo",
        ("--compare", "--trials", "10", "--test-episodes", "100"),
        ("--compare", "--trials", "2", "--budget", "300", "--test-episodes", "5"),
    ),
    (
        "part2-riverswim",
        "riverswim",
        (
            "--variant",
            "standard",
            "--variant",
            "uniform-reward",
            "--horizon",
            "1e6",
            "--runs",
            "10",
        ),
        ("--variant", "standard", "--variant", "uniform-reward", "--horizon", "2e3", "--runs", "2"),
    ),
    (
        "part3-shape",
        "shape",
        ("--states", "6", "--phi", "s/2", "--learn"),
        ("--states", "6", "--phi", "s/2", "--learn", "--runs", "2", "--steps", "2e3"),
    ),
)


@dataclass(frozen=True)
class AssignmentConfig:
    """Options of ``orl assignment``."""

    seed: int = 0  # run seed; part i gets child seed i
    quick: bool = False  # tiny budgets: a smoke test of the pipeline, not the assignment's numbers
    plots: bool = True  # whether the parts write PNG figures

    RESOLVED: ClassVar[tuple[str, ...]] = ("part_arguments",)

    @property
    def part_seeds(self) -> dict[str, int]:
        from orlcli.seeding import child_sequences, int_seed

        children = child_sequences(self.seed, len(PARTS))
        return {part: int_seed(seq) for (part, *_), seq in zip(PARTS, children, strict=True)}

    @property
    def part_arguments(self) -> dict[str, list[str]]:
        """The exact command line each part runs with (``--out`` aside)."""
        seeds = self.part_seeds
        out = {}
        for part, command, full, quick in PARTS:
            args = [command, *(quick if self.quick else full), "--seed", str(seeds[part])]
            out[part] = [*args, "--quiet"] + ([] if self.plots else ["--no-plots"])
        return out


def assignment(
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="Tiny budgets: checks the pipeline in seconds; not the real numbers."
        ),
    ] = False,
    seed: SeedOption = None,
    out: OutOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
    quiet: QuietOption = False,
    plots: PlotsOption = True,
) -> None:
    """Reproduce the whole assignment: parts 1.1, 1.2, 2 and 3, one sub-directory each.

    Exit 0 when every part succeeds, otherwise the largest exit code of a part.
    """
    options = CommonOptions(out, force, json, quiet, plots, seed)
    run_seed = seed_of(options)
    config = AssignmentConfig(seed=run_seed, quick=quick, plots=plots)
    code = execute(
        "assignment",
        options,
        config,
        compute=_compute,
        results_of=lambda result: result,
        render=_render,
        exit_code_of=lambda result: max(p["exit_code"] for p in result["parts"].values()),
        seed=run_seed,
    )
    raise typer.Exit(code)


def _run_part(args: list[str], show: bool) -> int:
    from orlcli.cli.app import app

    command = typer.main.get_command(app).commands[args[0]]
    sink = contextlib.nullcontext() if show else contextlib.redirect_stdout(io.StringIO())
    with sink:
        code = int(command.main(args=args[1:], prog_name="orl", standalone_mode=False) or 0)
    if code == 130:  # Typer turns Ctrl-C inside a part into exit code 130: stop the whole run
        raise KeyboardInterrupt
    return code


def _headline(command: str, results: dict) -> dict:
    """The few numbers a reader looks for first in each part."""
    if command == "gauss":
        return {"all_passed": results["all_passed"], "claims": len(results["claims"])}
    if command == "neuroevo":
        return {"by_architecture": results.get("by_architecture")}
    if command == "riverswim":
        return {
            "optimal_policy": results["optimal_policy"],
            "final": {name: v["final"] for name, v in results["variants"].items()},
        }
    return {
        "policy_invariant": results["policy_invariant"],
        "value_identity_max_error": results["value_identity_max_error"],
    }


def _compute(ctx: RunContext) -> dict:
    parts = {}
    show = not (ctx.options.json or ctx.options.quiet)
    for part, args in ctx.config.part_arguments.items():
        directory = ctx.run_dir.path / part
        ctx.note(f"[bold]{part}[/]: orl {' '.join(args)} --out {directory}")
        code = _run_part([*args, "--out", str(directory)], show)
        summary_path = directory / "summary.json"
        entry: dict = {"command": args[0], "arguments": args, "exit_code": code}
        if summary_path.is_file():
            summary = jsonlib.loads(summary_path.read_text())
            entry["results"] = _headline(args[0], summary["results"])
            entry["files"] = [f"{part}/{name}" for name in summary["files"]]
        parts[part] = entry
    files = [name for entry in parts.values() for name in entry.get("files", [])]
    ctx.run_dir.files.extend(files)
    return {"parts": parts, "quick": ctx.config.quick}


def _render(console, result: dict) -> None:
    from orlcli.output.console import table

    rows = [
        [part, entry["command"], entry["exit_code"], "ok" if entry["exit_code"] == 0 else "FAILED"]
        for part, entry in result["parts"].items()
    ]
    console.print(table("The assignment, reproduced", ["part", "command", "exit", "verdict"], rows))


def register(app: typer.Typer) -> None:
    app.command("assignment")(assignment)
