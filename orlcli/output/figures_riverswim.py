"""Figures of `orl riverswim`: one per metric against t (log x-axis), variants overlaid.

Each figure shows, per variant, the mean over runs (a thick line, solid for the standard
variant, dashed for uniform-reward), a 95% band (the t-interval of the mean at each
recorded time, shaded), and every single run drawn faintly and thin, so the mean stands
out. The band is clipped to the range the runs cover at that time, so a count never
shows a band below 0 and a log axis never a band through 0. The Q error also gets a log
y-axis, since it falls over orders of magnitude.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from orlcli.experiments.riverswim import METRICS, RiverSwimResult
from orlcli.output.plotting import (
    LINE_STYLES,
    integer_ticks,
    note_on_axes,
    page_size,
    plain_log_ticks,
    subplots,
)
from orlcli.stats import t_band

LABELS = {
    "q_error": r"$\|Q^* - Q_t\|_\infty$",
    "policy_diff": r"PolicyDiff$(t) = \#\{s: \hat\pi_t(s) \neq \pi^*(s)\}$",
    "return_loss": r"ReturnLoss$(t) = Q^*(1,\mathrm{right}) - Q^{\hat\pi_t}(1,\mathrm{right})$",
}
COLORS = {"standard": "tab:blue", "uniform-reward": "tab:orange"}
STYLES = {"standard": "-", "uniform-reward": "--"}


def metric_figure(result: RiverSwimResult, metric: str) -> Any:
    """The figure of one metric for every variant of a run."""
    cfg = result.config
    t = result.times
    fig, ax = subplots(figsize=page_size(4.0))
    for k, (name, vr) in enumerate(result.variants.items()):
        color = COLORS.get(name, f"C{k}")
        style = STYLES.get(name, LINE_STYLES[k % len(LINE_STYLES)])
        values = vr.metric(metric).astype(float)
        for run in values:
            ax.plot(t, run, color=color, alpha=0.15, linewidth=0.6, linestyle=style)
        mean, lo, hi = t_band(values)
        # the t-interval is clipped to the range the runs cover (it cannot go below a count of 0)
        lo, hi = np.maximum(lo, values.min(axis=0)), np.minimum(hi, values.max(axis=0))
        ax.fill_between(t, lo, hi, color=color, alpha=0.25, linewidth=0)
        runs = values.shape[0]
        label = f"{name}: mean of {runs} runs" if runs > 1 else f"{name}: 1 run (no band)"
        # a line through one or two recorded times would be invisible: mark the points
        marker = "o" if len(t) < 3 else None
        ax.plot(t, mean, color=color, linewidth=2.2, linestyle=style, marker=marker, label=label)
    ax.set_xscale("log")
    if metric == "q_error" and np.all(np.asarray(result_values(result, metric)) > 0):
        ax.set_yscale("log")
    if len(t) < 3:
        note_on_axes(ax, f"only {len(t)} recorded time{'s' if len(t) > 1 else ''}", y=0.9)
    if metric == "policy_diff":
        integer_ticks(ax, "y")
    plain_log_ticks(ax, "x")
    ax.set_xlabel("t (steps)")
    ax.set_ylabel(LABELS[metric], fontsize=9)
    ax.set_title(
        f"CE-OPO on {cfg.states}-state RiverSwim ($\\gamma$={cfg.gamma}, "
        f"$\\epsilon$={cfg.epsilon}, $\\alpha$={cfg.alpha})\n"
        "thick: mean over runs, band: its 95% CI, thin: each run",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def result_values(result: RiverSwimResult, metric: str) -> np.ndarray:
    """Every recorded value of ``metric``, all variants and runs together."""
    return np.concatenate([vr.metric(metric).ravel() for vr in result.variants.values()])


def figures(result: RiverSwimResult) -> list[tuple[str, Any]]:
    """One figure per metric: q_error.png, policy_diff.png, return_loss.png."""
    return [(f"{metric}.png", metric_figure(result, metric)) for metric in METRICS]
