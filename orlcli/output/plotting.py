"""Shared matplotlib plumbing of the figure modules: figures without pyplot, count ticks, notes.

A panel with no data (no trial solved) or one value (every cell equal) writes a note
saying so (``note_on_axes``, ``note_at_category``) instead of drawing an empty axis.

Figures are plain ``matplotlib.figure.Figure`` objects, never pyplot's, so no state is
shared between the figures of one process (``orl assignment`` makes them all in one).
matplotlib is imported inside these functions (never at module import), so commands
that write no figure never load it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def new_figure(figsize: tuple[float, float]) -> Any:
    """A ``matplotlib.figure.Figure`` outside pyplot: no global registry, nothing to close."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: Any):
    """``(figure, axes)`` like ``pyplot.subplots``, but on a figure of ``new_figure``."""
    fig = new_figure(figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def plain_log_ticks(ax: Any, axis: str = "x") -> None:
    """Whole-number labels (10, 200, 5000) on a log axis of counts, few enough never to overlap.

    matplotlib's default labels some minor ticks in scientific form (``8x10^0``) when an
    axis spans under a decade, and those collide. Here only majors are labelled:
    1..9 within about half a decade, 1, 2, 5 per decade over a short span, 1 per decade
    (every other one if needed) over a long one; minors stay unlabelled. A span holding
    fewer than two of those (12 to 13 evaluations) gets whole-number ticks instead:
    matplotlib's own fallback there puts 12.2 and 12.4 between them, both shown as "12".
    A tick that is not a whole number (0.5 on a padded axis) is left unlabelled.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

    low, high = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    decades = np.log10(max(high, 1e-300) / max(low, 1e-300))
    if decades <= 0.6:
        subs: tuple[float, ...] = tuple(float(k) for k in range(1, 10))
    else:
        subs = (1.0, 2.0, 5.0) if decades <= 2.5 else (1.0,)
    numticks = 6 if decades > 2.5 else 10
    locator: Any = LogLocator(base=10, subs=subs, numticks=numticks)
    first, last = (int(np.floor(np.log10(max(v, 1e-300)))) for v in (low, high))
    marks = [s * 10.0**e for e in range(first, last + 1) for s in subs]
    if sum(low <= v <= high for v in marks) < 2:
        locator = MaxNLocator(nbins=5, steps=[1, 2, 5, 10], integer=True)
    which = ax.xaxis if axis == "x" else ax.yaxis
    which.set_major_locator(locator)
    which.set_major_formatter(FuncFormatter(_plain_number))
    which.set_minor_formatter(NullFormatter())


def _plain_number(value: float, _position: Any = None) -> str:
    whole = abs(value - round(value)) <= 1e-9 * max(1.0, abs(value))  # 10**k * s in floats
    return f"{round(value):,}" if whole and value >= 1 else ""


def integer_ticks(ax: Any, axis: str = "both") -> None:
    """Whole-number ticks on an axis that counts things (trials, generations, steps, rank)."""
    from matplotlib.ticker import MaxNLocator

    for name in ("x", "y") if axis == "both" else (axis,):
        # steps: 0, 100, 200 rather than 0, 60, 120; one tick is enough on a span of 1 (n = 1)
        locator = MaxNLocator(integer=True, steps=[1, 2, 5, 10], min_n_ticks=1)
        (ax.xaxis if name == "x" else ax.yaxis).set_major_locator(locator)


#: Colour of the notes that say why a panel has nothing (or one value) to show.
NOTE_COLOR = "0.35"


def note_on_axes(ax: Any, text: str, x: float = 0.5, y: float = 0.5) -> Any:
    """``text`` on ``ax`` at axes fraction ``(x, y)``: a panel with nothing to draw says why."""
    return ax.text(
        x, y, text, transform=ax.transAxes, ha="center", va="center", color=NOTE_COLOR, wrap=True
    )


def note_at_category(ax: Any, position: float, text: str) -> Any:
    """``text`` upright at the category at data x ``position`` (e.g. a box with no values)."""
    return ax.text(
        position,
        0.5,
        text,
        transform=ax.get_xaxis_transform(),
        ha="center",
        va="center",
        color=NOTE_COLOR,
        rotation=90,
    )


def at_least_zero(values: Any) -> np.ndarray:
    """An interval bound of a non-negative quantity, clipped at 0 (a count is never below it)."""
    return np.maximum(np.asarray(values, dtype=np.float64), 0.0)
