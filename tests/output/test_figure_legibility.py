"""Every figure ``orl`` writes reads where the PDF report prints it.

The report prints a PNG at its natural size (pixel width / the dpi in the file), at most
``PRINT_WIDTH_IN`` wide, scaling a wider one down. Each figure of each command is built
from a small real run, rendered as ``orl`` writes it (``plotting.png_bytes``), and every
visible text of it (titles, labels, ticks, legends, notes, colour bars) must print at
``MIN_PRINTED_PT`` or more. The filmstrip (the PDF's stand-in for an animation) is a PNG
of its own: its frames must print large enough to see the poles, its words legibly.
``orl assignment`` draws its parts with these same figure functions.
"""

from __future__ import annotations

import dataclasses
import io
from functools import cache

import matplotlib.text
import numpy as np
import pytest
from PIL import Image

from orlcli.envs import doublepole as dp
from orlcli.experiments import neuroevo as ne
from orlcli.experiments.doublepole import run_doublepole
from orlcli.experiments.gauss import GaussConfig, run_gauss
from orlcli.experiments.landscape import LandscapeConfig, run_landscape
from orlcli.experiments.paper import PaperConfig, PaperResult
from orlcli.experiments.replay import cartpole_episode, doublepole_episode
from orlcli.experiments.riverswim import RiverSwimConfig, run_riverswim
from orlcli.experiments.shape import ShapeConfig, run_shape
from orlcli.output import animation as an
from orlcli.output import (
    figures_doublepole,
    figures_gauss,
    figures_landscape,
    figures_neuroevo,
    figures_paper,
    figures_riverswim,
    figures_shape,
)
from orlcli.output.plotting import (
    DESIGN_MIN_PT,
    MAX_FIGURE_HEIGHT_IN,
    MIN_PRINTED_PT,
    PRINT_WIDTH_IN,
    png_bytes,
    printed_scale,
)

#: The smallest printed width (inches) of one filmstrip frame: the poles must show.
MIN_FRAME_IN = 1.4
#: Height allowance over MAX_FIGURE_HEIGHT_IN: ``orl paper --quick``'s banner above a figure.
BANNER_IN = 0.3

PAPER = PaperConfig(trials=1, quick=True, seed=11)


# ----------------------------------------------------------------------------- the figures
# One builder per command (and per layout that changes with the run); each returns the
# command's (file name, Figure) pairs. Results are cached: each run is made once.


@cache
def _doublepole(which: str):
    config = PAPER.table1_config() if which == "table1" else PAPER.fig1d_config()
    return run_doublepole(dataclasses.replace(config, budget=12, trials=2), workers=1)


@cache
def _landscape(count: int):
    pairs = ((2, 6), (2, 5), (1, 4), (3, 5), (1, 2), (4, 6))[:count]
    return run_landscape(LandscapeConfig(slices=pairs, grid=3))


def _gauss(**options):
    return lambda: figures_gauss.figures(run_gauss(GaussConfig(samples=400, seed=1, **options)))


BUILDERS = {
    "gauss": _gauss(dim=5),
    "gauss n=1": _gauss(dim=1, m=(1,)),
    "gauss five m": _gauss(dim=12, m=(1, 3, 6, 12, 24)),
    "gauss nine m": _gauss(dim=3, m=tuple(range(1, 10))),
    "riverswim": lambda: figures_riverswim.figures(
        run_riverswim(
            RiverSwimConfig(
                horizon=300,
                runs=3,
                record="log:10",
                variants=("standard", "uniform-reward"),
                seed=1,
            ),
            workers=1,
        )
    ),
    "shape": lambda: figures_shape.figures(
        run_shape(ShapeConfig(phi="s/2", learn=True, runs=3, steps=200, seed=2))
    ),
    "shape 40 states": lambda: figures_shape.figures(run_shape(ShapeConfig(states=40, seed=2))),
    "neuroevo": lambda: figures_neuroevo.figures(
        ne.run_neuroevo(
            ne.NeuroevoConfig(compare=True, trials=3, seed=4, budget=250, test_episodes=3),
            workers=1,
        )
    ),
    "neuroevo one architecture": lambda: figures_neuroevo.figures(
        ne.run_neuroevo(ne.NeuroevoConfig(trials=2, seed=4, budget=100, test_episodes=2), workers=1)
    ),
    "doublepole": lambda: figures_doublepole.figures(_doublepole("table1")),
    "doublepole fig1d": lambda: figures_doublepole.figures(_doublepole("fig1d")),
    "landscape 1 slice": lambda: figures_landscape.figures(_landscape(1)),
    "landscape 2 slices": lambda: figures_landscape.figures(_landscape(2)),
    "landscape 6 slices": lambda: figures_landscape.figures(_landscape(6)),
    "paper --quick": lambda: figures_paper.figures(
        PaperResult(PAPER, _doublepole("table1"), _doublepole("fig1d"), _landscape(2), ())
    ),
}


#: The figures checked in the quick loop; the full suite checks every command and layout
#: (rendering is slow).
QUICK_CASES = ("doublepole",)
CASES = [c if c in QUICK_CASES else pytest.param(c, marks=pytest.mark.slow) for c in BUILDERS]


def _texts(figure) -> list[matplotlib.text.Text]:
    """Every text the figure draws: visible, not empty, not on a hidden panel."""
    return [
        text
        for text in figure.findobj(matplotlib.text.Text)
        if text.get_visible()
        and text.get_text().strip()
        and (text.axes is None or text.axes.get_visible())
    ]


def _drawn_boxes(figure) -> list[tuple[str, object]]:
    """Each drawn text and its box on a fresh Agg canvas (ticks outside the view are not drawn)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    undrawn = set()
    for ax in figure.axes:
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            slack = 1e-9 * (high - low)
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                if not low - slack <= tick.get_loc() <= high + slack:
                    undrawn.update((id(tick.label1), id(tick.label2)))
    return [
        (text.get_text(), text.get_window_extent(renderer))
        for text in _texts(figure)
        if id(text) not in undrawn
    ]


def _overlaps(figure) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes overlap (a sliver of 1-5% of a box is let pass)."""
    boxes = [(text, box.shrunk(0.98, 0.9)) for text, box in _drawn_boxes(figure)]
    return [
        (a[:30], b[:30])
        for i, (a, box_a) in enumerate(boxes)
        for b, box_b in boxes[i + 1 :]
        if box_a.overlaps(box_b)
    ]


def _printed_inches(png: bytes) -> tuple[float, float]:
    """A PNG's natural size in inches (its pixels over the dpi written into it)."""
    image = Image.open(io.BytesIO(png))
    dpi_x, dpi_y = image.info["dpi"]
    return image.size[0] / dpi_x, image.size[1] / dpi_y


@pytest.mark.parametrize("case", CASES)
def test_every_text_of_every_figure_prints_at_6_pt_or_more(case: str) -> None:
    drawn = BUILDERS[case]()
    assert drawn
    for name, figure in drawn:
        width, height = _printed_inches(png_bytes(figure))  # also lays the figure out
        assert width <= PRINT_WIDTH_IN + 1e-6, f"{case} {name}: {width:.2f} in wide"
        assert height <= MAX_FIGURE_HEIGHT_IN + BANNER_IN, f"{case} {name}: {height:.2f} in"
        scale = printed_scale(width)
        texts = _texts(figure)
        assert texts, f"{case} {name}: no text found"
        small = [
            (t.get_text()[:40], t.get_fontsize())
            for t in texts
            if t.get_fontsize() * scale < MIN_PRINTED_PT
        ]
        assert small == [], f"{case} {name} ({width:.2f} in wide): {small}"
        # the margin the figures are designed with, over the printed minimum
        assert min(t.get_fontsize() for t in texts) >= DESIGN_MIN_PT, (case, name)
        assert _overlaps(figure) == [], f"{case} {name}: texts on top of each other"


@pytest.mark.parametrize("case", ["riverswim", "shape", "doublepole"])
def test_lines_of_a_panel_differ_in_more_than_colour(case: str) -> None:
    for name, figure in BUILDERS[case]():
        for ax in figure.axes:
            lines = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
            if len(lines) < 2:
                continue
            looks = [(line.get_linestyle(), line.get_marker()) for line in lines]
            assert len(set(looks[:8])) == len(looks[:8]), (case, name, ax.get_title(), looks)


@pytest.mark.slow
def test_single_runs_are_faint_and_the_mean_stands_out() -> None:
    for name, figure in BUILDERS["riverswim"]():
        (ax,) = figure.axes
        faint = [line for line in ax.get_lines() if (line.get_alpha() or 1.0) <= 0.2]
        summary = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
        assert len(faint) == 2 * 3, name  # 3 runs of each of the two variants
        assert all(line.get_linewidth() <= 1.0 for line in faint)
        assert len(summary) == 2
        assert all(line.get_linewidth() >= 2 for line in summary)
    curves = dict(BUILDERS["neuroevo"]())["curves.png"]
    for ax in curves.axes:
        widths = sorted(line.get_linewidth() for line in ax.get_lines() if line.get_linestyle())
        faint = [line for line in ax.get_lines() if (line.get_alpha() or 1.0) <= 0.2]
        assert len(faint) == 3
        assert all(line.get_linewidth() <= 1.0 for line in faint)
        assert widths[-1] >= 2  # the median over the trials


def test_the_covariance_figure_shows_empirical_minus_theory_on_a_centred_scale() -> None:
    result = run_gauss(GaussConfig(dim=4, samples=400, seed=1))
    figure = figures_gauss.covariance_figure(result)
    panels = [ax for ax in figure.axes if ax.get_images()]
    assert len(panels) == len(result.sums)
    for ax, sums in zip(panels, result.sums, strict=True):
        (image,) = ax.get_images()
        theory = float(sums.weights @ sums.weights) * np.eye(4)
        difference = result.empirical_cov_zw[sums.m] - theory
        assert np.allclose(image.get_array(), difference)
        low, high = image.get_clim()
        assert low == -high == pytest.approx(-np.abs(difference).max())
        assert image.get_cmap().name == "RdBu_r"  # diverging, white at 0
        title = ax.get_title()
        assert f"max |diff| = {np.abs(difference).max():.2g}" in title
        se = float(sums.weights @ sums.weights) / np.sqrt(400)  # an off-diagonal entry's
        assert f"{se:.2g} (off)" in title
        assert "SE" in title


# ----------------------------------------------------------------------------- filmstrip

EPISODES = {
    "cartpole balanced": lambda: cartpole_episode(
        np.array([0.05, 0.2, 1.0, 0.3] + [0.0] * 16 + [1.0] + [0.0] * 4), False, 7
    ),
    "cartpole falls": lambda: cartpole_episode(np.zeros(25), False, 1),
    "double pole theta*": lambda: doublepole_episode(np.array(dp.THETA_STAR)),
    "double pole falls": lambda: doublepole_episode(np.zeros(6)),
}


@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=pytest.mark.slow) if "falls" in c else c for c in EPISODES]
)
def test_filmstrip_frames_and_words_read_in_print(case: str) -> None:
    episode = EPISODES[case]()
    title = "double pole\ntheta*" if "double" in case else "CartPole-v1\nbest-nobias-1"
    width, height = _printed_inches(an.filmstrip_png(episode, title=title))
    assert width <= PRINT_WIDTH_IN
    assert height <= MAX_FIGURE_HEIGHT_IN
    printed = min(width, PRINT_WIDTH_IN)
    figure = an.filmstrip_figure(episode, title=title)
    assert len(figure.axes) == an.FILMSTRIP_FRAMES
    for ax in figure.axes:  # each frame's share of the PNG's width, as printed
        frame_in = ax.get_position().width * printed
        assert frame_in >= MIN_FRAME_IN, f"a frame prints {frame_in:.2f} in wide"
    texts = _texts(figure)
    assert len(texts) >= 2 + len(figure.axes)  # title, key and each frame's step
    scale = printed / width
    assert min(t.get_fontsize() for t in texts) * scale >= MIN_PRINTED_PT
    # every word lies inside the PNG (the filmstrip is not cropped to its content)
    box = figure.bbox
    for text, extent in _drawn_boxes(figure):
        assert box.x0 - 1 <= extent.x0, text
        assert extent.x1 <= box.x1 + 1, text
        assert box.y0 - 1 <= extent.y0, text
        assert extent.y1 <= box.y1 + 1, text
    assert _overlaps(figure) == []
