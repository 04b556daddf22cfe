"""Shared matplotlib plumbing of the figure modules: figures without pyplot, count ticks, notes.

Every figure is drawn for the page of the PDF report: that prints a PNG at its natural size
(pixel width / the dpi written in the file), at most ``PRINT_WIDTH_IN`` wide, scaling a
wider one down. Figures are ``FIGURE_WIDTH_IN`` wide, so they print at 100%, with no text
under ``DESIGN_MIN_PT``; what they must never print below is ``MIN_PRINTED_PT``.
Multi-panel figures stack their panels in rows, and lines differ in colour, line style
and marker (``series_style``), not only in a shade of one colour map.

A panel with no data (no trial solved) or one value (every cell equal) writes a note
saying so (``note_on_axes``, ``note_at_category``) instead of drawing an empty axis.

Figures are plain ``matplotlib.figure.Figure`` objects, never pyplot's, so no state is
shared between the figures of one process (``orl assignment`` makes them all in one).
matplotlib is imported inside these functions (never at module import), so commands
that write no figure never load it.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

#: Width (inches) of the PDF report's text column (160 mm): a figure prints at its natural
#: width up to this, a wider one is scaled down by PRINT_WIDTH_IN / width.
PRINT_WIDTH_IN = 6.3
#: The smallest size (points) any text of a figure may have where the report prints it.
MIN_PRINTED_PT = 6.0
#: The smallest font size (points) the figures are drawn with (a margin over MIN_PRINTED_PT).
DESIGN_MIN_PT = 7.0
#: Width (inches) every figure is drawn at: the text column, so it prints at 100%.
FIGURE_WIDTH_IN = PRINT_WIDTH_IN
#: The tallest figure (inches): an A4 page holds it with its caption.
MAX_FIGURE_HEIGHT_IN = 8.0
#: Resolution of the PNGs written (matplotlib writes it into the file's pHYs chunk).
FIGURE_DPI = 120
#: Margin (inches) kept around a figure's drawn content when it is cropped to it; with a
#: constrained layout's own margins the PNG stays within FIGURE_WIDTH_IN.
PAD_INCHES = 0.04

#: Line styles and markers cycled beside tab10's colours (``series_style``).
LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def printed_scale(width_in: float) -> float:
    """The factor the report prints a figure ``width_in`` inches wide at (1 up to the column)."""
    return min(1.0, PRINT_WIDTH_IN / width_in)


def page_size(height: float) -> tuple[float, float]:
    """``(FIGURE_WIDTH_IN, height)``, the height capped at ``MAX_FIGURE_HEIGHT_IN``."""
    return FIGURE_WIDTH_IN, min(float(height), MAX_FIGURE_HEIGHT_IN)


def new_figure(
    figsize: tuple[float, float],
    layout: Literal["constrained", "compressed", "tight"] | None = "constrained",
) -> Any:
    """A ``matplotlib.figure.Figure`` outside pyplot: no global registry, nothing to close.

    The constrained layout keeps titles, labels, legends and colour bars inside the figure,
    so the PNG (cropped to its content) is never wider than ``figsize``.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: Any):
    """``(figure, axes)`` like ``pyplot.subplots``, but on a figure of ``new_figure``."""
    fig = new_figure(figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def png_bytes(figure: Any) -> bytes:
    """``figure`` as the PNG ``orl`` writes: ``FIGURE_DPI``, cropped to its content."""
    import io

    buffer = io.BytesIO()
    figure.savefig(
        buffer,
        format="png",
        dpi=FIGURE_DPI,
        bbox_inches="tight",
        pad_inches=PAD_INCHES,
        metadata={"Software": None},
    )
    return buffer.getvalue()


def series_style(index: int, count: int | None = None) -> dict[str, Any]:
    """Line keywords of series ``index``: a tab10 colour, a line style and a sparse marker.

    Colour and line style cycle with periods 10 and 4, so 20 series differ in the pair;
    markers (every tenth of the line's length) tell the first eight apart in grey print too.
    ``count`` of 1 gives the plain first style (no marker needed to tell one line apart).
    """
    from matplotlib import colormaps

    style: dict[str, Any] = {
        "color": colormaps["tab10"](index % 10),
        "linestyle": LINE_STYLES[index % len(LINE_STYLES)],
    }
    if count != 1:
        style.update(marker=MARKERS[index % len(MARKERS)], markevery=0.1, markersize=4)
    return style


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
