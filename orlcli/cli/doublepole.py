"""``orl doublepole``: the paper's double-pole sweep (Table 1 and Fig. 1).

CMA-ES, random weight guessing and episodic NAC on double-pole balancing with
linear policies (Heidrich-Meisner & Igel 2008). A sibling of ``orl neuroevo``
rather than an ``--env`` of it: the two share the trial loop, executor, resume log
and writers, but their options differ (a sweep over lists here, one CartPole
architecture there). The engine is ``orlcli.experiments.doublepole``.
"""

from __future__ import annotations

from typing import Annotated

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
    parse_float_list,
    resolve_workers,
)
from orlcli.cli.resume import open_resume, resume_seed, start_log
from orlcli.errors import ConfigError

COMMAND = "doublepole"


def _numbers(text: str | None, field: str) -> tuple[float, ...] | None:
    """A comma-separated list of finite numbers, or None when the option was not given."""
    if text is None:
        return None
    if text.strip(" ,") == "":
        raise ConfigError(field, "a non-empty comma-separated list of numbers > 0", "an empty list")
    try:
        return tuple(parse_float_list(text))
    except typer.BadParameter:
        raise ConfigError(field, "a comma-separated list of numbers > 0", text) from None


def _names(text: str) -> tuple[str, ...]:
    parts = tuple(p.strip().lower() for p in text.split(","))
    if all(p == "" for p in parts):
        raise ConfigError("optimizer", "cma, random or nac (comma-separated)", "an empty list")
    return parts


def doublepole(
    optimizer: Annotated[
        str,
        typer.Option(
            help="Optimizers to sweep, comma-separated: cma, random, nac (cma,random is Table 1)."
        ),
    ] = "cma,random",
    sigma0: Annotated[
        str | None,
        typer.Option(
            help="CMA-ES initial step sizes (default: 0.001,0.01,0.1,1,5,10,15,20,25,50).",
            show_default=False,
        ),
    ] = None,
    theta_max: Annotated[
        str | None,
        typer.Option(
            help="Random-search box half-widths (default: 0.001,0.01,0.1,1,5,...,35,50).",
            show_default=False,
        ),
    ] = None,
    alpha: Annotated[
        str | None,
        typer.Option(
            help="eNAC step sizes (default: 0.0001,0.001,0.01,0.1,0.3).", show_default=False
        ),
    ] = None,
    nac_sigma: Annotated[
        str | None,
        typer.Option(
            help="eNAC initial exploration sigmas (default: 0.1,1,5,10,15,25,50,100).",
            show_default=False,
        ),
    ] = None,
    nac_episodes: Annotated[
        int,
        typer.Option(parser=parse_count, help="Stochastic episodes per eNAC update (>= 8)."),
    ] = 8,
    start_radius: Annotated[
        float | None,
        typer.Option(
            help="Start eNAC uniformly within this radius of the paper's theta* (Fig. 1d); "
            "default: at theta = 0.",
            show_default=False,
        ),
    ] = None,
    trials: Annotated[
        int, typer.Option(parser=parse_count, help="Independent trials per setting.")
    ] = 500,
    budget: Annotated[int, typer.Option(parser=parse_count, help="Episodes per trial.")] = 10000,
    max_redraws: Annotated[
        int,
        typer.Option(
            parser=parse_count,
            help="CMA-ES redraws of one candidate outside [-50,50]^6 before it is clipped.",
        ),
    ] = 1000,
    cma_stop: Annotated[
        bool,
        typer.Option(
            "--cma-stop/--no-cma-stop",
            help="End a CMA-ES trial on pycma's own termination criteria (default: ignore them "
            "and spend the whole budget, as the paper does).",
        ),
    ] = False,
    flat_escape: Annotated[
        bool,
        typer.Option(
            "--flat-escape/--no-flat-escape",
            help="CMA-ES: enlarge sigma after a flat generation, as Hansen's reference code "
            "does (pycma 4 does not; needed to leave the plateau at small --sigma0).",
        ),
    ] = False,
    workers: WorkersOption = None,
    dask: Annotated[
        str | None,
        typer.Option(
            help="Run the trials on the Dask scheduler at tcp://HOST:PORT (pip install -e "
            '".[dask]"); results equal a local run.',
            show_default=False,
        ),
    ] = None,
    resume: ResumeOption = None,
    seed: SeedOption = None,
    out: OutOption = None,
    force: ForceOption = False,
    json_out: JsonOption = False,
    quiet: QuietOption = False,
    plots: PlotsOption = True,
) -> None:
    """Double-pole balancing: CMA-ES vs random search vs eNAC (Table 1 and Figure 1 of the paper).

    Writes table1.csv, comparisons.csv, trials.csv, curves.csv, trials.jsonl (the
    resume log) and figure1.png.
    """
    from orlcli.experiments.doublepole import DoublePoleConfig

    options = CommonOptions(out, force, json_out, quiet, plots, seed)
    n_workers = resolve_workers(workers)
    run_seed = resume_seed(resume, seed, out) if resume is not None else seed_of(options)
    lists = {
        name: value
        for name, value in (
            ("sigma0", _numbers(sigma0, "sigma0")),
            ("theta_max", _numbers(theta_max, "theta_max")),
            ("alpha", _numbers(alpha, "alpha")),
            ("nac_sigma", _numbers(nac_sigma, "nac_sigma")),
        )
        if value is not None
    }
    config = DoublePoleConfig(
        optimizers=_names(optimizer),
        nac_episodes=nac_episodes,
        start_radius=start_radius,
        trials=trials,
        budget=budget,
        max_redraws=max_redraws,
        cma_stop=cma_stop,
        flat_escape=flat_escape,
        seed=run_seed,
        **lists,
    )
    if dask is not None:
        from orlcli.parallel import check_dask_address

        check_dask_address(dask)
    done, log = ({}, None)
    if resume is not None:
        from orlcli.experiments.doublepole import TrialResult

        done, log = open_resume(resume, COMMAND, config, TrialResult.from_json)
    code = execute(
        COMMAND,
        options,
        config,
        compute=lambda ctx: _compute(ctx, n_workers, dask, done, log),
        results_of=_results,
        write=_write,
        render=_render,
        seed=run_seed,
        resume_dir=resume,
    )
    raise typer.Exit(code)


def _compute(ctx: RunContext, workers: int, dask: str | None, done: dict, log):
    from orlcli.experiments.doublepole import run_doublepole, trial_specs

    log = start_log(ctx, COMMAND, log)
    total = len(trial_specs(ctx.config))
    if done:
        ctx.note(f"resuming: {len(done)} of {total} trials already finished")
    with ctx.progress("trials", total) as advance:
        advance(len(done))

        def on_trial(result) -> None:
            log.append(result.key, result.to_json())
            advance(1)

        return run_doublepole(
            ctx.config, workers=workers, done=done, on_trial=on_trial, dask_address=dask
        )


def _results(result) -> dict:
    from orlcli.experiments.doublepole import results_dict

    return results_dict(result)


def _write(ctx: RunContext, result) -> None:
    from orlcli.output.summary import jsonable

    rows = [jsonable(s) for s in result.settings]
    ctx.run_dir.write_csv("table1.csv", list(rows[0]), [list(r.values()) for r in rows])
    comparisons = [jsonable(c) for c in result.comparisons]
    if comparisons:
        ctx.run_dir.write_csv(
            "comparisons.csv", list(comparisons[0]), [list(c.values()) for c in comparisons]
        )
    ctx.run_dir.write_csv(
        "trials.csv",
        [
            "optimizer",
            "value",
            "nac_sigma",
            "trial",
            "seed",
            "solved",
            "episodes",
            "best_steps",
            "stop_reason",
            "redraws",
            "fallbacks",
            "flat_generations",
            "skipped_updates",
            *[f"theta_{i}" for i in range(1, 7)],
        ],
        [
            [
                t.optimizer,
                t.value,
                t.nac_sigma,
                t.trial,
                t.seed,
                t.solved,
                t.episodes,
                t.best_steps,
                t.stop_reason,
                t.redraws,
                t.fallbacks,
                t.flat_generations,
                t.skipped_updates,
                *t.theta_best,
            ]
            for t in result.trials
        ],
    )
    ctx.run_dir.write_csv(
        "curves.csv",
        ["optimizer", "parameter", "value", "nac_sigma", "episode", "median", "q25", "q75"],
        [
            [c.setting.optimizer, c.setting.parameter, c.setting.value, c.setting.nac_sigma, *p]
            for c in result.curves
            for p in zip(c.episodes, c.median, c.q25, c.q75, strict=True)
        ],
    )
    if ctx.options.plots:
        from orlcli.output import figures_doublepole as figures

        fig = figures.figure1(result)
        ctx.run_dir.save_figure("figure1.png", fig)
        figures.close(fig)


def _render(console, result) -> None:
    from orlcli.output.console import fmt, table

    rows = [
        [
            s.label,
            f"{s.successes}/{s.trials}",
            f"{fmt(s.success_rate, 3)} [{fmt(s.ci_low, 3)}, {fmt(s.ci_high, 3)}]",
            "n/a" if s.paper_successes is None else f"{s.paper_successes}/500",
            "n/a" if s.paper_p_value is None else fmt(s.paper_p_value, 3),
            "n/a" if s.episodes_median_solved is None else fmt(s.episodes_median_solved),
        ]
        for s in result.settings
    ]
    out = table(
        "Table 1 (rate with Wilson 95% CI; p: Fisher's exact test, ours vs the paper)",
        ["setting", "successes", "rate [95% CI]", "paper", "p", "median episodes"],
        rows,
    )
    # Fold, never cut, a long label: "theta_max=0.001" and "theta_max=0.01" must stay apart.
    out.columns[0].overflow = "fold"
    console.print(out)
    fallbacks = sum(s.fallbacks for s in result.settings)
    redraws = sum(s.redraws for s in result.settings)
    if redraws or fallbacks:
        console.print(
            f"CMA-ES: {redraws} candidates outside [-50,50]^6 redrawn (no episode spent), "
            f"{fallbacks} clipped into the box after --max-redraws redraws.",
            highlight=False,
        )


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(doublepole)
