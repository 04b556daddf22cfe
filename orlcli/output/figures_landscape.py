"""Figure of ``orl landscape``: one heatmap panel of steps balanced per slice (paper Fig. 2)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from orlcli.experiments.landscape import LandscapeResult, SliceResult
from orlcli.output.plotting import NOTE_COLOR, page_size, plain_log_ticks, subplots


def _edges(values: np.ndarray) -> tuple[float, float]:
    """Outer cell edges of an evenly spaced axis, so each cell is centred on its value."""
    half = (values[-1] - values[0]) / (2 * (values.size - 1))
    return float(values[0] - half), float(values[-1] + half)


def _steps(count: int) -> str:
    return f"{count} step" if count == 1 else f"{count} steps"


def _panel(ax: Any, piece: SliceResult, norm: Any, center: tuple[float, ...], star: bool) -> Any:
    from matplotlib.ticker import MaxNLocator

    x0, x1 = _edges(piece.a)
    y0, y1 = _edges(piece.b)
    # steps[p, q] is at (a[p], b[q]); imshow wants rows = y, so transpose.
    image = ax.imshow(
        piece.steps.T,
        origin="lower",
        extent=(x0, x1, y0, y1),
        aspect="auto",
        interpolation="nearest",
        cmap="viridis",
        norm=norm,
    )
    label = "θ*" if star else "center"
    ax.plot(
        center[piece.i - 1],
        center[piece.j - 1],
        marker="+",
        color="red",
        markersize=12,
        markeredgewidth=2,
        linestyle="none",
        label=f"{label} ({_steps(piece.center_steps)})",
    )
    # Zoomed slices have long tick labels (-13.2605...); few ticks keep them apart.
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(6))
    ax.set_xlabel(f"$\\theta_{piece.i}$", fontsize=10)
    ax.set_ylabel(f"$\\theta_{piece.j}$", fontsize=10)
    ax.tick_params(labelsize=8)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    if piece.steps.min() == piece.steps.max():
        # one colour over the whole panel reads as "no data" unless it says what it is
        ax.text(
            0.5,
            0.12,
            f"every cell: {_steps(int(piece.steps.flat[0]))}",
            transform=ax.transAxes,
            ha="center",
            color=NOTE_COLOR,
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "none"},
        )
    return image


def landscape_figure(result: LandscapeResult) -> Any:
    """All slices, two to a row, on one log colour scale of steps balanced.

    A log scale shows the plateaus of bad quality (a few to a few tens of steps) that a
    linear scale would paint one colour. The bar runs from the smallest count on any
    slice to ``max_steps``, so a zoom where every cell balances hundreds of steps still
    shows its structure.
    """
    from matplotlib.colors import LogNorm

    cfg = result.config
    n = len(result.slices)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    height = 4.6 if cols == 1 else 0.8 + 2.75 * rows
    fig, axes = subplots(rows, cols, figsize=page_size(height), squeeze=False)
    lowest = min(int(piece.steps.min()) for piece in result.slices)
    vmin = max(1, lowest) if lowest < cfg.max_steps else cfg.max_steps / 2  # all cells equal
    norm = LogNorm(vmin=vmin, vmax=cfg.max_steps)
    star = cfg.center_is_theta_star
    image = None
    for k, piece in enumerate(result.slices):
        ax = axes[k // cols][k % cols]
        image = _panel(ax, piece, norm, cfg.center, star)
        share = float(np.mean(piece.steps == cfg.max_steps))
        ax.set_title(
            f"$\\theta_{piece.i}$ x $\\theta_{piece.j}$\n{100 * share:.3g}% of cells "
            f"balance {cfg.max_steps}",
            fontsize=9,
        )
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    fixed = "others fixed at θ*" if star else "others fixed at the center"
    fig.suptitle(
        f"Double-pole fitness (steps balanced)\n{cfg.grid}x{cfg.grid} grid per slice, {fixed}",
        fontsize=10,
    )
    bar = fig.colorbar(image, ax=axes, shrink=0.9)
    bar.set_label("steps balanced (log scale)", fontsize=9)
    bar.ax.tick_params(labelsize=8)
    plain_log_ticks(bar.ax, "y")
    return fig


def figures(result: LandscapeResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    return [("landscape.png", landscape_figure(result))]
