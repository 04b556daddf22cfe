"""Shape figures: tiny learning runs still render and say what is missing."""

from __future__ import annotations

import io

import pytest

from orlcli.experiments.shape import ShapeConfig, run_shape
from orlcli.output.figures_shape import figures


@pytest.mark.parametrize(
    ("runs", "steps"),
    [
        pytest.param(1, 1, id="1x1"),
        pytest.param(1, 2, id="1x2", marks=pytest.mark.slow),
        pytest.param(2, 50, id="2x50", marks=pytest.mark.slow),
    ],
)
def test_every_figure_renders_for_tiny_learning_runs(runs: int, steps: int) -> None:
    result = run_shape(ShapeConfig(learn=True, runs=runs, steps=steps, seed=2))
    made = dict(figures(result))
    assert set(made) == {"rewards.png", "learning.png"}
    for figure in made.values():
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png")
        assert buffer.getvalue().startswith(b"\x89PNG")
    learning = made["learning.png"]
    notes = [t.get_text() for ax in learning.axes for t in ax.texts]
    assert any("checkpoint" in n for n in notes) == (len(result.learning.checkpoints) < 3)
    assert ("1 run (no band)" in learning.texts[0].get_text()) == (runs == 1)
