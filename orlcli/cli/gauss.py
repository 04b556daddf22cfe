"""``orl gauss``: Monte Carlo checks of the Gaussian facts (assignment part 1.1)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import RunContext, execute, run_seed
from orlcli.cli.options import (
    CommonOptions,
    common_options,
    count_opt,
    parse_count_list,
    parse_float_list,
    parsed,
    unset_opt,
)

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.gauss import GaussResult

COMMAND = "gauss"


@common_options
def gauss(
    dim: Annotated[int, count_opt("n, the dimension (1..200).")] = 5,
    m: Annotated[
        str | None,
        unset_opt(
            "Comma-separated numbers of summed vectors, e.g. 2,5,10 "
            "(default: n//2, n, 2n, covering m < n and m >= n)."
        ),
    ] = None,
    samples: Annotated[int, count_opt("Monte Carlo samples per m (2..1e7).")] = 100_000,
    weights: Annotated[
        str | None,
        unset_opt("Comma-separated weights w_1..w_m for z_w (default: random positive)."),
    ] = None,
    *,
    common: CommonOptions,
) -> None:
    """Check the Gaussian facts of assignment part 1.1: claim, theory, observed, tolerance, verdict.

    Exit 0 when every claim holds, 1 when one fails.
    """
    from orlcli.experiments.gauss import GaussConfig, run_gauss
    from orlcli.output.figures_gauss import figures

    config = GaussConfig(
        dim=dim,
        m=tuple(parsed(parse_count_list, m, "--m")),
        samples=samples,
        weights=tuple(parsed(parse_float_list, weights, "--weights")),
        seed=run_seed(common),
    )

    def run(ctx: RunContext) -> GaussResult:
        return run_gauss(config, progress=ctx.progress)

    code = execute(
        COMMAND, common, config, run, figures=figures, show=_show, exit_code_of=_exit_code
    )
    raise typer.Exit(code)


def _exit_code(result: GaussResult) -> int:
    return 0 if result.all_passed else 1


def _show(console: Console, result: GaussResult) -> None:
    from orlcli.output.console import fmt, table

    rows = [
        [
            c.statement,
            fmt(c.theory, 6),
            fmt(c.observed, 6),
            fmt(c.tolerance, 3),
            "[green]pass[/]" if c.passed else "[red]FAIL[/]",
        ]
        for c in result.claims
    ]
    console.print(
        table("Gaussian facts", ["claim", "theory", "observed", "tolerance", "verdict"], rows)
    )
    verdict = "all claims hold" if result.all_passed else "SOME CLAIMS FAILED"
    console.print(f"{sum(c.passed for c in result.claims)}/{len(result.claims)} passed: {verdict}")


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(gauss)
