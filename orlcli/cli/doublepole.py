"""``orl doublepole``: CMA-ES, random search and eNAC on double-pole balancing (the paper).

A sibling of ``orl neuroevo``, not an ``--env`` of it: their options differ (a sweep over
lists here, one CartPole architecture there). The engine is ``orlcli.experiments.doublepole``;
``--replay THETA`` trains nothing and replays one policy (``orlcli.cli.replay``).
"""

from __future__ import annotations

from typing import Annotated, Literal

import typer

from orlcli.cli.common import check_dask, execute_sweep, run_seed
from orlcli.cli.options import (
    CommonOptions,
    SweepOptions,
    choice,
    choice_list,
    common_options,
    count_opt,
    opt,
    parse_float_list,
    resolve_workers,
    unset_opt,
)
from orlcli.cli.replay import MaxFramesOption, RenderOption, ReplayOption, exit_if_replay
from orlcli.errors import ConfigError

COMMAND = "doublepole"
#: ``--optimizer``'s choices (``orlcli.experiments.doublepole.OptimizerName``; here, so that
#: ``--help`` loads no engine).
OPTIMIZERS = ("cma", "random", "nac")
#: ``--cma-engine``'s choices (``orlcli.experiments.doublepole.CMA_ENGINES``).
CmaEngine = Literal["batch", "pycma"]


def _numbers(text: str, field: str) -> tuple[float, ...]:
    """A comma-separated list of finite numbers (the config checks that they are > 0)."""
    if text.strip(" ,") == "":
        raise ConfigError(field, "a non-empty comma-separated list of numbers > 0", "an empty list")
    try:
        return tuple(parse_float_list(text))
    except typer.BadParameter:
        raise ConfigError(field, "a comma-separated list of numbers > 0", text) from None


def _names(text: str) -> tuple[str, ...]:
    """``--optimizer``'s names (its parser checked each is one of ``OPTIMIZERS``)."""
    return tuple(p.strip().lower() for p in text.split(","))


@common_options
def doublepole(
    ctx: typer.Context,
    optimizer: Annotated[
        str,
        opt(
            "Optimizers to sweep, comma-separated: cma, random, nac (cma,random is Table 1).",
            parser=choice_list(OPTIMIZERS),
        ),
    ] = "cma,random",
    # the lists' defaults are the paper's grids, which the help states
    sigma0: Annotated[
        str | None,
        unset_opt("CMA-ES initial step sizes (default: 0.001,0.01,0.1,1,5,10,15,20,25,50)."),
    ] = None,
    theta_max: Annotated[
        str | None,
        unset_opt("Random-search box half-widths (default: 0.001,0.01,0.1,1,5,...,35,50)."),
    ] = None,
    alpha: Annotated[
        str | None, unset_opt("eNAC step sizes (default: 0.0001,0.001,0.01,0.1,0.3).")
    ] = None,
    nac_sigma: Annotated[
        str | None, unset_opt("eNAC initial exploration sigmas (default: 0.1,1,5,10,15,25,50,100).")
    ] = None,
    nac_episodes: Annotated[int, count_opt("Stochastic episodes per eNAC update (>= 8).")] = 8,
    start_radius: Annotated[
        float | None,
        unset_opt(
            "Start eNAC uniformly within this radius of the paper's theta* (Fig. 1d); "
            "default: at theta = 0."
        ),
    ] = None,
    trials: Annotated[int, count_opt("Independent trials per setting.")] = 500,
    budget: Annotated[int, count_opt("Episodes per trial.")] = 10000,
    max_redraws: Annotated[
        int, count_opt("CMA-ES redraws of one candidate outside [-50,50]^6 before it is clipped.")
    ] = 1000,
    cma_stop: Annotated[
        bool,
        opt(
            "End a CMA-ES trial on pycma's own termination criteria (default: ignore them "
            "and spend the whole budget, as the paper does).",
            "--cma-stop/--no-cma-stop",
        ),
    ] = False,
    flat_escape: Annotated[
        bool,
        opt(
            "CMA-ES: enlarge sigma after a flat generation, as Hansen's reference code "
            "does (pycma 4 does not; needed to leave the plateau at small --sigma0).",
            "--flat-escape/--no-flat-escape",
        ),
    ] = False,
    cma_engine: Annotated[
        CmaEngine | None,
        unset_opt(
            "CMA-ES engine: batch (a setting's trials in lockstep) or pycma (one trial at "
            "a time). Default: batch, or pycma with --cma-active or --cma-stop.",
            parser=choice(CmaEngine),
        ),
    ] = None,
    cma_active: Annotated[
        bool,
        opt(
            "CMA-ES with pycma's active covariance update (pycma's default; the paper's "
            "Shark 2.3 CMA-ES had none); implies --cma-engine pycma.",
            "--cma-active/--no-cma-active",
        ),
    ] = False,
    sweep: SweepOptions = SweepOptions(),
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
    from orlcli.envs import doublepole as dp
    from orlcli.experiments.doublepole import DoublePoleConfig, run_doublepole
    from orlcli.output.console_doublepole import show
    from orlcli.output.figures_doublepole import figures

    exit_if_replay(ctx, replay, render, max_frames, common)  # --replay trains nothing
    n_workers = resolve_workers(sweep.workers)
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
        seed=run_seed(common, sweep.resume),
        **lists,
    )
    check_dask(sweep.dask, sweep.dask_timeout)
    code = execute_sweep(
        COMMAND,
        common,
        config,
        run_doublepole,
        sweep,
        workers=n_workers,
        figures=figures,
        show=show,
        # populations run in lanes, single episodes (eNAC's deterministic policy) scalar
        kernel={"doublepole": dp.kernel_identity(dp.VECTORISED, dp.SCALAR)},
    )
    raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(doublepole)
