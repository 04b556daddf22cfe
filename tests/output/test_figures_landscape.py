"""The landscape figure: one labelled panel per slice, the center marked, one colour scale."""

from __future__ import annotations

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
