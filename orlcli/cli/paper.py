"""``orl paper``: Heidrich-Meisner & Igel (2008) in one run, Table 1, Fig. 1a-d and Fig. 2.

The engine (``orlcli.experiments.paper``) runs Table 1 and Fig. 1d as two sweeps of
``orl doublepole`` into one trial log, and Fig. 2 as ``orl landscape``; then it checks
the paper's significance statements on our counts. The run always ends with its report
(``orl report``): report.html, report.md and report.pdf in the run directory.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import check_dask, execute_sweep, run_seed
from orlcli.cli.options import (
    CommonOptions,
    SweepOptions,
    common_options,
    opt,
    parse_count,
    resolve_workers,
    unset_opt,
)

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.doublepole import SettingSummary
    from orlcli.experiments.paper import PaperResult

COMMAND = "paper"


@common_options
def paper(
    trials: Annotated[
        int | None,
        unset_opt(
            "Trials per setting (default: 500, the paper's; 3 with --quick).", parser=parse_count
        ),
    ] = None,
    quick: Annotated[
        bool,
        opt(
            "Tiny budgets (300 episodes per trial, a 21x21 Fig. 2): checks the pipeline "
            "in seconds; not the paper's numbers.",
            "--quick",
        ),
    ] = False,
    sweep: SweepOptions = SweepOptions(),
    *,
    common: CommonOptions,
) -> None:
    """The whole paper (Heidrich-Meisner & Igel 2008): Table 1, Figures 1a-d and 2, its tests.

    Runs CMA-ES over the paper's ten sigma0, random search over its twelve theta_max and
    eNAC over its 5 x 8 grid (Table 1, Fig. 1a-c), eNAC near theta* (Fig. 1d) and the
    fitness landscape (Fig. 2); checks each significance statement of the paper's
    section 4 on our counts; ends with the report (report.html, report.md, report.pdf).
    Writes table1.csv, fig1d.csv, comparisons.csv, statements.csv, trials.csv,
    curves.csv, landscape_2_6.csv, landscape_2_5.csv, trials.jsonl (the resume log),
    figure1.png, figure1d.png and figure2.png.
    """
    from orlcli.envs import doublepole as dp
    from orlcli.experiments.paper import PaperConfig, run_paper
    from orlcli.output.figures_paper import figures

    n_workers = resolve_workers(sweep.workers)
    config = PaperConfig(trials=trials, quick=quick, seed=run_seed(common, sweep.resume))
    check_dask(sweep.dask, sweep.dask_timeout)
    code = execute_sweep(
        COMMAND,
        _with_report(common),
        config,
        run_paper,
        sweep,
        workers=n_workers,
        figures=figures,
        show=_show,
        kernel={"doublepole": dp.kernel_identity(dp.VECTORISED, dp.SCALAR)},
    )
    raise typer.Exit(code)


def _show(console: Console, result: PaperResult) -> None:
    from orlcli.experiments.paper import QUICK_BANNER
    from orlcli.output.console import fmt, table

    if result.config.quick:
        console.print(
            f"[bold red]{QUICK_BANNER}[/]: the verdicts below test nothing", soft_wrap=True
        )

    def row(s: SettingSummary, label: str) -> list[str]:
        return [
            label,
            f"{s.successes}/{s.trials}",
            f"{fmt(s.success_rate, 3)} [{fmt(s.ci_low, 3)}, {fmt(s.ci_high, 3)}]",
            "n/a" if s.paper_successes is None else f"{s.paper_successes}/500",
            "n/a" if s.paper_p_value is None else fmt(s.paper_p_value, 3),
        ]

    # eNAC's grid is 40 rows, nearly all 0 of 0: only those where ours or the paper's solved
    shown = [
        s
        for s in result.table1.settings
        if s.optimizer != "nac" or s.successes or s.paper_successes
    ]
    near = result.fig1d.settings[0]
    out = table(
        "Table 1 and Fig. 1d (eNAC: the settings where ours or the paper's solved; "
        "p: Fisher's exact test, ours vs the paper)",
        ["setting", "successes", "rate [95% CI]", "paper", "p"],
        [*(row(s, s.label) for s in shown), row(near, f"{near.label}, near theta* (Fig. 1d)")],
    )
    out.columns[0].overflow = "fold"
    console.print(out)
    statements = table(
        "The paper's statements (its section 4), checked on our counts",
        ["", "the paper says", "verdict"],
        [[str(s.number), s.claim, s.reading] for s in result.statements],
    )
    statements.columns[1].overflow = "fold"
    console.print(statements)


def _with_report(common: CommonOptions) -> CommonOptions:
    """The run's report is part of its output: always written."""
    return dataclasses.replace(common, report=True)


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(paper)
