"""Shared matplotlib plumbing of the figure modules: figures without pyplot, log ticks.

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
    """Plain-number labels (10, 200, 5000) on a log axis, few enough never to overlap.

    matplotlib's default labels some minor ticks in scientific form (``8x10^0``) when an
    axis spans under a decade, and those collide. Here only majors are labelled:
    1..9 within about half a decade, 1, 2, 5 per decade over a short span, 1 per decade
    (every other one if needed) over a long one; minors stay unlabelled.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    low, high = ax.get_xlim() if axis == "x" else ax.get_ylim()
    decades = np.log10(max(high, 1e-300) / max(low, 1e-300))
    if decades <= 0.6:
        subs: tuple[float, ...] = tuple(float(k) for k in range(1, 10))
    else:
        subs = (1.0, 2.0, 5.0) if decades <= 2.5 else (1.0,)
    numticks = 6 if decades > 2.5 else 10
    which = ax.xaxis if axis == "x" else ax.yaxis
    which.set_major_locator(LogLocator(base=10, subs=subs, numticks=numticks))
    which.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:,.0f}" if v >= 1 else f"{v:g}"))
    which.set_minor_formatter(NullFormatter())
