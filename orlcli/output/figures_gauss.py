"""Figures of ``orl gauss``: likelihood curve, projection histograms, covariance, rank by m."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from orlcli.experiments.gauss import GaussResult
from orlcli.output.plotting import integer_ticks, note_on_axes, subplots


def likelihood_figure(result: GaussResult) -> Any:
    """L(s^2) of the observation a = a_1, with its maximum at s^2 = a^2 marked."""
    a = float(result.a[0])
    fig, ax = subplots(figsize=(6, 4))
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
    ax.set_title(f"Likelihood of a = {a:.3g} under N(0, σ²)")
    return fig


def projections_figure(result: GaussResult) -> Any:
    """Histograms of u^T z and u^T z_w against their theoretical normal densities."""
    rows = len(result.sums)
    fig, axes = subplots(rows, 2, figsize=(9, 2.8 * rows), squeeze=False)
    for row, sums in enumerate(result.sums):
        for col, (name, data, var) in enumerate(
            (
                ("z", sums.z @ sums.direction, float(sums.m)),
                ("z_w", sums.z_w @ sums.direction, float(sums.weights @ sums.weights)),
            )
        ):
            ax = axes[row][col]
            ax.hist(data, bins=80, density=True, alpha=0.6, label="samples")
            grid = np.linspace(data.min(), data.max(), 300)
            density = np.exp(-grid * grid / (2 * var)) / math.sqrt(2 * math.pi * var)
            ax.plot(grid, density, color="C3", label=f"N(0, {var:.3g})")
            ax.set_title(f"u·{name}, m = {sums.m}")
            ax.set_xlabel(f"u·{name}")
            ax.set_ylabel("density")
            ax.legend(fontsize=8)
    fig.suptitle("Projections on a random unit vector u: u·z ~ N(0, m), u·z_w ~ N(0, Σw²)")
    fig.tight_layout()
    return fig


def covariance_figure(result: GaussResult) -> Any:
    """Empirical covariance of z_w beside (sum w_i^2) I, per m; coordinates numbered from 1."""
    n = result.config.dim
    rows = len(result.sums)
    fig, axes = subplots(rows, 2, figsize=(9, 3.6 * rows), squeeze=False)
    for row, sums in enumerate(result.sums):
        theory = float(sums.weights @ sums.weights) * np.eye(n)
        empirical = result.empirical_cov_zw[sums.m]
        vmax = float(max(theory.max(), empirical.max()))
        for col, (title, matrix) in enumerate((("empirical", empirical), ("theory", theory))):
            ax = axes[row][col]
            # cells centred on 1..n, the numbering of covariance_zw.csv
            extent = (0.5, n + 0.5, n + 0.5, 0.5)
            image = ax.imshow(matrix, vmin=-vmax, vmax=vmax, cmap="RdBu_r", extent=extent)
            ax.set_title(f"{title} Cov(z_w), m = {sums.m}")
            ax.set_xlabel("coordinate j")
            ax.set_ylabel("coordinate i")
            integer_ticks(ax)
            fig.colorbar(image, ax=ax, shrink=0.8, label="covariance")
    fig.tight_layout()
    return fig


def rank_figure(result: GaussResult) -> Any:
    """Rank of sum_{i<=m} x_i x_i^T against m, with the line min(m, n); integer ticks."""
    ms = [m for m, _ in result.rank_curve]
    ranks = [r for _, r in result.rank_curve]
    n = result.config.dim
    fig, ax = subplots(figsize=(6, 4))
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
