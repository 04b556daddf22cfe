"""``orl shape``: potential-based reward shaping (assignment part 3), verified; ``--learn`` adds
Q-learning with and without shaping, a sweep that resumes (``--resume``) and runs on ``--dask``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import check_dask, execute_sweep, run_seed
from orlcli.cli.options import (
    CommonOptions,
    SweepOptions,
    common_options,
    count_opt,
    opt,
    parse_count,
    unset_opt,
)

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.shape import ShapeResult


@common_options
def shape(
    states: Annotated[
        int | None,
        unset_opt(
            "States of the RiverSwim MDP (2..1000; 6 if omitted); not with --mdp.",
            parser=parse_count,
        ),
    ] = None,
    gamma: Annotated[float, opt("Discount, strictly between 0 and 1.")] = 0.98,
    mdp: Annotated[
        Path | None,
        unset_opt(
            "JSON file with any finite MDP: P (S x A x S), R (S x A), optional "
            "states/actions names (see docs/shape.md)."
        ),
    ] = None,
    phi: Annotated[
        str,
        opt(
            "Potential: arithmetic in s (state number) and n (number of states), "
            "e.g. 's/2' or 'sqrt(s)'; or 'vstar' for Phi = V*."
        ),
    ] = "s/2",
    index_base: Annotated[
        int, opt("Number of the first state in s: 1 (as in the course) or 0.")
    ] = 1,
    tolerance: Annotated[
        float,
        opt(
            "Relative tolerance of the checks (times max(1, max|Q*_M|); comparisons "
            "with M' add 64 * eps * max|Phi| / (1 - gamma) for rounding)."
        ),
    ] = 1e-8,
    learn: Annotated[
        bool, opt("Also compare Q-learning with and without shaping.", "--learn")
    ] = False,
    runs: Annotated[int, count_opt("Learning runs per setting (with --learn).")] = 20,
    steps: Annotated[int, count_opt("Steps per learning run (with --learn).")] = 300_000,
    epsilon: Annotated[float, opt("Exploration probability of the epsilon-greedy learner.")] = 0.15,
    step_exponent: Annotated[
        float, opt("omega in the Q-learning step size 1/N(s,a)^omega, in (0.5, 1].")
    ] = 0.6,
    workers: Annotated[int, count_opt("Processes for the learning runs (same results).")] = 1,
    sweep: SweepOptions = SweepOptions(),
    *,
    common: CommonOptions,
) -> None:
    """Shape a finite MDP's reward with a potential Phi and verify policy invariance.

    R'(s,a) = R(s,a) + sum_s' P(s'|s,a) (gamma Phi(s') - Phi(s)). Checks that the
    optimal policies of M and M' coincide and that V*_M' = V*_M - Phi. Exit 0 when
    the identities hold, 1 when one fails, 2 on bad input.
    """
    from orlcli.experiments.shape import ShapeConfig, check_workers, load_problem, run_shape
    from orlcli.output.figures_shape import figures

    config = ShapeConfig(
        states=states,
        gamma=gamma,
        mdp=mdp,
        phi=phi,
        index_base=index_base,
        tolerance=tolerance,
        learn=learn,
        runs=runs,
        steps=steps,
        epsilon=epsilon,
        step_exponent=step_exponent,
    )  # every input error comes before a seed is drawn (and announced)
    workers = 1 if sweep.workers is None else sweep.workers  # shape's own --workers: set
    check_workers(workers)
    if mdp is not None:  # read here, after the options' checks: the engine opens no file
        from orlcli.inputs import load_mdp

        config = replace(config, model=load_mdp(mdp))
    problem = load_problem(config)
    check_dask(sweep.dask, sweep.dask_timeout)
    config = replace(config, seed=run_seed(common, sweep.resume))
    code = execute_sweep(
        "shape",
        common,
        config,
        run_shape,
        sweep,
        workers=workers,
        logged=learn or sweep.resume is not None,  # --resume: its header checks --learn
        figures=figures,
        show=_show,
        exit_code_of=lambda result: 0 if result.identities_hold else 1,
        draws=learn,  # without --learn nothing random runs
        problem=problem,
    )
    raise typer.Exit(code)


def _show(console: Console, result: ShapeResult) -> None:
    from rich.markup import escape

    from orlcli.mdp.shaping import ROUNDING_FACTOR
    from orlcli.output.console import fmt, table

    problem, check, config = result.problem, result.check, result.config
    actions = [escape(a) for a in problem.action_names]  # names from a file are not markup
    names = [[escape(n)] for n in problem.state_names] if problem.state_names else None
    riverswim = problem.source == "riverswim"
    source = f"{problem.n_states}-state RiverSwim" if riverswim else escape(problem.source)
    columns = ["s", *(["name"] if names else []), "Phi(s)"]
    columns += [f"R(s,{a})" for a in actions] + [f"R'(s,{a})" for a in actions]
    rewards = (problem.R, result.shaped_reward)
    rows = [
        [number, *(names[s] if names else []), fmt(float(problem.phi[s]), 6)]
        + [fmt(float(r[s, a]), 6) for r in rewards for a in range(len(actions))]
        for s, number in enumerate(problem.state_numbers)
    ]
    title = (
        f"R and R' of {source}, gamma = {problem.gamma:g}, Phi = {escape(config.phi.strip())}, "
        f"states numbered from {problem.index_base} (--index-base {problem.index_base})"
    )
    console.print(table(title, columns, rows))
    tol = fmt(check.tolerance, 3)
    verdict = {True: "[green]holds[/]", False: "[red]FAILS[/]"}
    rows = [
        [i.claim, f"{i.measure} {fmt(i.value, 3)}", tol, verdict[i.holds]]
        for i in result.identities()
    ]
    console.print(table("Verification", ["claim", "measured", "tolerance", "verdict"], rows))
    console.print(
        f"tolerances: optimal actions of M within {fmt(check.optimal_tolerance, 3)} "
        f"(= {config.tolerance:g} * max(1, max|Q*_M|)); M against M' within {tol} "
        f"(adds {fmt(check.rounding_allowance, 3)} = {ROUNDING_FACTOR:g} * eps * max|Phi| "
        "/ (1 - gamma))",
        highlight=False,
    )
    policy = " ".join(actions[a] for a in check.optimal_policy)
    shaped_policy = " ".join(actions[a] for a in check.shaped_optimal_policy)
    console.print(f"pi*_M  = {policy}\npi*_M' = {shaped_policy}", highlight=False)
    if result.learning is not None:
        settings = result.learning.settings
        runs = len(settings[0].settled_steps)
        rows = [
            [
                escape(st.name),  # contains the --phi text
                f"{st.settled_runs}/{runs}",
                _step(st.median_settled_step, fmt),
                _step(st.median_first_optimal_step, fmt),
                fmt(float(sum(st.final_policy_diff) / runs), 3),
                fmt(float(sum(st.final_v_error) / runs), 4),
            ]
            for st in settings
        ]
        title = (
            f"Q-learning: {runs} runs x {config.steps} steps, epsilon {config.epsilon:g}, "
            f"alpha = 1/N^{config.step_exponent:g}"
        )
        columns = ["setting", "settled runs", "median settle step", "median first optimal step"]
        console.print(table(title, [*columns, "final PolicyDiff", "final ||V*-V_t||"], rows))
    summary = "all identities hold" if result.identities_hold else "AN IDENTITY FAILED"
    console.print(f"index base {problem.index_base}: {summary}")


def _step(value: float | None, fmt: Callable[..., str]) -> str:
    return "never" if value is None else fmt(value, 6)


def register(app: typer.Typer) -> None:
    app.command("shape")(shape)
