"""Figure 1 of ``orl doublepole`` (``orlcli.output.figures_doublepole``) on tiny runs.

The tiny budgets solve nothing, so they are also the degenerate runs: settings with
0 successes, a single trial, a budget of 1 episode.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import pytest
from matplotlib.figure import Figure
from orltest import png_bytes, texts_on, tick_labels, whole_numbers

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
    assert isinstance(fig, Figure)
    assert fig.canvas.manager is None
    axes = fig.axes
    assert [ax.get_title().split(" (")[0] for ax in axes] == [
        "CMA-ES",
        "random weight guessing",
        "episodic NAC",
    ]
    assert [len(ax.get_lines()) for ax in axes] == [1, 2, 1]
    assert axes[0].get_xlim()[0] == 1


def _run(trials: int, budget: int):
    config = DoublePoleConfig(
        optimizers=("cma", "random"),
        sigma0=(1.0,),
        theta_max=(10.0,),
        trials=trials,
        budget=budget,
        seed=4,
    )
    return run_doublepole(config, workers=1)


# tiny budgets: no setting solves, so every panel is a setting with 0 successes
@pytest.mark.parametrize(
    ("trials", "budget"),
    [
        pytest.param(2, 12, marks=pytest.mark.slow),
        pytest.param(1, 12, marks=pytest.mark.slow),
        pytest.param(3, 1, marks=pytest.mark.slow),
        (1, 1),
    ],
)
def test_degenerate_runs_render_and_say_that_nothing_solved(trials: int, budget: int) -> None:
    result = _run(trials, budget)
    assert sum(s.successes for s in result.settings) == 0
    ((_, fig),) = figures.figures(result)
    png_bytes(fig)
    for ax in fig.axes:
        assert "no trial solved" in texts_on(ax)
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert legend
        assert all(f"(0/{trials} solved)" in text for text in legend)
        assert ax.get_xlabel() == "episodes"
        assert whole_numbers(tick_labels(ax, "x"))
        assert whole_numbers(tick_labels(ax, "y"))
        (line,) = ax.get_lines()
        if budget == 1:  # one point per curve: drawn as a marker, unclipped on the axis' edge
            assert line.get_marker() == "o"
            assert not line.get_clip_on()
        for band in ax.collections:  # the quartile band of a count never dips below 0
            assert band.get_paths()[0].vertices[:, 1].min() >= 0
    assert fig.axes[0].get_ylabel()
    per = "1 trial per setting" if trials == 1 else f"{trials} trials per setting"
    assert per in fig.get_suptitle()


def test_a_panel_with_a_success_has_no_note() -> None:
    result = _run(2, 12)
    solved = replace(result.settings[0], successes=1)  # as if one CMA-ES trial had solved
    drawn = figures.figure1(replace(result, settings=(solved, *result.settings[1:])))
    cma, random = drawn.axes
    assert texts_on(cma) == []
    assert "(1/2 solved)" in cma.get_legend().get_texts()[0].get_text()
    assert texts_on(random) == ["no trial solved"]
