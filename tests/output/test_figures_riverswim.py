"""RiverSwim figures: degenerate runs still render and say what is missing; bands stay >= 0."""

from __future__ import annotations

import io

import numpy as np
import pytest

from orlcli.experiments.riverswim import RiverSwimConfig, run_riverswim
from orlcli.output.figures_riverswim import figures


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _texts(figure) -> list[str]:
    return [t.get_text() for ax in figure.axes for t in ax.texts]


@pytest.mark.parametrize(
    ("horizon", "runs"),
    [
        pytest.param(1, 1, id="T1", marks=pytest.mark.slow),
        pytest.param(2, 1, id="T2", marks=pytest.mark.slow),
        pytest.param(50, 1, id="one-run"),
        pytest.param(50, 3, id="three", marks=pytest.mark.slow),
    ],
)
def test_every_figure_renders_for_tiny_runs(horizon: int, runs: int) -> None:
    result = run_riverswim(
        RiverSwimConfig(horizon=horizon, runs=runs, record="log:5", seed=1), workers=1
    )
    made = figures(result)
    assert [name for name, _ in made] == ["q_error.png", "policy_diff.png", "return_loss.png"]
    for _, figure in made:
        assert _png(figure).startswith(b"\x89PNG")
        if horizon < 3:
            assert any("recorded time" in t for t in _texts(figure))
        legend = figure.axes[0].get_legend().get_texts()[0].get_text()
        assert ("1 run (no band)" in legend) == (runs == 1)


def test_the_band_of_a_non_negative_metric_never_goes_below_zero() -> None:
    result = run_riverswim(RiverSwimConfig(horizon=200, runs=2, record="log:20", seed=3), workers=1)
    for _, figure in figures(result):  # Q error, PolicyDiff and ReturnLoss are all >= 0
        for collection in figure.axes[0].collections:
            for path in collection.get_paths():
                assert np.all(path.vertices[:, 1] >= -1e-12)
