"""Figures of ``orl neuroevo``: log-axis tick labels are plain numbers and never overlap."""

from __future__ import annotations

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from orlcli.experiments import neuroevo as ne
from orlcli.output import figures_neuroevo as figures
from orlcli.output.plotting import plain_log_ticks, subplots


def _label_boxes(ax, axis: str = "x"):
    canvas = FigureCanvasAgg(ax.figure)  # figures have no pyplot canvas: lay them out with Agg
    canvas.draw()
    renderer = canvas.get_renderer()
    which = ax.xaxis if axis == "x" else ax.yaxis
    low, high = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    out = []
    for label in [*which.get_majorticklabels(), *which.get_minorticklabels()]:
        position = label.get_position()[0 if axis == "x" else 1]
        if label.get_text() and label.get_visible() and low <= position <= high:
            out.append((label.get_text(), label.get_window_extent(renderer)))
    return out


def _overlapping(boxes) -> list[tuple[str, str]]:
    return [
        (a, b)
        for i, (a, box_a) in enumerate(boxes)
        for b, box_b in boxes[i + 1 :]
        if box_a.overlaps(box_b)
    ]


# ranges of evaluations a trial's curve spans: a bias-free trial solving in 11-27
# evaluations made matplotlib label minor ticks as 2x10^1 and so on, on top of each other
@pytest.mark.parametrize(
    ("low", "high"),
    [(11, 27), (12, 18), (8, 15), (5, 40), (30, 90), (50, 400), (100, 900), (14, 3000), (1, 2e4)],
)
def test_log_ticks_do_not_overlap(low: float, high: float) -> None:
    _, ax = subplots(figsize=(6, 4))
    ax.step([low, high], [10, 500], where="post")
    ax.set_xscale("log")
    plain_log_ticks(ax, "x")
    boxes = _label_boxes(ax)
    assert boxes, "at least one labelled tick"
    assert _overlapping(boxes) == []
    assert all("10^" not in text and "times" not in text for text, _ in boxes)


def test_figures_of_a_real_run_have_readable_log_axes() -> None:
    config = ne.NeuroevoConfig(compare=True, trials=2, seed=4, budget=250, test_episodes=3)
    result = ne.run_neuroevo(config, workers=1)
    made = figures.figures(result)
    assert [name for name, _ in made] == ["curves.png", "distributions.png"]
    assert all(isinstance(fig, Figure) for _, fig in made)
    # plain Figure objects: pyplot (imported by pycma) holds none of them, so none leaks
    from matplotlib import pyplot

    assert pyplot.get_fignums() == []
    curves, dists = (fig for _, fig in made)
    assert len(curves.axes) == 2  # a panel per architecture
    for ax in curves.axes:
        assert _overlapping(_label_boxes(ax, "x")) == []
    assert _overlapping(_label_boxes(dists.axes[0], "y")) == []
