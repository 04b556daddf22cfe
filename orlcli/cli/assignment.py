"""``orl assignment``: the whole assignment in one call, one sub-directory per part.

The engine (``orlcli.experiments.assignment``) runs every part in this process and
keeps their results in memory; each part's files, its own ``summary.json`` and its
figures go to ``<out>/<part>``, exactly as its command would write them. The
top-level ``summary.json`` lists every part's command line, exit code and headline.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from orlcli.cli.common import RunContext, execute, run_seed
from orlcli.cli.options import CommonOptions, common_options, resolve_workers

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.assignment import AssignmentResult

COMMAND = "assignment"


@common_options
def assignment(
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="Tiny budgets: checks the pipeline in seconds; not the real numbers."
        ),
    ] = False,
    *,
    common: CommonOptions,
) -> None:
    """Reproduce the whole assignment: parts 1.1, 1.2, 2 and 3, one sub-directory each.

    Exit 0 when every part succeeds, otherwise the largest exit code of a part.
    """
    from orlcli.experiments.assignment import AssignmentConfig, run_assignment

    n_workers = resolve_workers(None)
    config = AssignmentConfig(seed=run_seed(common), quick=quick, plots=common.plots)

    def run(ctx: RunContext) -> AssignmentResult:
        from orlcli.output.writers import write_assignment_parts

        seconds: dict[str, float] = {}
        result = run_assignment(
            config, workers=n_workers, progress=ctx.progress, log_for=ctx.part_log, seconds=seconds
        )
        return write_assignment_parts(ctx.run_dir, result, common.plots, seconds, ctx.part_logs)

    code = execute(COMMAND, common, config, run, show=_show, exit_code_of=lambda r: r.exit_code)
    raise typer.Exit(code)


def _show(console: Console, result: AssignmentResult) -> None:
    from orlcli.output.console import table
    from orlcli.output.writers import QUICK_BANNER

    if result.config.quick:
        console.print(f"[bold red]{QUICK_BANNER}[/]", soft_wrap=True)
    rows = [
        [p.part.name, p.part.command, p.exit_code, "ok" if p.exit_code == 0 else "FAILED"]
        for p in result.parts
    ]
    console.print(table("The assignment, reproduced", ["part", "command", "exit", "verdict"], rows))


def register(app: typer.Typer) -> None:
    app.command(COMMAND)(assignment)
