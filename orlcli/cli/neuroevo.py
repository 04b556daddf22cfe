"""``orl neuroevo``: CMA-ES neuroevolution on CartPole-v1 (assignment part 1.2).

Three modes: a new run (``--bias``, ``--no-bias`` or ``--compare``), ``--resume DIR``
to finish an interrupted run from its trial log, and ``--evaluate FILE`` to re-test
a saved policy. The engine is ``orlcli.experiments.neuroevo``.
"""

from __future__ import annotations

import enum
import json
import os
import stat
from pathlib import Path
from typing import Annotated, Any

import typer

from orlcli.cli.common import RunContext, execute, seed_of
from orlcli.cli.options import (
    CommonOptions,
    ForceOption,
    JsonOption,
    OutOption,
    PlotsOption,
    QuietOption,
    ResumeOption,
    SeedOption,
    WorkersOption,
    parse_count,
    resolve_workers,
)
from orlcli.cli.resume import open_resume, resume_seed, start_log
from orlcli.errors import ConfigError

COMMAND = "neuroevo"
#: Largest policy file ``--evaluate`` reads; a real one is about 2 kB.
MAX_POLICY_BYTES = 1_000_000
#: Options that mean nothing to ``--evaluate`` (parameter name -> its spelling).
TRAINING_OPTIONS = {
    "bias": "--bias/--no-bias",
    "compare": "--compare",
    "start": "--start",
    "sigma0": "--sigma0",
    "popsize": "--popsize",
    "budget": "--budget",
    "trials": "--trials",
    "workers": "--workers",
    "resume": "--resume",
    "plots": "--plots/--no-plots",
}


class Start(enum.StrEnum):
    """Mirror of the engine's StartMode (kept here so --help needs no engine import)."""

    random = "random"
    fixed = "fixed"


def neuroevo(
    ctx: typer.Context,
    bias: Annotated[
        bool,
        typer.Option(
            "--bias/--no-bias",
            help="Hidden and output neurons with biases (31 weights) or without (25).",
        ),
    ] = True,
    compare: Annotated[
        bool, typer.Option("--compare", help="Run both architectures and compare them.")
    ] = False,
    start: Annotated[
        Start,
        typer.Option(
            help="Training starts: a fresh random start per evaluation, or one fixed start."
        ),
    ] = Start.random,
    sigma0: Annotated[float, typer.Option(help="CMA-ES initial step size.")] = 0.01,
    popsize: Annotated[
        int | None,
        typer.Option(
            parser=parse_count,
            help="CMA-ES population size (default: pycma's 4 + floor(3 ln n)).",
            show_default=False,
        ),
    ] = None,
    budget: Annotated[
        int, typer.Option(parser=parse_count, help="Evaluations (episodes) per trial at most.")
    ] = 20000,
    trials: Annotated[
        int, typer.Option(parser=parse_count, help="Independent trials per architecture.")
    ] = 10,
    test_episodes: Annotated[
        int,
        typer.Option(
            parser=parse_count, help="Random-start test episodes per solution (or --evaluate)."
        ),
    ] = 100,
    workers: WorkersOption = None,
    resume: ResumeOption = None,
    evaluate: Annotated[
        Path | None,
        typer.Option(
            help="Re-test the saved policy FILE from --test-episodes random starts.",
            show_default=False,
        ),
    ] = None,
    seed: SeedOption = None,
    out: OutOption = None,
    force: ForceOption = False,
    json_out: JsonOption = False,
    quiet: QuietOption = False,
    plots: PlotsOption = True,
) -> None:
    """Evolve 4-5-1 tanh networks for CartPole-v1 with CMA-ES; test, compare, save policies.

    Writes trials.csv, generations.csv, train_episodes.csv, test_episodes.csv,
    policies/<architecture>-<trial>.json, trials.jsonl (the resume log) and figures.
    """
    from orlcli.experiments.neuroevo import NeuroevoConfig

    options = CommonOptions(out, force, json_out, quiet, plots, seed)
    n_workers = resolve_workers(workers)
    if evaluate is not None:
        _refuse_training_options(ctx)
        raise typer.Exit(_evaluate(evaluate, test_episodes, options))
    log_seed = resume_seed(resume, seed, out) if resume is not None else None
    run_seed = log_seed if log_seed is not None else seed_of(options)
    config = NeuroevoConfig(
        bias=bias,
        compare=compare,
        start=start.value,
        sigma0=sigma0,
        popsize=popsize,
        budget=budget,
        trials=trials,
        test_episodes=test_episodes,
        seed=run_seed,
    )
    done, log = ({}, None)
    if resume is not None:
        from orlcli.experiments.neuroevo import TrialResult

        done, log = open_resume(resume, COMMAND, config, TrialResult.from_json)
    code = execute(
        COMMAND,
        options,
        config,
        compute=lambda ctx: _compute(ctx, n_workers, done, log),
        results_of=_results,
        write=_write,
        render=_render,
        seed=run_seed,
        resume_dir=resume,
    )
    raise typer.Exit(code)


# ----------------------------------------------------------------------------- run


def _compute(ctx: RunContext, workers: int, done: dict, log: Any):
    from orlcli.experiments.neuroevo import run_neuroevo, trial_specs

    config = ctx.config
    log = start_log(ctx, COMMAND, log)
    total = len(trial_specs(config))
    if done:
        ctx.note(f"resuming: {len(done)} of {total} trials already finished")
    with ctx.progress("trials", total) as advance:
        advance(len(done))

        def on_trial(result) -> None:
            log.append(result.key, result.to_json())
            advance(1)

        return run_neuroevo(config, workers=workers, done=done, on_trial=on_trial)


def _results(result) -> dict:
    from orlcli.experiments.neuroevo import results_dict

    return results_dict(result)


def _write(ctx: RunContext, result) -> None:
    from orlcli.policies.layout import policy_document

    trials = result.trials
    ctx.run_dir.write_csv(
        "trials.csv",
        [
            "architecture",
            "bias",
            "trial",
            "seed",
            "solved",
            "evaluations",
            "generations",
            "popsize",
            "stop_reason",
            "best_steps",
            "solved_on_reset_seed",
            "test_episodes",
            "test_mean_steps",
            "test_std_steps",
            "test_median_steps",
            "test_min_steps",
            "test_max_steps",
            "test_frac_500",
            "test_mirror_agreement",
            "policy_file",
        ],
        [
            [
                t.architecture,
                t.bias,
                t.trial,
                t.seed,
                t.solved,
                t.evaluations,
                t.generations,
                t.popsize,
                t.stop_reason,
                t.best_steps,
                t.solved_on_reset_seed,
                t.test.episodes,
                t.test.mean,
                t.test.std,
                t.test.median,
                t.test.min,
                t.test.max,
                t.test.frac_500,
                t.mirror_agreement,
                t.policy_file,
            ]
            for t in trials
        ],
    )
    ctx.run_dir.write_csv(
        "generations.csv",
        [
            "architecture",
            "trial",
            "generation",
            "evaluations",
            "best_steps",
            "best_steps_so_far",
            "sigma",
        ],
        [[t.architecture, t.trial, *h] for t in trials for h in t.history],
    )
    ctx.run_dir.write_csv(
        "train_episodes.csv",
        ["architecture", "trial", "evaluation", "generation", "candidate", "reset_seed", "steps"],
        _train_rows(trials),
    )
    ctx.run_dir.write_csv(
        "test_episodes.csv",
        ["architecture", "trial", "episode", "reset_seed", "steps", "mirror_steps"],
        [
            [t.architecture, t.trial, i, s, n, m]
            for t in trials
            for i, ((s, n), m) in enumerate(
                zip(t.test_episodes, t.test_mirror_steps, strict=True), start=1
            )
        ],
    )
    for t in trials:
        doc = policy_document(list(t.vector), t.bias, t.solved_on_reset_seed)
        ctx.run_dir.write_json(t.policy_file, doc)
    if ctx.options.plots:
        from orlcli.output import figures_neuroevo as figures

        for name, make in (
            ("curves.png", figures.curves_figure),
            ("distributions.png", figures.distributions_figure),
        ):
            fig = make(result)
            ctx.run_dir.save_figure(name, fig)
            figures.close(fig)


def _train_rows(trials):
    for t in trials:
        generation, previous = 0, 0
        bounds = [h[1] for h in t.history]
        for i, (seed, steps) in enumerate(t.train_episodes, start=1):
            while i > bounds[generation]:
                previous = bounds[generation]
                generation += 1
            yield [t.architecture, t.trial, i, generation + 1, i - previous, seed, steps]


def _render(console, result) -> None:
    from orlcli.output.console import fmt, table

    rows = [
        [
            t.architecture,
            t.trial,
            fmt(t.solved),
            t.evaluations,
            t.generations,
            t.stop_reason,
            fmt(t.test.mean),
            fmt(t.test.frac_500, 3),
        ]
        for t in result.trials
    ]
    console.print(
        table(
            "Trials",
            ["arch", "trial", "solved", "evals", "gens", "stop", "test mean", "test 500s"],
            rows,
        )
    )

    def ci(iv) -> str:
        if iv.estimate is None:
            return "n/a"
        if iv.low is None:
            return fmt(iv.estimate)
        return f"{fmt(iv.estimate)} [{fmt(iv.low)}, {fmt(iv.high)}]"

    arch_rows = [
        [
            s.architecture,
            s.parameters,
            f"{s.solved}/{s.trials}",
            ci(s.evaluations_mean),
            ci(s.evaluations_median),
            ci(s.test_mean_steps),
            "n/a" if s.test_frac_500 is None else fmt(s.test_frac_500, 3),
            "n/a" if s.mirror_agreement is None else fmt(s.mirror_agreement, 3),
        ]
        for s in result.by_architecture
    ]
    console.print(
        table(
            "By architecture (95% CI; evaluations and tests over solved trials)",
            [
                "arch",
                "weights",
                "solved",
                "evals mean",
                "evals median",
                "test mean steps",
                "test 500s",
                "mirror same",
            ],
            arch_rows,
        )
    )
    if result.comparison is not None:
        console.print(result.comparison.reading, highlight=False)


# ----------------------------------------------------------------------------- --evaluate


def _refuse_training_options(ctx: typer.Context) -> None:
    """--evaluate re-tests a file: refuse training options given on the command line."""
    # compared by name: typer ships its own copy of click, whose ParameterSource this is
    given = [
        spelling
        for name, spelling in TRAINING_OPTIONS.items()
        if getattr(ctx.get_parameter_source(name), "name", "DEFAULT")
        not in ("DEFAULT", "DEFAULT_MAP")
    ]
    if given:
        raise ConfigError(
            "evaluate",
            "only --test-episodes and the shared options beside it (it trains nothing)",
            ", ".join(given),
        )


def _read_policy_text(path: Path) -> str:
    """The file's text: a regular file of at most MAX_POLICY_BYTES, or ValueError/OSError."""
    # stat first: opening a FIFO would block, and /dev/zero never ends
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise ValueError("not a regular file")
    with open(path, "rb") as handle:
        data = handle.read(MAX_POLICY_BYTES + 1)
    if len(data) > MAX_POLICY_BYTES:
        raise ValueError(f"larger than {MAX_POLICY_BYTES:,} bytes")
    return data.decode("utf-8")


def _load_policy(path: Path):
    from orlcli.policies.layout import parse_policy_document

    def refuse(reason: str) -> ConfigError:
        return ConfigError(
            "evaluate", f"a policy JSON file written by orl neuroevo ({reason})", str(path)
        )

    try:
        text = _read_policy_text(path)
    except UnicodeDecodeError:
        raise refuse("cannot read it: not UTF-8 text") from None
    except OSError as error:
        raise refuse(f"cannot read it: {type(error).__name__}") from None
    except ValueError as error:
        raise refuse(str(error)) from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as error:
        raise refuse(f"not JSON: {error.msg} at line {error.lineno}") from None
    except RecursionError:
        raise refuse("not JSON: nested too deeply") from None
    except ValueError as error:  # e.g. an integer longer than Python's digit limit
        raise refuse(f"not JSON: {error}") from None
    try:
        return parse_policy_document(doc)
    except (ValueError, RecursionError, OverflowError) as error:
        raise refuse(str(error) or type(error).__name__) from None


def _evaluate(path: Path, episodes: int, options: CommonOptions) -> int:
    from orlcli.experiments.neuroevo import EvaluateConfig

    vector, bias, solved_seed = _load_policy(path)
    run_seed = seed_of(options)
    config = EvaluateConfig(file=str(path), test_episodes=episodes, seed=run_seed)

    def compute(_ctx: RunContext):
        from orlcli.experiments.neuroevo import evaluate_policy

        return evaluate_policy(str(path), vector, bias, solved_seed, episodes, run_seed)

    def write(ctx: RunContext, result) -> None:
        ctx.run_dir.write_csv(
            "test_episodes.csv",
            ["episode", "reset_seed", "steps"],
            [[i, s, n] for i, (s, n) in enumerate(result.test_episodes, start=1)],
        )

    def render(console, result) -> None:
        from orlcli.output.console import fmt, table

        s = result.stats
        replay = "n/a" if result.replay_steps is None else str(result.replay_steps)
        console.print(
            table(
                f"Policy {path}",
                [
                    "bias",
                    "episodes",
                    "mean",
                    "std",
                    "median",
                    "min",
                    "max",
                    "500s",
                    "replay of solved seed",
                ],
                [
                    [
                        fmt(bias),
                        s.episodes,
                        fmt(s.mean),
                        fmt(s.std),
                        fmt(s.median),
                        s.min,
                        s.max,
                        fmt(s.frac_500, 3),
                        replay,
                    ]
                ],
            )
        )

    def results(result) -> dict:
        from orlcli.output.summary import jsonable

        return {
            "file": result.file,
            "bias": result.bias,
            "solved_on_reset_seed": result.solved_on_reset_seed,
            "replay_steps": result.replay_steps,
            "test": jsonable(result.stats),
        }

    return execute(
        COMMAND,
        options,
        config,
        compute=compute,
        results_of=results,
        write=write,
        render=render,
        seed=run_seed,
    )


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(neuroevo)
