"""``orl doublepole``: CMA-ES, random search and eNAC on double-pole balancing (the paper).

A sibling of ``orl neuroevo``, not an ``--env`` of it: their options differ (a sweep over
lists here, one CartPole architecture there). The engine is ``orlcli.experiments.doublepole``;
``--replay THETA`` trains nothing and replays one policy (``orlcli.cli.replay``).
"""

from __future__ import annotations

from typing import Annotated

import typer

from orlcli.cli.common import check_dask, execute, run_seed
from orlcli.cli.options import (
    DASK_TIMEOUT_DEFAULT,
    CommonOptions,
    DaskOption,
    DaskTimeoutOption,
    ResumeOption,
    WorkersOption,
    common_options,
    parse_count,
    parse_float_list,
    resolve_workers,
)
from orlcli.cli.replay import MaxFramesOption, RenderOption, ReplayOption, exit_if_replay
from orlcli.errors import ConfigError

COMMAND = "doublepole"


def _numbers(text: str, field: str) -> tuple[float, ...]:
    """A comma-separated list of finite numbers (the config checks that they are > 0)."""
    if text.strip(" ,") == "":
        raise ConfigError(field, "a non-empty comma-separated list of numbers > 0", "an empty list")
    try:
        return tuple(parse_float_list(text))
    except typer.BadParameter:
        raise ConfigError(field, "a comma-separated list of numbers > 0", text) from None


def _listed(text: str) -> typer.models.OptionInfo:
    """A list option whose default (the paper's grid) the help states."""
    return typer.Option(help=text, show_default=False)


def _names(text: str) -> tuple[str, ...]:
    parts = tuple(p.strip().lower() for p in text.split(","))
    if all(p == "" for p in parts):
        raise ConfigError("optimizer", "cma, random or nac (comma-separated)", "an empty list")
    return parts


@common_options
def doublepole(
    ctx: typer.Context,
    optimizer: Annotated[
        str,
        typer.Option(
            help="Optimizers to sweep, comma-separated: cma, random, nac (cma,random is Table 1)."
        ),
    ] = "cma,random",
    sigma0: Annotated[
        str | None,
        _listed("CMA-ES initial step sizes (default: 0.001,0.01,0.1,1,5,10,15,20,25,50)."),
    ] = None,
    theta_max: Annotated[
        str | None,
        _listed("Random-search box half-widths (default: 0.001,0.01,0.1,1,5,...,35,50)."),
    ] = None,
    alpha: Annotated[
        str | None, _listed("eNAC step sizes (default: 0.0001,0.001,0.01,0.1,0.3).")
    ] = None,
    nac_sigma: Annotated[
        str | None, _listed("eNAC initial exploration sigmas (default: 0.1,1,5,10,15,25,50,100).")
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
    cma_engine: Annotated[
        str | None,
        typer.Option(
            help="CMA-ES engine: batch (a setting's trials in lockstep) or pycma (one trial at "
            "a time). Default: batch, or pycma with --cma-active or --cma-stop.",
            show_default=False,
        ),
    ] = None,
    cma_active: Annotated[
        bool,
        typer.Option(
            "--cma-active/--no-cma-active",
            help="CMA-ES with pycma's active covariance update (pycma's default; the paper's "
            "Shark 2.3 CMA-ES had none); implies --cma-engine pycma.",
        ),
    ] = False,
    workers: WorkersOption = None,
    dask: DaskOption = None,
    dask_timeout: DaskTimeoutOption = DASK_TIMEOUT_DEFAULT,
    resume: ResumeOption = None,
    replay: ReplayOption = None,
    render: RenderOption = None,
    max_frames: MaxFramesOption = None,
    *,
    common: CommonOptions,
) -> None:
    """Double-pole balancing: CMA-ES vs random search vs eNAC (Table 1 and Figure 1 of the paper).

    Writes table1.csv, comparisons.csv, trials.csv, curves.csv, trials.jsonl (the
    resume log) and figure1.png.
    """
    from orlcli.experiments.doublepole import DoublePoleConfig, run_doublepole
    from orlcli.output.console_doublepole import render as render_table
    from orlcli.output.figures_doublepole import figures

    exit_if_replay(ctx, replay, render, max_frames, common)  # --replay trains nothing
    n_workers = resolve_workers(workers)
    given = {"sigma0": sigma0, "theta_max": theta_max, "alpha": alpha, "nac_sigma": nac_sigma}
    lists = {name: _numbers(text, name) for name, text in given.items() if text is not None}
    config = DoublePoleConfig(
        optimizers=_names(optimizer),
        nac_episodes=nac_episodes,
        start_radius=start_radius,
        trials=trials,
        budget=budget,
        max_redraws=max_redraws,
        cma_stop=cma_stop,
        flat_escape=flat_escape,
        cma_engine=cma_engine,
        cma_active=cma_active,
        seed=run_seed(common, resume),
        **lists,
    )
    check_dask(dask, dask_timeout)
    code = execute(
        COMMAND,
        common,
        config,
        lambda ctx: run_doublepole(
            config, workers=n_workers, progress=ctx.progress, log=ctx.trial_log(), dask_address=dask
        ),
        figures=figures,
        render=render_table,
        resume_dir=resume,
    )
    raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(doublepole)
