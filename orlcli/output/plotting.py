"""Shared matplotlib plumbing of the figure modules: the headless backend, log ticks, closing.

matplotlib is imported inside these functions (never at module import), so commands
that write no figure never load it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def close(fig: Any) -> None:
    """Release a pyplot figure's memory."""
    pyplot().close(fig)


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
