"""Figures of ``orl gauss``: likelihood curve, projection histograms, covariance, rank by m.

The covariance figure shows what is checked: the empirical covariance of z_w minus its
theory (sum w_i^2) I, on a diverging colour map centred at 0, beside the standard error
of one entry, so sampling noise reads as noise (a plot of the two matrices would show two
near-identical identities).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from orlcli.experiments.gauss import K_SE, GaussResult
from orlcli.output.plotting import integer_ticks, note_on_axes, page_size, subplots


def likelihood_figure(result: GaussResult) -> Any:
    """L(s^2) of the observation a = a_1, with its maximum at s^2 = a^2 marked."""
    a = float(result.a[0])
    fig, ax = subplots(figsize=page_size(3.6))
    if a == 0.0:  # L grows without bound as s^2 -> 0: there is no maximum to draw
        note_on_axes(ax, "a = 0: L(σ²) has no maximum (it grows as σ² → 0)")
    else:
        variances = np.geomspace(a * a / 50.0, a * a * 50.0, 400)
        likelihood = np.exp(-(a * a) / (2 * variances)) / np.sqrt(2 * math.pi * variances)
        ax.plot(variances, likelihood, label=r"$L(\sigma^2)$")
        ax.axvline(a * a, color="C3", linestyle="--", label=rf"$\sigma^2 = a^2 = {a * a:.3g}$")
        ax.set_xscale("log")
        ax.legend()
    ax.set_xlabel(r"$\sigma^2$")
    ax.set_ylabel("likelihood of one observation")
    ax.set_title(f"Likelihood of a = {a:.3g} under N(0, σ²)", fontsize=11)
    return fig


def projections_figure(result: GaussResult) -> Any:
    """Histograms of u^T z and u^T z_w against their theoretical normal densities.

    One row per m (the z and z_w panels side by side); beyond three m, two m to a row.
    """
    from matplotlib.ticker import MaxNLocator

    count = len(result.sums)
    per_row = 1 if count <= 3 else 2  # m values per row
    cols, rows = 2 * per_row, math.ceil(count / per_row)
    fig, axes = subplots(
        rows, cols, figsize=page_size(0.7 + (2.3 if per_row == 1 else 1.8) * rows), squeeze=False
    )
    small = per_row > 1
    for k, sums in enumerate(result.sums):
        for half, (name, data, var) in enumerate(
            (
                ("z", sums.z @ sums.direction, float(sums.m)),
                ("z_w", sums.z_w @ sums.direction, float(sums.weights @ sums.weights)),
            )
        ):
            ax = axes[k // per_row][2 * (k % per_row) + half]
            ax.hist(data, bins=60 if small else 80, density=True, alpha=0.6, label="samples")
            grid = np.linspace(data.min(), data.max(), 300)
            density = np.exp(-grid * grid / (2 * var)) / math.sqrt(2 * math.pi * var)
            ax.plot(grid, density, color="C3", label=f"N(0, {var:.3g})")
            theory = f"N(0, {var:.3g})"
            title = (
                f"u·{name}, m = {sums.m}\n{theory}"
                if small
                else f"u·{name}, m = {sums.m}, against {theory}"
            )
            ax.set_title(title, fontsize=8 if small else 10)
            ax.set_xlabel(f"u·{name}", fontsize=8 if small else 9)
            ax.set_ylabel("density", fontsize=8 if small else 9)
            ax.tick_params(labelsize=7 if small else 8)
            if small:
                ax.xaxis.set_major_locator(MaxNLocator(4))
                ax.yaxis.set_major_locator(MaxNLocator(4))
    for k in range(count, rows * per_row):  # an odd count leaves the last row half empty
        for half in (0, 1):
            axes[k // per_row][2 * (k % per_row) + half].set_visible(False)
    fig.suptitle(
        "Projections on a random unit vector u: u·z ~ N(0, m), u·z_w ~ N(0, Σw²)\n"
        "bars: the samples; red line: the theoretical density",
        fontsize=10,
    )
    return fig


def covariance_figure(result: GaussResult) -> Any:
    """Empirical minus theoretical Cov(z_w), one panel per m; coordinates numbered from 1.

    The theory is (sum w_i^2) I. Each panel has its own symmetric colour scale, +-max |diff|,
    and its title gives that maximum beside the standard error of one entry (Isserlis:
    sqrt((C_jk^2 + C_jj C_kk) / N) for N samples, the claims' own), so a difference reads
    against its noise.
    """
    n = result.config.dim
    samples = result.config.samples
    count = len(result.sums)
    cols = 1 if count == 1 else 2 if count <= 8 else 3
    rows = math.ceil(count / cols)
    panel = min(6.3 / cols * 0.75, 3.6)
    fig, axes = subplots(rows, cols, figsize=page_size(0.5 + rows * (panel + 0.55)), squeeze=False)
    for k, sums in enumerate(result.sums):
        ax = axes[k // cols][k % cols]
        variance = float(sums.weights @ sums.weights)
        theory = variance * np.eye(n)
        difference = result.empirical_cov_zw[sums.m] - theory
        worst = float(np.abs(difference).max())
        diagonal = np.diag(theory)
        se = np.sqrt((theory**2 + np.outer(diagonal, diagonal)) / samples)
        limit = worst if worst > 0 else 1.0  # a zero difference still needs a scale
        # cells centred on 1..n, the numbering of covariance_zw.csv
        extent = (0.5, n + 0.5, n + 0.5, 0.5)
        image = ax.imshow(
            difference, vmin=-limit, vmax=limit, cmap="RdBu_r", extent=extent, aspect="auto"
        )
        se_text = f"SE {se[0, 0]:.2g} (diagonal)"
        if n > 1:
            se_text += f", {se[0, 1]:.2g} (off)"
        head = f"m = {sums.m}, Σw² = {variance:.3g}"
        worst_text = f"max |diff| = {worst:.2g}"
        lines: tuple[str, ...]
        if cols == 3:  # a third of the page is too narrow for two lines
            lines = (head, worst_text, se_text.replace("diagonal", "diag."))
        else:
            lines = (f"{head}: {worst_text}", se_text)
        ax.set_title("\n".join(lines), fontsize=7.5 if cols > 1 else 10)
        ax.set_xlabel("coordinate j", fontsize=9)
        ax.set_ylabel("coordinate i", fontsize=9)
        ax.tick_params(labelsize=8)
        integer_ticks(ax)
        bar = fig.colorbar(image, ax=ax)
        bar.set_label("empirical − theory", fontsize=8)
        bar.ax.tick_params(labelsize=7)
        bar.ax.yaxis.get_offset_text().set_fontsize(7)
    for k in range(count, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    fig.suptitle(
        f"Empirical minus theoretical Cov(z_w) = (Σw²) I, N = {samples:,} samples per m\n"
        f"(SE: the standard error of one entry; a claim allows {K_SE:g} SE)",
        fontsize=10,
    )
    return fig


def rank_figure(result: GaussResult) -> Any:
    """Rank of sum_{i<=m} x_i x_i^T against m, with the line min(m, n); integer ticks."""
    ms = [m for m, _ in result.rank_curve]
    ranks = [r for _, r in result.rank_curve]
    n = result.config.dim
    fig, ax = subplots(figsize=page_size(3.6))
    ax.plot(ms, [min(m, n) for m in ms], color="C3", label="min(m, n)")
    ax.plot(ms, ranks, "o", label="SVD rank")
    ax.set_xlabel("m (number of vectors)")
    integer_ticks(ax)
    ax.set_ylim(bottom=0)
    ax.set_ylabel(r"rank of $\sum_i x_i x_i^T$")
    ax.set_title(f"n = {n}")
    ax.legend()
    return fig


def figures(result: GaussResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    return [
        ("likelihood.png", likelihood_figure(result)),
        ("projections.png", projections_figure(result)),
        ("covariance_zw.png", covariance_figure(result)),
        ("rank.png", rank_figure(result)),
    ]
