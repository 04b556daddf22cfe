"""The landscape figure: one labelled panel per slice, the center marked, one colour scale."""

from __future__ import annotations

import pytest
from orltest import png_bytes, texts_on, tick_labels, whole_numbers

from orlcli.envs.doublepole import THETA_STAR
from orlcli.experiments.landscape import LandscapeConfig, run_landscape
from orlcli.output.figures_landscape import figures, landscape_figure


def test_one_panel_per_slice_with_labels_and_center_marker() -> None:
    result = run_landscape(LandscapeConfig(slices=((2, 6), (2, 5), (1, 4), (3, 5)), grid=5))
    fig = landscape_figure(result)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_images()]
    assert len(panels) == 4  # 3 per row: 2 rows, the unused 6th axis is hidden
    for ax, piece in zip(panels, result.slices, strict=True):
        assert ax.get_xlabel() == f"$\\theta_{piece.i}$"
        assert ax.get_ylabel() == f"$\\theta_{piece.j}$"
        (marker,) = ax.get_lines()
        assert list(marker.get_xdata()) == [THETA_STAR[piece.i - 1]]
        assert list(marker.get_ydata()) == [THETA_STAR[piece.j - 1]]
        image = ax.get_images()[0]
        assert image.get_array().shape == (5, 5)
        assert (image.get_array() == piece.steps.T).all()
        assert image.norm.vmax == 1000
        assert "θ*" in ax.get_legend().get_texts()[0].get_text()


def test_figures_name_the_one_png_outside_pyplot() -> None:
    result = run_landscape(LandscapeConfig(slices=((2, 6),), grid=3))
    ((name, fig),) = figures(result)
    assert name == "landscape.png"
    assert fig.canvas.manager is None  # a plain Figure: nothing registered, nothing to close
    assert fig.get_layout_engine() is not None

    elsewhere = run_landscape(LandscapeConfig(center=(0.0,) * 6, slices=((2, 6),), grid=3))
    ((_, other),) = figures(elsewhere)
    assert other.axes[0].get_legend().get_texts()[0].get_text().startswith("center (")


def test_a_slice_where_every_cell_is_equal_says_so() -> None:
    # from theta = 0 every policy in a tiny square falls after the same 5 steps
    config = LandscapeConfig(center=(0.0,) * 6, slices=((1, 2), (3, 4)), grid=3, span=(1e-3,) * 2)
    result = run_landscape(config)
    assert all((piece.steps == 5).all() for piece in result.slices)
    ((_, fig),) = figures(result)
    png_bytes(fig)
    panels = [ax for ax in fig.axes if ax.get_images()]
    assert len(panels) == 2
    for ax in panels:
        assert texts_on(ax) == ["every cell: 5 steps"]
        assert "0% of cells balance 1000" in ax.get_title()
        assert ax.get_xlabel()
        assert ax.get_ylabel()
    (bar,) = [ax for ax in fig.axes if not ax.get_images()]
    labels = tick_labels(bar, "y")
    assert "10" in labels
    assert "1,000" in labels
    assert whole_numbers(labels)


@pytest.mark.slow
def test_every_cell_at_the_episode_cap_of_one_step() -> None:
    result = run_landscape(LandscapeConfig(slices=((1, 2),), grid=3, max_steps=1))
    ((_, fig),) = figures(result)
    png_bytes(fig)
    panel, bar = fig.axes
    assert texts_on(panel) == ["every cell: 1 step"]
    assert "100% of cells balance 1" in panel.get_title()  # not "1e+02%"
    assert "(1 step)" in panel.get_legend().get_texts()[0].get_text()
    assert tick_labels(bar, "y") == ["1"]  # a count: no 0.5 or 0.6 on the bar
    assert "\n" in fig.get_suptitle()  # one narrow panel: the title wraps instead of clipping


def test_a_varied_slice_has_no_note() -> None:
    result = run_landscape(LandscapeConfig(slices=((2, 6),), grid=5))
    ((_, fig),) = figures(result)
    assert texts_on(fig.axes[0]) == []
