"""Figures of ``orl shape``: R against R' per state and action, and the learning curves.

Each function takes the engine's ``ShapeResult`` and returns a ``matplotlib.figure.Figure``
from ``orlcli.output.plotting`` (no pyplot, so figures never pile up); ``figures`` lists
a run's figures with their file names. User text (the --phi expression, action names
from an --mdp file) is escaped: a '$' would otherwise start mathtext.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from orlcli.experiments.shape import ShapeResult
from orlcli.output.plotting import integer_ticks, note_on_axes, plain_log_ticks, subplots


def plain(text: str) -> str:
    """``text`` shown literally by matplotlib: every '$' escaped, so no mathtext is parsed."""
    return str(text).replace("$", r"\$")


#: Most states drawn as bars; beyond, R and R' are lines (16 000 bars at S = 2000 and A = 4
#: took 20 s to draw).
MAX_BAR_STATES = 60


def rewards_figure(result: ShapeResult) -> Any:
    """Grouped bars of R(s, a) and R'(s, a) by state (lines for many states), one panel per
    action."""
    problem = result.problem
    S, A = problem.R.shape
    numbers = np.array(problem.state_numbers)
    fig, axes = subplots(1, A, figsize=(min(4.5 * A, 18), 3.6), squeeze=False, sharey=True)
    width = 0.4
    for a, ax in enumerate(axes[0]):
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
        ax.set_title(f"action {plain(problem.action_names[a])}")
        ax.set_xlabel(f"state s (numbered from {problem.index_base})")
        if S <= 30:
            ax.set_xticks(numbers)
    axes[0][0].set_ylabel("reward")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(
        f"Potential-based shaping, Phi = {plain(result.config.phi.strip())}, "
        f"gamma = {problem.gamma:g}"
    )
    fig.tight_layout()
    return fig


def learning_figure(result: ShapeResult) -> Any:
    """PolicyDiff(t) and ||V* - V_t||_inf (M's terms): mean over runs and 95% band, log t.

    The bands come from the engine already clipped to the metric's range (PolicyDiff to
    [0, S], the error to >= 0).
    """
    learning = result.learning
    t = learning.checkpoints
    fig, (left, right) = subplots(1, 2, figsize=(11, 4))
    # a line through one or two checkpoints would be invisible: mark the points
    marker = "o" if len(t) < 3 else None
    for setting in learning.settings:
        label = plain(setting.name)
        line = left.plot(t, setting.policy_diff_mean, label=label, marker=marker)[0]
        left.fill_between(t, *setting.policy_diff_band, color=line.get_color(), alpha=0.2)
        line = right.plot(t, setting.v_error_mean, label=label, marker=marker)[0]
        right.fill_between(t, *setting.v_error_band, color=line.get_color(), alpha=0.2)
    runs = len(learning.settings[0].settled_steps)
    for ax, label in ((left, "PolicyDiff(t)"), (right, "||V* - V_t||_inf (in M's terms)")):
        ax.set_xscale("log")
        ax.set_xlabel("step t")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        plain_log_ticks(ax, "x")
        if len(t) < 3:
            note_on_axes(ax, f"only {len(t)} checkpoint{'s' if len(t) > 1 else ''}", y=0.9)
    integer_ticks(left, "y")
    left.set_ylim(bottom=0.0)
    right.set_ylim(bottom=0.0)
    left.legend(fontsize=8)
    fig.suptitle(
        f"Q-learning with and without shaping: mean and 95% band over {runs} runs "
        if runs > 1
        else "Q-learning with and without shaping: 1 run (no band) "
        f"(epsilon = {result.config.epsilon:g}, alpha = 1/N(s,a)^{result.config.step_exponent:g})",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def figures(result: ShapeResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name (the learning curves only with ``learn``)."""
    out = [("rewards.png", rewards_figure(result))]
    if result.learning is not None:
        out.append(("learning.png", learning_figure(result)))
    return out
