"""Figures of ``orl shape``: R against R' per state and action, and the learning curves.

Each function takes the engine's ``ShapeResult`` and returns a ``matplotlib.figure.Figure``
from ``orlcli.output.plotting`` (no pyplot, so figures never pile up); ``figures`` lists
a run's figures with their file names. User text (the --phi expression, action names
from an --mdp file) is escaped: a '$' would otherwise start mathtext.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from orlcli.experiments.shape import ShapeResult
from orlcli.output.plotting import (
    integer_ticks,
    note_on_axes,
    page_size,
    plain_log_ticks,
    series_style,
    subplots,
)


def plain(text: str) -> str:
    """``text`` shown literally by matplotlib: every '$' escaped, so no mathtext is parsed."""
    return str(text).replace("$", r"\$")


#: Most states drawn as bars; beyond, R and R' are lines (16 000 bars at S = 2000 and A = 4
#: took 20 s to draw).
MAX_BAR_STATES = 60
#: Most states with a tick each; beyond, a few whole-number ticks.
MAX_TICKED_STATES = 12


def rewards_figure(result: ShapeResult) -> Any:
    """Grouped bars of R(s, a) and R'(s, a) by state (lines for many states), one panel per
    action, two panels to a row."""
    problem = result.problem
    S, A = problem.R.shape
    numbers = np.array(problem.state_numbers)
    cols = 1 if A == 1 else 2
    rows = math.ceil(A / cols)
    fig, grid = subplots(
        rows, cols, figsize=page_size(0.7 + 2.5 * rows), squeeze=False, sharey=True
    )
    panels = list(grid.flat)
    for ax in panels[A:]:
        ax.set_visible(False)
    width = 0.4
    for a, ax in enumerate(panels[:A]):
        if S > MAX_BAR_STATES:
            ax.plot(numbers, problem.R[:, a], label="R (original)", color="#4c72b0", lw=0.8)
            ax.plot(
                numbers, result.shaped_reward[:, a], label="R' (shaped)", color="#dd8452", lw=0.8
            )
        else:
            ax.bar(
                numbers - width / 2, problem.R[:, a], width, label="R (original)", color="#4c72b0"
            )
            ax.bar(
                numbers + width / 2,
                result.shaped_reward[:, a],
                width,
                label="R' (shaped)",
                color="#dd8452",
            )
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.set_title(f"action {plain(problem.action_names[a])}", fontsize=10)
        ax.set_xlabel(f"state s (numbered from {problem.index_base})", fontsize=9)
        ax.tick_params(labelsize=8)
        if S <= MAX_TICKED_STATES:
            ax.set_xticks(numbers)
        else:
            integer_ticks(ax, "x")
    for row in grid:
        row[0].set_ylabel("reward", fontsize=9)
    panels[0].legend(fontsize=8)
    fig.suptitle(
        _wrapped(
            f"Potential-based shaping, Phi = {plain(result.config.phi.strip())}, "
            f"gamma = {problem.gamma:g}"
        ),
        fontsize=10,
    )
    return fig


def _wrapped(text: str, width: int = 90) -> str:
    """``text`` in lines of at most ``width`` characters (a long --phi would run off the page)."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) or text


def learning_figure(result: ShapeResult) -> Any:
    """PolicyDiff(t) and ||V* - V_t||_inf (M's terms): mean over runs and 95% band, log t.

    The bands come from the engine already clipped to the metric's range (PolicyDiff to
    [0, S], the error to >= 0).
    """
    learning = result.learning
    assert learning is not None  # shape_figures draws it only for a run with learning
    t = learning.checkpoints
    fig, (top, bottom) = subplots(2, 1, figsize=page_size(6.0), sharex=True)
    # a line through one or two checkpoints would be invisible: mark the points
    few = len(t) < 3
    count = len(learning.settings)
    for k, setting in enumerate(learning.settings):
        style = series_style(k, count)
        if few:
            style.update(marker="o", markevery=None)
        label = plain(setting.name)
        for ax, mean, band in (
            (top, setting.policy_diff_mean, setting.policy_diff_band),
            (bottom, setting.v_error_mean, setting.v_error_band),
        ):
            ax.plot(t, mean, label=label, linewidth=1.8, **style)
            ax.fill_between(t, *band, color=style["color"], alpha=0.15, linewidth=0)
    runs = len(learning.settings[0].settled_steps)
    for ax, label in ((top, "PolicyDiff(t)"), (bottom, "||V* - V_t||_inf (in M's terms)")):
        ax.set_xscale("log")
        ax.set_ylabel(label, fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0.0)
        if few:
            note_on_axes(ax, f"only {len(t)} checkpoint{'s' if len(t) > 1 else ''}", y=0.9)
    for ax in (top, bottom):
        plain_log_ticks(ax, "x")
    bottom.set_xlabel("step t", fontsize=9)
    top.xaxis.set_tick_params(labelbottom=True)  # each panel reads on its own
    integer_ticks(top, "y")
    top.legend(fontsize=8)
    what = f"mean and 95% band over {runs} runs" if runs > 1 else "1 run (no band)"
    fig.suptitle(
        f"Q-learning with and without shaping: {what}\n"
        f"(epsilon = {result.config.epsilon:g}, "
        f"alpha = 1/N(s,a)^{result.config.step_exponent:g})",
        fontsize=10,
    )
    return fig


def figures(result: ShapeResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name (the learning curves only with ``learn``)."""
    out = [("rewards.png", rewards_figure(result))]
    if result.learning is not None:
        out.append(("learning.png", learning_figure(result)))
    return out
