"""Figures of ``orl neuroevo``: learning curves per trial, and the two distributions compared.

The learning curves are summarised: per architecture, the median over trials of the best
episode length so far (a trial that has stopped keeps its best), with the band of the
middle half of the trials; each trial is drawn faint and thin behind them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from orlcli.experiments.neuroevo import NeuroevoResult, TrialResult, architecture_name
from orlcli.output.plotting import (
    integer_ticks,
    note_at_category,
    page_size,
    plain_log_ticks,
    subplots,
)


def _label(bias: bool, n_params: int) -> str:
    return f"{'with' if bias else 'without'} bias ({n_params} weights)"


def best_so_far(trials: list[TrialResult]) -> tuple[np.ndarray, np.ndarray]:
    """``(evaluations, values)``: each trial's best episode length so far on one grid.

    The grid holds every trial's generation ends from the latest first one on (before it,
    some trial had no episode yet); ``values[k, i]`` is trial ``k``'s best after
    ``evaluations[i]`` episodes, held at its last value once the trial has stopped.
    """
    records = [
        (np.array([h[1] for h in t.history]), np.array([h[3] for h in t.history])) for t in trials
    ]
    start = max(int(evals[0]) for evals, _ in records)
    grid = np.unique(np.concatenate([evals for evals, _ in records]))
    grid = grid[grid >= start]
    values = np.array(
        [best[np.searchsorted(evals, grid, side="right") - 1] for evals, best in records]
    )
    return grid, values


def curves_figure(result: NeuroevoResult) -> Any:
    """Best episode length so far vs evaluations: the median over trials and its quartile band
    (the trials faint behind), a panel per architecture, one above the other."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    archs = result.by_architecture
    fig, axes = subplots(
        len(archs),
        1,
        figsize=page_size(0.9 + 2.9 * len(archs)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    panels = [row[0] for row in axes]
    for k, (ax, summary) in enumerate(zip(panels, archs, strict=True)):
        color = f"C{k}"
        trials = [t for t in result.trials if t.bias == summary.bias]
        for t in trials:
            evals = [h[1] for h in t.history]
            best = [h[3] for h in t.history]
            ax.step(evals, best, where="post", lw=0.7, color=color, alpha=0.15)
            # the end of each trial: a dot for a solution, a cross for a trial that gave up
            ax.plot(
                evals[-1],
                best[-1],
                "o" if t.solved else "x",
                ms=4,
                color=color if t.solved else "k",
                alpha=0.6,
            )
        grid, values = best_so_far(trials)
        single = grid.size == 1  # a step through one point would not show: mark it
        marker = "o" if single else None
        ax.step(grid, np.median(values, axis=0), where="post", lw=2.2, color=color, marker=marker)
        if len(trials) > 1:
            low, high = np.percentile(values, [25, 75], axis=0)
            ax.fill_between(grid, low, high, step="post", color=color, alpha=0.25, lw=0)
        ax.axhline(500, color="grey", ls=":", lw=1)
        ax.set_ylim(0, 525)  # episode lengths run from 0 to CartPole-v1's 500
        ax.set_xscale("log")  # every trial ran at least one generation
        ax.set_xlabel("evaluations (episodes)", fontsize=9)
        ax.set_ylabel("best episode length\nso far (steps)", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.xaxis.set_tick_params(labelbottom=True)  # each panel reads on its own
        solved = f"{summary.solved}/{summary.trials} solved"
        ax.set_title(f"{_label(summary.bias, summary.parameters)}: {solved}", fontsize=10)
    for ax in panels:  # after every panel is drawn: the shared axis has its final span
        plain_log_ticks(ax, "x")
        integer_ticks(ax, "y")
    grey = "0.3"
    handles = [
        Line2D([], [], color=grey, lw=2.2, label="median over the trials"),
        Patch(color=grey, alpha=0.25, label="middle half of the trials"),
        Line2D([], [], color=grey, lw=0.7, alpha=0.4, label="each trial"),
        Line2D([], [], color=grey, marker="o", ls="none", ms=4, label="solved"),
        Line2D([], [], color="k", marker="x", ls="none", ms=4, label="stopped unsolved"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("CMA-ES on CartPole-v1: best episode length so far", fontsize=11)
    return fig


def _strip(ax: Any, groups: list[np.ndarray], labels: list[str], log: bool) -> None:
    """A box and the points of each group; an empty group says "no trial solved" instead.

    The log scale is used only when some group has values (an empty log axis has no
    limits matplotlib can draw).
    """
    filled = [i for i, g in enumerate(groups, start=1) if g.size]
    if filled:
        ax.boxplot([groups[i - 1] for i in filled], positions=filled, widths=0.5, showfliers=False)
    jitter = np.random.default_rng(0)  # fixed jitter: figures are reproducible too
    for i, g in enumerate(groups, start=1):
        ax.plot(i + jitter.uniform(-0.12, 0.12, g.size), g, "o", alpha=0.7, ms=5)
        if not g.size:
            note_at_category(ax, i, "no trial solved")
    ax.set_xticks(range(1, len(labels) + 1), labels)
    ax.set_xlim(0.5, len(labels) + 0.5)
    if log and filled:
        ax.set_yscale("log")
        plain_log_ticks(ax, "y")


def distributions_figure(result: NeuroevoResult) -> Any:
    """Evaluations to solve and mean held-out length, the architectures side by side."""
    archs = result.by_architecture
    labels = [_label(s.bias, s.parameters) for s in archs]
    evals = [
        np.array([t.evaluations for t in result.trials if t.bias == s.bias and t.solved])
        for s in archs
    ]
    lengths = [
        np.array([t.held_out.mean for t in result.trials if t.bias == s.bias and t.solved])
        for s in archs
    ]
    fig, (left, right) = subplots(2, 1, figsize=page_size(6.4))
    _strip(left, evals, labels, log=True)
    if not any(g.size for g in evals):
        left.set_yticks([])  # no value, so no scale: the notes say why
    left.set_ylabel("evaluations to solve", fontsize=9)
    left.set_title("Evaluations to the first 500-step episode (solved trials)", fontsize=10)
    _strip(right, lengths, labels, log=False)
    right.axhline(500, color="grey", ls=":", lw=1)
    right.set_ylim(0, 525)  # a mean episode length lies in [0, 500]
    right.set_ylabel("mean steps balanced\nfrom random starts", fontsize=9)
    right.set_title("Solutions tested from random starts", fontsize=10)
    for ax, groups in ((left, evals), (right, lengths)):
        ax.set_xlabel(
            ", ".join(
                f"{architecture_name(s.bias)}: n={g.size}"
                for s, g in zip(archs, groups, strict=True)
            ),
            fontsize=9,
        )
        ax.tick_params(labelsize=9)
    return fig


def figures(result: NeuroevoResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    return [
        ("curves.png", curves_figure(result)),
        ("distributions.png", distributions_figure(result)),
    ]
