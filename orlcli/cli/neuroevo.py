"""``orl neuroevo``: CMA-ES neuroevolution on CartPole-v1 (assignment part 1.2).

Three modes: a new run (``--bias``, ``--no-bias`` or ``--compare``), ``--resume DIR``
to finish an interrupted run from its trial log, and ``--evaluate FILE`` to re-test
a saved policy (and, with ``--render``, animate one episode: ``orlcli.cli.replay``).
The engine is ``orlcli.experiments.neuroevo``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from orlcli.cli.common import RunContext, check_dask, execute, execute_sweep, run_seed
from orlcli.cli.options import (
    CommonOptions,
    SweepOptions,
    choice,
    common_options,
    count_opt,
    opt,
    parse_count,
    resolve_workers,
    unset_opt,
)
from orlcli.cli.replay import MaxFramesOption, RenderOption, StartSeedOption
from orlcli.errors import ConfigError

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.neuroevo import NeuroevoResult, PolicyRetest
    from orlcli.stats import Interval

COMMAND = "neuroevo"
#: ``--start``'s choices.
Start = Literal["random", "fixed"]
#: ``--evaluate`` goes with these and every shared option; the others train.
EVALUATE_OPTIONS = ("test_episodes", "evaluate", "render", "start_seed", "max_frames")


@common_options
def neuroevo(
    ctx: typer.Context,
    bias: Annotated[
        bool,
        opt(
            "Hidden and output neurons with biases (31 weights) or without (25).",
            "--bias/--no-bias",
        ),
    ] = True,
    compare: Annotated[bool, opt("Run both architectures and compare them.", "--compare")] = False,
    start: Annotated[
        Start,
        opt(
            "Training starts: a fresh random start per evaluation, or one fixed start.",
            parser=choice(Start),
        ),
    ] = "random",
    sigma0: Annotated[float, opt("CMA-ES initial step size.")] = 0.01,
    popsize: Annotated[
        int | None,
        unset_opt(
            "CMA-ES population size (default: pycma's 4 + floor(3 ln n)).", parser=parse_count
        ),
    ] = None,
    budget: Annotated[int, count_opt("Evaluations (episodes) per trial at most.")] = 20000,
    trials: Annotated[int, count_opt("Independent trials per architecture.")] = 10,
    test_episodes: Annotated[
        int, count_opt("Random-start test episodes per solution (or --evaluate).")
    ] = 100,
    sweep: SweepOptions = SweepOptions(),
    evaluate: Annotated[
        Path | None, unset_opt("Re-test the saved policy FILE from --test-episodes random starts.")
    ] = None,
    render: RenderOption = None,
    start_seed: StartSeedOption = None,
    max_frames: MaxFramesOption = None,
    *,
    common: CommonOptions,
) -> None:
    """Evolve 4-5-1 tanh networks for CartPole-v1 with CMA-ES; test, compare, save policies.

    Writes trials.csv, generations.csv, train_episodes.csv, test_episodes.csv,
    policies/<architecture>-<trial>.json, trials.jsonl (the resume log) and figures.
    """
    from orlcli.experiments.neuroevo import NeuroevoConfig, StartMode, run_neuroevo
    from orlcli.output.figures_neuroevo import figures

    cores = resolve_workers(sweep.workers)
    if evaluate is not None or (render, start_seed, max_frames) != (None, None, None):
        rendering = (render, start_seed, max_frames)
        raise typer.Exit(_evaluate(ctx, evaluate, test_episodes, common, rendering))
    config = NeuroevoConfig(
        bias=bias,
        compare=compare,
        start=StartMode(start),
        sigma0=sigma0,
        popsize=popsize,
        budget=budget,
        trials=trials,
        test_episodes=test_episodes,
    )
    check_dask(sweep.dask, sweep.dask_timeout)
    config = replace(config, seed=run_seed(common, sweep.resume))  # bad input drew no seed
    code = execute_sweep(
        COMMAND, common, config, run_neuroevo, sweep, workers=cores, figures=figures, show=_show
    )
    raise typer.Exit(code)


def _show(console: Console, result: NeuroevoResult) -> None:
    from orlcli.output.console import fmt, table

    def ci(interval: Interval) -> str:
        if interval.estimate is None:
            return "n/a"
        bounds = "" if interval.low is None else f" [{fmt(interval.low)}, {fmt(interval.high)}]"
        return fmt(interval.estimate) + bounds

    def share(x: float | None) -> str:
        return "n/a" if x is None else fmt(x, 3)

    trials = [
        [
            t.architecture,
            t.trial,
            fmt(t.solved),
            t.evaluations,
            t.generations,
            t.stop_reason,
            fmt(t.held_out.mean),
            fmt(t.held_out.frac_500, 3),
        ]
        for t in result.trials
    ]
    columns = ["arch", "trial", "solved", "evals", "gens", "stop", "test mean", "test 500s"]
    console.print(table("Trials", columns, trials))
    architectures = [
        [
            s.architecture,
            s.parameters,
            f"{s.solved}/{s.trials}",
            ci(s.evaluations_mean),
            ci(s.evaluations_median),
            ci(s.test_mean_steps),
            share(s.test_frac_500),
            share(s.mirror_agreement),
        ]
        for s in result.by_architecture
    ]
    columns = ["arch", "weights", "solved", "evals mean", "evals median", "test mean steps"]
    columns += ["test 500s", "mirror same"]
    title = "By architecture (95% CI; evaluations and tests over solved trials)"
    console.print(table(title, columns, architectures))
    if result.comparison is not None:
        console.print(result.comparison.reading, highlight=False)


# ----------------------------------------------------------------------------- --evaluate


def _evaluate(
    ctx: typer.Context,
    path: Path | None,
    episodes: int,
    common: CommonOptions,
    rendering: tuple[Path | None, int | None, int | None],
) -> int:
    """Re-test the policy file ``path``; a training option given beside it is refused."""
    from orlcli.cli.replay import given_options, read_policy, render_policy
    from orlcli.experiments.neuroevo import RetestConfig, retest_policy

    given = given_options(ctx, EVALUATE_OPTIONS)
    if given:
        accepts = "only --test-episodes, --render and the shared options (it trains nothing)"
        raise ConfigError("evaluate", accepts, ", ".join(given))
    vector, bias, solved_seed = read_policy(path)
    config = replace(RetestConfig(file=str(path), test_episodes=episodes), seed=run_seed(common))

    def show(console: Console, result: PolicyRetest) -> None:
        from orlcli.output.console import fmt, table

        s = result.stats
        replay = "n/a" if result.replay_steps is None else str(result.replay_steps)
        columns = ["bias", "episodes", "mean", "std", "median", "min", "max", "500s"]
        row = [fmt(bias), s.episodes, fmt(s.mean), fmt(s.std), fmt(s.median), s.min, s.max]
        row += [fmt(s.frac_500, 3), replay]
        console.print(table(f"Policy {path}", [*columns, "replay of solved seed"], [row]))

    if rendering != (None, None, None):
        return render_policy(COMMAND, common, config, rendering, (vector, bias, solved_seed), show)

    def run(ctx: RunContext) -> PolicyRetest:
        return retest_policy(config, vector, bias, solved_seed, progress=ctx.progress)

    return execute(COMMAND, common, config, run, show=show)


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(neuroevo)
