"""The console page of ``orl doublepole``: Table 1 and the CMA-ES box counters."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.experiments.doublepole import DoublePoleResult


def show(console: Console, result: DoublePoleResult) -> None:
    """Table 1 (rates with Wilson intervals beside the paper's counts), then the redraws."""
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
