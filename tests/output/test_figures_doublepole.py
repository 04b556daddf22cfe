"""Figure 1 of ``orl doublepole`` (``orlcli.output.figures_doublepole``) on tiny runs."""

from __future__ import annotations

import warnings

import pytest
from matplotlib.figure import Figure

from orlcli.experiments.doublepole import DoublePoleConfig, run_doublepole
from orlcli.output import figures_doublepole as figures


@pytest.mark.parametrize("budget", [1, 12])
def test_figure1_draws_every_optimizer_without_warnings(budget: int) -> None:
    config = DoublePoleConfig(
        optimizers=("cma", "random", "nac"),
        sigma0=(1.0,),
        theta_max=(5.0, 10.0),
        alpha=(0.1,),
        nac_sigma=(1.0,),
        trials=2,
        budget=budget,
        seed=4,
    )
    result = run_doublepole(config, workers=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. a singular log axis at budget 1
        drawn = figures.figures(result)
    assert [name for name, _ in drawn] == ["figure1.png"]
    fig = drawn[0][1]
    assert isinstance(fig, Figure) and fig.canvas.manager is None  # not pyplot's
    axes = fig.axes
    assert [ax.get_title().split(" (")[0] for ax in axes] == [
        "CMA-ES",
        "random weight guessing",
        "episodic NAC",
    ]
    assert [len(ax.get_lines()) for ax in axes] == [1, 2, 1]
    assert axes[0].get_xlim()[0] == 1
