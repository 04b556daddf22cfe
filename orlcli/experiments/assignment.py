"""The whole assignment in one run: parts 1.1, 1.2, 2 and 3 through their engines, in order.

Each part is the engine of its command (``run_gauss``, ``run_neuroevo``,
``run_riverswim``, ``run_shape``) with the assignment's settings, or tiny ones
with ``quick``, and a seed derived from the run seed (child ``i`` for part ``i``).
The parts' results stay in memory; ``arguments`` is the equivalent ``orl`` command
line of each part, so a reader can run any part on its own and get the same numbers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from orlcli.errors import ConfigError, OrlError
from orlcli.progress import SILENT, Phase, Progress
from orlcli.sweep import TrialSink


@dataclass(frozen=True)
class Part:
    """One part of the assignment: its command, its settings as config fields and as options.

    ``full``/``quick`` are the engine config's fields; ``full_args``/``quick_args`` are the
    same settings as ``orl`` options, the command line printed and recorded for the part
    (a test checks that the two agree).
    """

    name: str  # the sub-directory, e.g. "part1_1-gauss"
    title: str  # the assignment's heading
    command: str
    full: Mapping[str, Any]  # the assignment's settings
    quick: Mapping[str, Any]  # tiny budgets for a smoke test
    full_args: tuple[str, ...]
    quick_args: tuple[str, ...]


_BOTH_VARIANTS = ("--variant", "standard", "--variant", "uniform-reward")

PARTS: tuple[Part, ...] = (
    Part(
        "part1_1-gauss",
        "1.1 Facts about Gaussians",
        "gauss",
        {"dim": 5, "samples": 100_000},
        {"samples": 2_000},
        ("--dim", "5", "--samples", "1e5"),
        ("--samples", "2e3"),
    ),
    Part(
        "part1_2-neuroevo",
        "1.2 CMA-ES neuroevolution on CartPole",
        "neuroevo",
        {"compare": True, "trials": 10, "test_episodes": 100},
        {"compare": True, "trials": 2, "budget": 300, "test_episodes": 5},
        ("--compare", "--trials", "10", "--test-episodes", "100"),
        ("--compare", "--trials", "2", "--budget", "300", "--test-episodes", "5"),
    ),
    Part(
        "part2-riverswim",
        "2 Certainty-equivalence learning on RiverSwim",
        "riverswim",
        {"variants": ("standard", "uniform-reward"), "horizon": 1_000_000, "runs": 10},
        {"variants": ("standard", "uniform-reward"), "horizon": 2_000, "runs": 2},
        (*_BOTH_VARIANTS, "--horizon", "1e6", "--runs", "10"),
        (*_BOTH_VARIANTS, "--horizon", "2e3", "--runs", "2"),
    ),
    Part(
        "part3-shape",
        "3 Potential-based reward shaping",
        "shape",
        {"states": 6, "phi": "s/2", "learn": True},
        {"states": 6, "phi": "s/2", "learn": True, "runs": 2, "steps": 2_000},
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

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not 0 <= self.seed <= 2**32 - 1:
            raise ConfigError("seed", "an integer from 0 to 2^32-1", self.seed)

    @property
    def part_seeds(self) -> dict[str, int]:
        from orlcli.seeding import child_sequences, int_seed

        children = child_sequences(self.seed, len(PARTS))
        return {part.name: int_seed(seq) for part, seq in zip(PARTS, children, strict=True)}

    def part_values(self, part: Part) -> Mapping[str, Any]:
        return part.quick if self.quick else part.full

    @property
    def part_arguments(self) -> dict[str, list[str]]:
        """The exact command line each part is equivalent to (``--out`` aside)."""
        seeds = self.part_seeds
        out = {}
        for part in PARTS:
            args = [part.command, *(part.quick_args if self.quick else part.full_args)]
            args += ["--seed", str(seeds[part.name]), "--quiet"]
            out[part.name] = args + ([] if self.plots else ["--no-plots"])
        return out


def part_config(part: Part, values: Mapping[str, Any], seed: int) -> Any:
    """The engine config of ``part``."""
    if part.command == "gauss":
        from orlcli.experiments.gauss import GaussConfig

        return GaussConfig(**values, seed=seed)
    if part.command == "neuroevo":
        from orlcli.experiments.neuroevo import NeuroevoConfig

        return NeuroevoConfig(**values, seed=seed)
    if part.command == "riverswim":
        from orlcli.experiments.riverswim import RiverSwimConfig

        return RiverSwimConfig(**values, seed=seed)
    from orlcli.experiments.shape import ShapeConfig

    return ShapeConfig(**values, seed=seed)


def run_part(
    command: str, config: Any, *, workers: int, progress: Progress, log: TrialSink | None = None
) -> Any:
    """The result of ``command``'s engine on ``config`` (``log``: a sweep's trial log)."""
    if command == "gauss":
        from orlcli.experiments.gauss import run_gauss

        return run_gauss(config, progress=progress)
    if command == "neuroevo":
        from orlcli.experiments.neuroevo import run_neuroevo

        return run_neuroevo(config, workers=workers, progress=progress, log=log)
    if command == "riverswim":
        from orlcli.experiments.riverswim import run_riverswim

        return run_riverswim(config, workers=workers, progress=progress, log=log)
    from orlcli.experiments.shape import run_shape

    return run_shape(config, workers=workers, progress=progress, log=log)


def part_exit_code(command: str, result: Any) -> int:
    """0, or 1 when the part's own check failed (its command would exit 1)."""
    if command == "gauss":
        return 0 if result.all_passed else 1
    if command == "shape":
        return 0 if result.identities_hold else 1
    return 0


def headline(command: str, results: Mapping[str, Any]) -> dict[str, Any]:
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


@dataclass(frozen=True)
class PartRun:
    """One part as it ran: its config and result (None, with ``error``, if it failed)."""

    part: Part
    arguments: tuple[str, ...]
    config: Any
    result: Any
    exit_code: int
    error: str | None
    files: tuple[str, ...] = ()  # the part's files, relative to the run (set once written)


@dataclass(frozen=True)
class AssignmentResult:
    config: AssignmentConfig
    parts: tuple[PartRun, ...]

    @property
    def exit_code(self) -> int:
        return max(p.exit_code for p in self.parts)

    def tables(self) -> tuple[()]:
        return ()  # each part's tables go to its own sub-directory

    def results(self) -> dict[str, Any]:
        """summary.json's ``results``: each part's command line, exit code, headline, files."""
        parts = {}
        for run in self.parts:
            entry: dict[str, Any] = {
                "command": run.part.command,
                "arguments": list(run.arguments),
                "exit_code": run.exit_code,
            }
            if run.error is not None:
                entry["error"] = run.error
            if run.result is not None:
                entry["results"] = headline(run.part.command, run.result.results())
                entry["files"] = list(run.files)
            parts[run.part.name] = entry
        return {"parts": parts, "quick": self.config.quick}


#: The parts whose engine is a sweep of trials (and so keeps a trial log).
SWEEPS = frozenset({"neuroevo", "riverswim", "shape"})


def run_assignment(
    config: AssignmentConfig,
    *,
    workers: int = 1,
    progress: Progress = SILENT,
    log_for: Callable[[Part, Any], TrialSink | None] | None = None,
    seconds: dict[str, float] | None = None,
) -> AssignmentResult:
    """Every part in the assignment's order; a part that fails does not stop the others.

    ``log_for(part, engine_config)`` may give a sweep part its trial log. ``seconds``, when
    given, receives each part's wall-clock seconds by part name: the run's timing, which
    the result leaves out because it differs between identical runs.
    """
    seeds = config.part_seeds
    runs = []
    for part in PARTS:
        values = config.part_values(part)
        arguments = tuple(config.part_arguments[part.name])
        progress.note(f"{part.name}: orl {' '.join(arguments)}")
        started = time.perf_counter()
        engine_config = part_config(part, values, seeds[part.name])
        try:
            log = log_for(part, engine_config) if log_for and part.command in SWEEPS else None
            result = run_part(
                part.command,
                engine_config,
                workers=workers,
                progress=Phase(progress, part.name),
                log=log,
            )
        except OrlError as error:
            runs.append(PartRun(part, arguments, engine_config, None, 1, str(error)))
            continue
        finally:
            if seconds is not None:
                seconds[part.name] = time.perf_counter() - started
        code = part_exit_code(part.command, result)
        runs.append(PartRun(part, arguments, engine_config, result, code, None))
    return AssignmentResult(config, tuple(runs))
