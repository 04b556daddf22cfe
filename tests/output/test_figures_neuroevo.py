"""Figures of ``orl neuroevo``: readable log axes, and runs where nothing (or one thing) solved."""

from __future__ import annotations

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from orltest import png_bytes, texts_on, tick_labels, whole_numbers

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


@pytest.mark.slow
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


# ----------------------------------------------------------------------------- degenerate runs
# Results built by hand (the engine's own summaries), so each case is exact and instant.


def _trial(bias: bool, trial: int, *, solved: bool, evaluations: int, test: int = 500):
    """A trial of ``evaluations`` in generations of 10; ``test`` steps on each held-out start."""
    bounds = [*range(10, evaluations, 10), evaluations]
    best = [min(500, 10 * g) for g in range(1, len(bounds) + 1)]
    if solved:
        best[-1] = 500
    else:
        best = [min(b, 499) for b in best]
    history = tuple(
        (g, e, b, b, 0.01) for g, (e, b) in enumerate(zip(bounds, best, strict=True), start=1)
    )
    return ne.TrialResult(
        bias=bias,
        trial=trial,
        seed=trial,
        solved=solved,
        evaluations=evaluations,
        generations=len(bounds),
        stop_reason="ftarget" if solved else "budget",
        popsize=10,
        best_steps=best[-1],
        vector=(0.0,) * ne.n_params(bias),
        solved_on_reset_seed=2 if solved else None,
        history=history,
        train_episodes=tuple((2 * i, 10) for i in range(evaluations)),
        test_episodes=((1, test), (3, test)),
        test_mirror_steps=(test, test),
    )


def _result(*trials, compare: bool = False) -> ne.NeuroevoResult:
    config = ne.NeuroevoConfig(
        bias=trials[0].bias,
        compare=compare,
        trials=max(t.trial for t in trials),
        budget=300,
        test_episodes=2,
    )
    summaries = tuple(
        ne.summarise_architecture(b, [t for t in trials if t.bias == b])
        for b in config.architectures
    )
    comparison = None
    if compare:
        comparison = ne.compare([t for t in trials if t.bias], [t for t in trials if not t.bias])
    return ne.NeuroevoResult(config, tuple(trials), summaries, comparison)


UNSOLVED = [_trial(True, t, solved=False, evaluations=300) for t in (1, 2, 3)]
CASES = {
    # the run of `orl neuroevo --trials 3 --budget 300 --seed 1`: nothing solves
    "no trial solved": _result(*UNSOLVED),
    "no trial solved, compared": _result(
        *UNSOLVED,
        *(_trial(False, t, solved=False, evaluations=300) for t in (1, 2, 3)),
        compare=True,
    ),
    "one architecture solves": _result(
        *UNSOLVED,
        *(_trial(False, t, solved=True, evaluations=20 + t) for t in (1, 2, 3)),
        compare=True,
    ),
    "one trial, solved": _result(_trial(False, 1, solved=True, evaluations=13)),
    "one trial, unsolved": _result(_trial(True, 1, solved=False, evaluations=1)),
    "all values equal": _result(*(_trial(True, t, solved=True, evaluations=40) for t in (1, 2))),
    "two solutions a step apart": _result(
        _trial(True, 1, solved=True, evaluations=12), _trial(True, 2, solved=True, evaluations=13)
    ),
}


#: The cases rendered in the quick loop; the full suite renders every case.
QUICK_CASES = ("no trial solved",)


@pytest.mark.parametrize(
    "case", [c if c in QUICK_CASES else pytest.param(c, marks=pytest.mark.slow) for c in CASES]
)
def test_every_figure_renders_degenerate_runs_and_says_what_is_missing(case: str) -> None:
    result = CASES[case]
    drawn = dict(figures.figures(result))
    for fig in drawn.values():
        png_bytes(fig)
    curves, (left, right) = drawn["curves.png"], drawn["distributions.png"].axes
    for ax, summary in zip(curves.axes, result.by_architecture, strict=True):
        assert f"{summary.solved}/{summary.trials} solved" in ax.get_title()
        assert ax.get_xlabel() == "evaluations (episodes)"
        assert whole_numbers(tick_labels(ax, "y"))
        assert whole_numbers(tick_labels(ax, "x"))
        assert tick_labels(ax, "x"), "a labelled evaluation count"
        assert ax.get_ylim()[0] == 0
    assert curves.axes[0].get_ylabel()
    for ax in (left, right):
        assert ax.get_xlabel()
        assert ax.get_ylabel()
        notes = texts_on(ax)
        # one "no trial solved" above each architecture without a solution, none elsewhere
        assert notes.count("no trial solved") == sum(s.solved == 0 for s in result.by_architecture)
    solved_somewhere = any(s.solved for s in result.by_architecture)
    assert left.get_yscale() == ("log" if solved_somewhere else "linear")
    if solved_somewhere:
        labels = tick_labels(left, "y")
        assert len(labels) >= 2
        assert whole_numbers(labels)
        assert len(set(labels)) == len(labels), labels  # 12 and 13, never 12, 12, 12, 13
    else:
        assert tick_labels(left, "y") == []  # no value, no scale: the notes say why
    assert right.get_ylim()[0] == 0  # a mean episode length is never below 0


def test_a_category_note_sits_above_its_architecture() -> None:
    (left, _right) = figures.distributions_figure(CASES["one architecture solves"]).axes
    (note,) = left.texts
    assert note.get_text() == "no trial solved"
    assert note.get_position()[0] == 1  # the with-bias box, the first category


@pytest.mark.parametrize(("low", "high"), [(12, 13), (40, 41), (499, 500), (7, 9)])
def test_log_ticks_on_a_narrow_count_span_are_distinct_whole_numbers(low, high) -> None:
    _, ax = subplots(figsize=(6, 4))
    ax.plot([1, 2], [low, high], "o")
    ax.set_yscale("log")
    plain_log_ticks(ax, "y")
    labels = tick_labels(ax, "y")
    assert len(labels) >= 2
    assert whole_numbers(labels)
    assert len(set(labels)) == len(labels), labels
    assert _overlapping(_label_boxes(ax, "y")) == []
