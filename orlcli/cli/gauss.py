"""``orl gauss``: Monte Carlo checks of the Gaussian facts (assignment part 1.1)."""

from __future__ import annotations

from typing import Annotated

import typer

from orlcli.cli.common import execute, run_seed
from orlcli.cli.options import (
    CommonOptions,
    common_options,
    parse_count,
    parse_count_list,
    parse_float_list,
)

COMMAND = "gauss"


@common_options
def gauss(
    dim: Annotated[int, typer.Option(parser=parse_count, help="n, the dimension (1..200).")] = 5,
    m: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated numbers of summed vectors, e.g. 2,5,10 "
            "(default: n//2, n, 2n, covering m < n and m >= n).",
            show_default=False,
        ),
    ] = None,
    samples: Annotated[
        int, typer.Option(parser=parse_count, help="Monte Carlo samples per m (2..1e7).")
    ] = 100_000,
    weights: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated weights w_1..w_m for z_w (default: random positive).",
            show_default=False,
        ),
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
        m=tuple(_option_list(parse_count_list, m, "--m")),
        samples=samples,
        weights=tuple(_option_list(parse_float_list, weights, "--weights")),
        seed=run_seed(common),
    )
    code = execute(
        COMMAND,
        common,
        config,
        lambda ctx: run_gauss(config, progress=ctx.progress),
        figures=figures,
        render=_render,
        exit_code_of=lambda result: 0 if result.all_passed else 1,
    )
    raise typer.Exit(code)


def _option_list(parse, text: str | None, option: str) -> list:
    if text is None:
        return []
    try:
        return parse(text)
    except typer.BadParameter as error:
        raise typer.BadParameter(str(error), param_hint=f"'{option}'") from None


def _render(console, result) -> None:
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
