"""Figures of ``orl gauss`` at the smallest sizes: n = 1, a single m, and an observation a = 0."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from orltest import png_bytes, texts_on, tick_labels, whole_numbers

from orlcli.experiments.gauss import GaussConfig, run_gauss
from orlcli.output.figures_gauss import figures, likelihood_figure

NAMES = ["likelihood.png", "projections.png", "covariance_zw.png", "rank.png"]


def _panels(fig) -> list:
    """The figure's axes without its colour bars (which have no title)."""
    return [ax for ax in fig.axes if ax.get_title()]


@pytest.mark.parametrize(
    "config",
    [
        pytest.param(
            GaussConfig(dim=1, m=(1,), samples=500, seed=3), id="n=1, m=1", marks=pytest.mark.slow
        ),
        pytest.param(  # m = 1, 2 (n // 2 = 0 is dropped)
            GaussConfig(dim=1, samples=500, seed=3), id="n=1, default m", marks=pytest.mark.slow
        ),
        pytest.param(
            GaussConfig(dim=3, m=(4,), samples=500, seed=3), id="n=3, m=4", marks=pytest.mark.slow
        ),
    ],
)
def test_every_figure_renders_with_labelled_axes(config: GaussConfig) -> None:
    result = run_gauss(config)
    drawn = figures(result)
    assert [name for name, _ in drawn] == NAMES
    for name, fig in drawn:
        png_bytes(fig)
        for ax in _panels(fig):
            assert ax.get_xlabel(), (name, ax.get_title())
            assert ax.get_ylabel(), (name, ax.get_title())
    covariance, rank = dict(drawn)["covariance_zw.png"], dict(drawn)["rank.png"]
    n = config.dim
    coordinates = [str(k) for k in range(1, n + 1)]
    for ax in _panels(covariance):  # coordinates numbered 1..n, like covariance_zw.csv
        assert tick_labels(ax, "x") == coordinates
        assert tick_labels(ax, "y") == coordinates
    assert len(_panels(covariance)) == len(result.sums)  # empirical minus theory, per m
    (ax,) = rank.axes
    assert whole_numbers(tick_labels(ax, "x"))
    assert whole_numbers(tick_labels(ax, "y"))
    assert ax.get_ylim()[0] == 0  # a rank is never below 0


def test_an_observation_of_zero_says_the_likelihood_has_no_maximum() -> None:
    result = run_gauss(GaussConfig(dim=1, m=(1,), samples=500, seed=3))
    fig = likelihood_figure(replace(result, a=np.zeros(1)))
    png_bytes(fig)
    (ax,) = fig.axes
    assert ax.get_xscale() == "linear"
    assert ax.get_lines() == []
    assert any("no maximum" in text for text in texts_on(ax))
