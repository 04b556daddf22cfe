"""``orl gauss``: Monte Carlo checks of the Gaussian facts (assignment part 1.1)."""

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
    SeedOption,
    parse_count,
    parse_count_list,
    parse_float_list,
)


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
    seed: SeedOption = None,
    out: OutOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
    quiet: QuietOption = False,
    plots: PlotsOption = True,
) -> None:
    """Check every Gaussian fact of SPEC.md: claim, theory, observed, tolerance, verdict.

    Exit 0 when every claim holds, 1 when one fails.
    """
    from orlcli.experiments.gauss import GaussConfig

    options = CommonOptions(out, force, json, quiet, plots, seed)
    run_seed = seed_of(options)
    config = GaussConfig(
        dim=dim,
        m=tuple(_option_list(parse_count_list, m, "--m")),
        samples=samples,
        weights=tuple(_option_list(parse_float_list, weights, "--weights")),
        seed=run_seed,
    )
    code = execute(
        "gauss",
        options,
        config,
        compute=_compute,
        results_of=_results,
        write=_write,
        render=_render,
        exit_code_of=lambda result: 0 if result.all_passed else 1,
        seed=run_seed,
    )
    raise typer.Exit(code)


def _option_list(parse, text: str | None, option: str) -> list:
    if text is None:
        return []
    try:
        return parse(text)
    except typer.BadParameter as error:
        raise typer.BadParameter(str(error), param_hint=f"'{option}'") from None


def _compute(ctx: RunContext):
    from orlcli.experiments.gauss import run_gauss

    return run_gauss(ctx.config)


def _results(result) -> dict:
    from orlcli.experiments.gauss import results_dict

    return results_dict(result)


def _write(ctx: RunContext, result) -> None:
    ctx.run_dir.write_csv(
        "claims.csv",
        ["id", "statement", "theory", "observed", "tolerance", "passed"],
        [[c.id, c.statement, c.theory, c.observed, c.tolerance, c.passed] for c in result.claims],
    )
    n = result.config.dim
    ctx.run_dir.write_csv(
        "rank_by_m.csv", ["m", "rank", "min_m_n"], [[m, r, min(m, n)] for m, r in result.rank_curve]
    )
    ctx.run_dir.write_csv(
        "covariance_zw.csv",
        ["m", "row", "col", "empirical", "theory"],
        [
            [
                s.m,
                i + 1,
                j + 1,
                float(result.empirical_cov_zw[s.m][i, j]),
                float(s.weights @ s.weights) if i == j else 0.0,
            ]
            for s in result.sums
            for i in range(n)
            for j in range(n)
        ],
    )
    if ctx.options.plots:
        from orlcli.output import figures_gauss as figures

        for name, make in (
            ("likelihood.png", figures.likelihood_figure),
            ("projections.png", figures.projections_figure),
            ("covariance_zw.png", figures.covariance_figure),
            ("rank.png", figures.rank_figure),
        ):
            ctx.run_dir.save_figure(name, make(result))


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
    app.command("gauss")(gauss)
