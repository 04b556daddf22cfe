"""``orl shape``: potential-based reward shaping (assignment part 3), verified.

``--learn`` adds the Q-learning comparison that shows what shaping does to learning.
"""

from __future__ import annotations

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
    SeedOption,
    parse_count,
)


def shape(
    states: Annotated[
        int | None,
        typer.Option(
            parser=parse_count,
            help="States of the RiverSwim MDP (2..1000; 6 if omitted); not with --mdp.",
            show_default=False,
        ),
    ] = None,
    gamma: Annotated[float, typer.Option(help="Discount, strictly between 0 and 1.")] = 0.98,
    mdp: Annotated[
        Path | None,
        typer.Option(
            help="JSON file with any finite MDP: P (S x A x S), R (S x A), optional "
            "states/actions names (see docs/shape.md).",
            show_default=False,
        ),
    ] = None,
    phi: Annotated[
        str,
        typer.Option(
            help="Potential: arithmetic in s (state number) and n (number of states), "
            "e.g. 's/2' or 'sqrt(s)'; or 'vstar' for Phi = V*.",
        ),
    ] = "s/2",
    index_base: Annotated[
        int, typer.Option(help="Number of the first state in s: 1 (as in the course) or 0.")
    ] = 1,
    tolerance: Annotated[
        float,
        typer.Option(
            help="Relative tolerance of the checks (times max(1, max|Q*_M|); comparisons "
            "with M' add 64 * eps * max|Phi| / (1 - gamma) for rounding)."
        ),
    ] = 1e-8,
    learn: Annotated[
        bool, typer.Option("--learn", help="Also compare Q-learning with and without shaping.")
    ] = False,
    runs: Annotated[
        int, typer.Option(parser=parse_count, help="Learning runs per setting (with --learn).")
    ] = 20,
    steps: Annotated[
        int, typer.Option(parser=parse_count, help="Steps per learning run (with --learn).")
    ] = 300_000,
    epsilon: Annotated[
        float, typer.Option(help="Exploration probability of the epsilon-greedy learner.")
    ] = 0.15,
    step_exponent: Annotated[
        float, typer.Option(help="omega in the Q-learning step size 1/N(s,a)^omega, in (0.5, 1].")
    ] = 0.6,
    workers: Annotated[
        int,
        typer.Option(parser=parse_count, help="Processes for the learning runs (same results)."),
    ] = 1,
    seed: SeedOption = None,
    out: OutOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
    quiet: QuietOption = False,
    plots: PlotsOption = True,
) -> None:
    """Shape a finite MDP's reward with a potential Phi and verify policy invariance.

    R'(s,a) = R(s,a) + sum_s' P(s'|s,a) (gamma Phi(s') - Phi(s)). Checks that the
    optimal policies of M and M' coincide and that V*_M' = V*_M - Phi. Exit 0 when
    the identities hold, 1 when one fails, 2 on bad input.
    """
    from orlcli.experiments.shape import ShapeConfig, load_problem

    options = CommonOptions(out, force, json, quiet, plots, seed)
    run_seed = seed_of(options)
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
        workers=workers,
        seed=run_seed,
    )
    problem = load_problem(config)  # file and potential errors: before any run directory

    def compute(ctx: RunContext) -> Any:
        from orlcli.experiments.shape import run_shape

        if not config.learn:
            return run_shape(config, problem)
        with ctx.progress("Q-learning runs", config.runs) as advance:
            return run_shape(config, problem, advance)

    code = execute(
        "shape",
        options,
        config,
        compute=compute,
        results_of=_results,
        write=_write,
        render=_render,
        exit_code_of=lambda result: 0 if result.identities_hold else 1,
        seed=run_seed,
    )
    raise typer.Exit(code)


def _results(result: Any) -> dict:
    from orlcli.experiments.shape import results_dict

    return results_dict(result)


def _write(ctx: RunContext, result: Any) -> None:
    problem, check = result.problem, result.check
    numbers = problem.state_numbers
    ctx.run_dir.write_csv(
        "rewards.csv",
        # the five required columns first, in this order; then the numbering of "state"
        ["state", "action", "reward", "shaped_reward", "phi", "index_base"],
        [
            [
                numbers[s],
                problem.action_names[a],
                float(problem.R[s, a]),
                float(result.shaped_reward[s, a]),
                float(problem.phi[s]),
                problem.index_base,
            ]
            for s in range(problem.n_states)
            for a in range(len(problem.action_names))
        ],
    )
    ctx.run_dir.write_csv(
        "values.csv",
        [
            "state",
            "phi",
            "v_star",
            "shaped_v_star",
            "v_star_minus_phi",
            "optimal_actions",
            "shaped_optimal_actions",
            "index_base",
        ],
        [
            [
                numbers[s],
                float(problem.phi[s]),
                float(check.v[s]),
                float(check.v_shaped[s]),
                float(check.v[s] - problem.phi[s]),
                " ".join(problem.action_names[a] for a in sorted(check.optimal_actions[s])),
                " ".join(problem.action_names[a] for a in sorted(check.shaped_optimal_actions[s])),
                problem.index_base,
            ]
            for s in range(problem.n_states)
        ],
    )
    learning = result.learning
    if learning is not None:
        ctx.run_dir.write_csv(
            "learning_curves.csv",
            [
                "setting",
                "step",
                "policy_diff_mean",
                "policy_diff_lo",
                "policy_diff_hi",
                "v_error_mean",
                "v_error_lo",
                "v_error_hi",
                "q_error_mean",
            ],
            [
                [
                    st.name,
                    int(t),
                    float(st.policy_diff_mean[i]),
                    float(st.policy_diff_band[0][i]),
                    float(st.policy_diff_band[1][i]),
                    float(st.v_error_mean[i]),
                    float(st.v_error_band[0][i]),
                    float(st.v_error_band[1][i]),
                    float(st.q_error_mean[i]),
                ]
                for st in learning.settings
                for i, t in enumerate(learning.checkpoints)
            ],
        )
        ctx.run_dir.write_csv(
            "learning_runs.csv",
            [
                "setting",
                "run",
                "first_optimal_step",
                "settled_step",
                "final_policy_diff",
                "final_v_error",
            ],
            [
                [
                    st.name,
                    i,
                    st.first_optimal_steps[i],
                    st.settled_steps[i],
                    st.final_policy_diff[i],
                    st.final_v_error[i],
                ]
                for st in learning.settings
                for i in range(len(st.settled_steps))
            ],
        )
    if ctx.options.plots:
        from orlcli.output import figures_shape as figures

        ctx.run_dir.save_figure("rewards.png", figures.rewards_figure(result))
        if learning is not None:
            ctx.run_dir.save_figure("learning.png", figures.learning_figure(result))


def _render(console: Any, result: Any) -> None:
    from rich.markup import escape

    from orlcli.mdp.shaping import ROUNDING_FACTOR
    from orlcli.output.console import fmt, table

    problem, check, config = result.problem, result.check, result.config
    actions = [escape(a) for a in problem.action_names]  # names from a file are not markup
    riverswim = problem.source == "riverswim"
    source = f"{problem.n_states}-state RiverSwim" if riverswim else escape(problem.source)
    columns = ["s", *(["name"] if problem.state_names else []), "Phi(s)"]
    columns += [f"R(s,{a})" for a in actions] + [f"R'(s,{a})" for a in actions]
    rows = []
    for s, number in enumerate(problem.state_numbers):
        name = [escape(problem.state_names[s])] if problem.state_names else []
        rows.append(
            [number, *name, fmt(float(problem.phi[s]), 6)]
            + [fmt(float(problem.R[s, a]), 6) for a in range(len(actions))]
            + [fmt(float(result.shaped_reward[s, a]), 6) for a in range(len(actions))]
        )
    title = (
        f"R and R' of {source}, gamma = {problem.gamma:g}, Phi = {escape(config.phi.strip())}, "
        f"states numbered from {problem.index_base} (--index-base {problem.index_base})"
    )
    console.print(table(title, columns, rows))

    def verdict(ok: bool) -> str:
        return "[green]holds[/]" if ok else "[red]FAILS[/]"

    policy = " ".join(actions[a] for a in check.optimal_policy)
    shaped_policy = " ".join(actions[a] for a in check.shaped_optimal_policy)
    tol = fmt(check.tolerance, 3)
    claims = [
        [
            "optimal policies of M and M' coincide",
            f"max action-gap difference {fmt(check.action_gap_max_difference, 3)}",
            tol,
            verdict(check.policy_invariant),
        ],
        [
            "V*_M' = V*_M - Phi",
            f"max error {fmt(check.value_identity_max_error, 3)}",
            tol,
            verdict(check.value_identity_holds),
        ],
    ]
    if result.vstar_zero is not None:
        claims.append(
            [
                "Phi = V*_M gives V*_M' = 0",
                f"max |V*_M'| {fmt(check.shaped_value_max_abs, 3)}",
                tol,
                verdict(result.vstar_zero),
            ]
        )
    console.print(table("Verification", ["claim", "measured", "tolerance", "verdict"], claims))
    console.print(
        f"tolerances: optimal actions of M within {fmt(check.optimal_tolerance, 3)} "
        f"(= {config.tolerance:g} * max(1, max|Q*_M|)); M against M' within {tol} "
        f"(adds {fmt(check.rounding_allowance, 3)} = {ROUNDING_FACTOR:g} * eps * max|Phi| "
        "/ (1 - gamma))",
        highlight=False,
    )
    console.print(f"pi*_M  = {policy}\npi*_M' = {shaped_policy}", highlight=False)
    learning = result.learning
    if learning is not None:
        runs = len(learning.settings[0].settled_steps)
        rows = []
        for st in learning.settings:
            settled, first = st.median_settled_step, st.median_first_optimal_step
            rows.append(
                [
                    escape(st.name),  # contains the --phi text
                    f"{st.settled_runs}/{runs}",
                    "never" if settled is None else fmt(settled, 6),
                    "never" if first is None else fmt(first, 6),
                    fmt(float(sum(st.final_policy_diff) / runs), 3),
                    fmt(float(sum(st.final_v_error) / runs), 4),
                ]
            )
        console.print(
            table(
                f"Q-learning: {runs} runs x {config.steps} steps, epsilon {config.epsilon:g}, "
                f"alpha = 1/N^{config.step_exponent:g}",
                [
                    "setting",
                    "settled runs",
                    "median settle step",
                    "median first optimal step",
                    "final PolicyDiff",
                    "final ||V*-V_t||",
                ],
                rows,
            )
        )
    summary = "all identities hold" if result.identities_hold else "AN IDENTITY FAILED"
    console.print(f"index base {problem.index_base}: {summary}")


def register(app: typer.Typer) -> None:
    app.command("shape")(shape)
