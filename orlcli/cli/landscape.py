"""``orl landscape``: 2-D slices of the double-pole fitness around a point (paper Fig. 2)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import RunContext, execute, run_seed
from orlcli.cli.options import (
    CommonOptions,
    common_options,
    count_opt,
    opt,
    parse_float_list,
    parsed,
    unset_opt,
)
from orlcli.errors import ConfigError

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.landscape import LandscapeResult

COMMAND = "landscape"


@common_options
def landscape(
    slice_: Annotated[
        list[str] | None,
        unset_opt(
            "Two different coordinates i,j in 1..6 to vary (theta_i on x, theta_j on y); "
            "repeat for more panels (default: the paper's 2,6 and 2,5).",
            "--slice",
        ),
    ] = None,
    center: Annotated[
        str | None,
        unset_opt(
            "The point the slices go through: 6 comma-separated numbers "
            "(default: the paper's theta* = -4.19408,-13.2605,-1.54318,-36.91,4.39037,3.53484)."
        ),
    ] = None,
    span: Annotated[
        str,
        opt(
            "Half-width of the axes around the center: one number for both, or A,B "
            "for theta_i and theta_j separately (each > 0)."
        ),
    ] = "5",
    grid: Annotated[
        int,
        count_opt(
            "Grid points per axis (2 to 1000, and grid^2 x slices <= 1e6); an odd grid "
            "puts the center exactly on a cell."
        ),
    ] = 201,
    max_steps: Annotated[int, count_opt("Episode cap (1 to 100000); the paper's is 1000.")] = 1000,
    *,
    common: CommonOptions,
) -> None:
    """Map steps balanced over 2-D slices of the linear-policy space (paper Fig. 2).

    Each slice varies theta_i and theta_j on a grid with the other four coordinates
    fixed at the center. Writes landscape_<i>_<j>.csv per slice (theta_i, theta_j,
    steps), landscape.png and summary.json. Deterministic: --seed is recorded but
    changes nothing (there is no randomness).
    """
    from orlcli.envs import doublepole as dp
    from orlcli.experiments.landscape import PAPER_SLICES, LandscapeConfig, run_landscape
    from orlcli.output.figures_landscape import figures

    spans = _span(span)
    slices = tuple(_slice(text) for text in slice_) if slice_ else PAPER_SLICES
    point = dp.THETA_STAR if center is None else tuple(parsed(parse_float_list, center, "--center"))
    config = LandscapeConfig(
        center=point,
        slices=slices,
        span=spans,
        grid=grid,
        max_steps=max_steps,
        seed=run_seed(common),
    )

    def run(ctx: RunContext) -> LandscapeResult:
        return run_landscape(config, progress=ctx.progress)

    kernel = {"doublepole": dp.kernel_identity(dp.VECTORISED)}
    code = execute(
        COMMAND, common, config, run, figures=figures, show=_show, draws=False, kernel=kernel
    )
    raise typer.Exit(code)


def _span(text: str) -> tuple[float, float]:
    values = parsed(parse_float_list, text, "--span")
    if len(values) == 1:
        return (values[0], values[0])
    if len(values) != 2:
        raise ConfigError("span", "one number, or two as A,B", text)
    return (values[0], values[1])


def _slice(text: str) -> tuple[int, int]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ConfigError("slice", "two coordinates i,j in 1..6, e.g. 2,6", text)
    return (int(parts[0]), int(parts[1]))


def _show(console: Console, result: LandscapeResult) -> None:
    from orlcli.output.console import fmt, table

    cfg = result.config
    res = result.results()
    slices = res["slices"]

    def share(count: int, fraction: float) -> str:
        return f"{count} ({fmt(100 * fraction, 3)}%)"

    def around(coordinate: int, half_width: float) -> str:
        return f"{fmt(cfg.center[coordinate - 1], 7)} ± {fmt(half_width, 3)}"

    quantities = [
        ("theta_i", [around(s["slice"][0], cfg.span[0]) for s in slices]),
        ("theta_j", [around(s["slice"][1], cfg.span[1]) for s in slices]),
        (
            f"cells at {cfg.max_steps}",
            [share(s["successes"], s["success_fraction"]) for s in slices],
        ),
        ("median steps", [fmt(s["median_steps"]) for s in slices]),
        ("distinct values", [s["distinct_values"] for s in slices]),
        (
            "largest plateau",
            [
                f"{s['largest_plateau_steps']} steps, "
                f"{fmt(100 * s['largest_plateau_fraction'], 3)}% of cells"
                for s in slices
            ],
        ),
        ("neighbour change", [fmt(s["neighbour_change_fraction"], 3) for s in slices]),
        ("center cell", ["n/a" if s["center_cell"] is None else s["center_cell"] for s in slices]),
    ]
    where = "theta*" if cfg.center_is_theta_star else "the center"
    console.print(
        table(
            f"Steps balanced on {cfg.grid}x{cfg.grid} grids around {where} "
            f"(its fitness: {result.slices[0].center_steps} of {cfg.max_steps})",
            ["quantity", *(f"theta_{s['slice'][0]} x theta_{s['slice'][1]}" for s in slices)],
            [[name, *values] for name, values in quantities],
        )
    )


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(landscape)
