"""``orl riverswim``: CE-OPO on RiverSwim, exact at every step (assignment part 2)."""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import check_dask, execute_sweep, run_seed
from orlcli.cli.options import (
    CommonOptions,
    SweepOptions,
    choice,
    common_options,
    count_opt,
    opt,
    resolve_workers,
    unset_opt,
)

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.riverswim import RiverSwimResult

COMMAND = "riverswim"


class Variant(enum.StrEnum):
    standard = "standard"
    uniform_reward = "uniform-reward"


@common_options
def riverswim(
    states: Annotated[int, count_opt("S, the number of states (2 to 1000).")] = 4,
    gamma: Annotated[float, opt("Discount, above 0 and at most 0.999999.")] = 0.98,
    epsilon: Annotated[
        float, opt("Exploration rate of the epsilon-greedy behaviour, in [0, 1].")
    ] = 0.15,
    alpha: Annotated[float, opt("Smoothing parameter of P^ and R^ (0 to 1e9).")] = 0.1,
    horizon: Annotated[int, count_opt("T, steps per run (1 to 1e9; 1e6 is accepted).")] = 1_000_000,
    variant: Annotated[
        list[Variant] | None,
        unset_opt(
            "standard, or uniform-reward (r(L, right) ~ Unif[0, 2]); repeat the option "
            "to run both, which adds the part (iii) comparison (default: standard).",
            parser=choice(Variant),
        ),
    ] = None,
    runs: Annotated[int, count_opt("Independent runs per variant (1 to 10000).")] = 10,
    record: Annotated[
        str,
        opt(
            "When metrics are recorded: 'log:N' (N log-spaced times in 1..T), 'every:K' "
            "(every K-th step) or both, comma-separated, e.g. log:200,every:10000; T is always "
            "recorded. At most 1e6 times per run and 1e7 over all runs."
        ),
    ] = "log:200",
    sweep: SweepOptions = SweepOptions(),
    *,
    common: CommonOptions,
) -> None:
    """Run CE-OPO on RiverSwim, re-solving the empirical MDP exactly at every step.

    Writes metrics.csv (Q error, PolicyDiff and ReturnLoss at each recorded time of
    each run), one PNG per metric, trials.jsonl (the resume log) and, with both
    variants, the part (iii) comparison.
    """
    from orlcli.experiments.riverswim import RiverSwimConfig, run_riverswim
    from orlcli.output.figures_riverswim import figures

    config = RiverSwimConfig(
        states=states,
        gamma=gamma,
        epsilon=epsilon,
        alpha=alpha,
        horizon=horizon,
        variants=tuple(v.value for v in variant) if variant else ("standard",),
        runs=runs,
        record=record,
        seed=run_seed(common, sweep.resume),
    )
    n_workers = resolve_workers(sweep.workers)
    check_dask(sweep.dask, sweep.dask_timeout)
    code = execute_sweep(
        COMMAND,
        common,
        config,
        run_riverswim,
        sweep,
        workers=n_workers,
        figures=figures,
        show=_show,
    )
    raise typer.Exit(code)


def _show(console: Console, result: RiverSwimResult) -> None:
    from orlcli.experiments.riverswim import METRICS
    from orlcli.output.console import fmt, table

    cfg = result.config
    rows = [
        [s + 1, fmt(float(q[0]), 6), fmt(float(q[1]), 6), result.optimal_policy[s]]
        for s, q in enumerate(result.q_star)
    ]
    title = f"Q* of {cfg.states}-state RiverSwim, gamma = {cfg.gamma} (state 1 = left bank)"
    console.print(table(title, ["state", "Q*(s, left)", "Q*(s, right)", "pi*(s)"], rows))
    res = result.results()

    def ci(pair: list[float] | None) -> str:
        return "n/a" if pair is None else f"[{fmt(pair[0])}, {fmt(pair[1])}]"

    rows = []
    for name, v in res["variants"].items():
        rows += [[name, m, fmt(v["final"][m]), ci(v["final_ci95"][m])] for m in METRICS]
        settle = v["settle_time"]
        runs = f"{settle['n_settled']}/{cfg.runs} runs settle"
        rows.append([name, "settle time", f"median {fmt(settle['median'])}", runs])
    title = (
        f"At T = {cfg.horizon}: means over {cfg.runs} runs, 95% t-intervals; settle time = "
        "first t after which the greedy policy stays optimal"
    )
    console.print(table(title, ["variant", "quantity", "mean", "95% CI"], rows))
    comparison = res["comparison"]
    if comparison is not None:
        a, b = comparison["variants"]
        rows = [
            [
                r["metric"],
                fmt(r["difference"]),
                ci(r["difference_ci95"]),
                fmt(r["welch_p"], 3),
                fmt(r["mann_whitney_p"], 3),
                "yes" if r["meaningful"] else "no",
            ]
            for r in comparison["rows"]
        ]
        header = ["quantity", "difference", "95% CI", "Welch p", "M-W p", "meaningful"]
        console.print(table(f"Part (iii): {b} - {a}", header, rows))
        for r in comparison["rows"]:
            console.print(r["statement"], highlight=False)
        console.print(comparison["statement"], highlight=False)
    solver = res["solver"]
    console.print(
        f"Exact per-step solve: max Bellman residual {fmt(solver['max_bellman_residual'], 3)}, "
        f"so ||Q_t - Q^*_t|| <= {fmt(solver['error_bound'], 3)} at every step.",
        highlight=False,
    )


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(riverswim)
