"""Figures of ``orl neuroevo``: learning curves per trial, and the two distributions compared."""

from __future__ import annotations

from typing import Any

import numpy as np

from orlcli.experiments.neuroevo import NeuroevoResult, architecture_name
from orlcli.output.plotting import integer_ticks, note_at_category, plain_log_ticks, subplots


def _label(bias: bool, n_params: int) -> str:
    return f"{'with' if bias else 'without'} bias ({n_params} weights)"


def curves_figure(result: NeuroevoResult) -> Any:
    """Best episode length so far vs evaluations: a line per trial, a panel per architecture."""
    archs = result.by_architecture
    fig, axes = subplots(1, len(archs), figsize=(6 * len(archs), 4), squeeze=False, sharey=True)
    for ax, summary in zip(axes[0], archs, strict=True):
        for t in (t for t in result.trials if t.bias == summary.bias):
            evals = [h[1] for h in t.history]
            best = [h[3] for h in t.history]
            (line,) = ax.step(
                evals, best, where="post", lw=1.2, label=f"trial {t.trial}", alpha=0.85
            )
            # the end of each trial: a dot for a solution, a cross for a trial that gave up
            ax.plot(
                evals[-1],
                best[-1],
                "o" if t.solved else "x",
                ms=4,
                color=line.get_color() if t.solved else "k",
            )
        ax.axhline(500, color="grey", ls=":", lw=1)
        ax.set_ylim(0, 525)  # episode lengths run from 0 to CartPole-v1's 500
        ax.set_xscale("log")  # every trial ran at least one generation
        plain_log_ticks(ax, "x")
        integer_ticks(ax, "y")
        ax.set_xlabel("evaluations (episodes)")
        solved = f"{summary.solved}/{summary.trials} solved"
        ax.set_title(f"{_label(summary.bias, summary.parameters)}: {solved}")
        if len(result.trials) <= 20:
            # below the panel, so no trial's end mark is hidden
            ax.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    axes[0][0].set_ylabel("best episode length so far (steps)")
    fig.suptitle("CMA-ES on CartPole-v1 (dot: solved; x: stopped without a solution)")
    fig.tight_layout()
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
    fig, (left, right) = subplots(1, 2, figsize=(11, 4.2))
    _strip(left, evals, labels, log=True)
    if not any(g.size for g in evals):
        left.set_yticks([])  # no value, so no scale: the notes say why
    left.set_ylabel("evaluations to solve")
    left.set_title("Evaluations to the first 500-step episode (solved trials)")
    _strip(right, lengths, labels, log=False)
    right.axhline(500, color="grey", ls=":", lw=1)
    right.set_ylim(0, 525)  # a mean episode length lies in [0, 500]
    right.set_ylabel("mean steps balanced from random starts")
    right.set_title("Solutions tested from random starts")
    for ax, groups in ((left, evals), (right, lengths)):
        ax.set_xlabel(
            ", ".join(
                f"{architecture_name(s.bias)}: n={g.size}"
                for s, g in zip(archs, groups, strict=True)
            )
        )
    fig.tight_layout()
    return fig


def figures(result: NeuroevoResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    return [
        ("curves.png", curves_figure(result)),
        ("distributions.png", distributions_figure(result)),
    ]
