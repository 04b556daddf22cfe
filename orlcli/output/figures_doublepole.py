"""Figure 1 of ``orl doublepole``: median best steps against episodes, quartile bands.

One panel per optimizer in the run, one above the other (the paper's Fig. 1a CMA-ES, 1b
random search, 1c eNAC; with ``--start-radius`` the eNAC panel is Fig. 1d). Each line is
one setting: the median over its trials of the best episode length so far, the band
its 25-75% quartiles; settings differ in colour, line style and marker. The x axis is
logarithmic so the early episodes, where most of the differences are, stay readable.
The legend, beside its panel, gives each setting's successes, and a panel where no
trial solved says so.
"""

from __future__ import annotations

from typing import Any

from orlcli.experiments.doublepole import CurveSummary, DoublePoleResult, SettingSummary
from orlcli.output.plotting import (
    at_least_zero,
    integer_ticks,
    note_on_axes,
    page_size,
    plain_log_ticks,
    series_style,
    subplots,
)

#: Lines per panel at most; eNAC's 40-setting grid is cut to one step size.
MAX_LINES = 12
#: The step size shown when the eNAC grid is cut (the paper's Fig. 1c).
PAPER_NAC_ALPHA = 0.1

TITLES = {
    "cma": "CMA-ES (Fig. 1a)",
    "random": "random weight guessing (Fig. 1b)",
    "nac": "episodic NAC (Fig. 1c)",
}


def _panel_curves(curves: list[CurveSummary]) -> tuple[list[CurveSummary], str]:
    if len(curves) <= MAX_LINES or curves[0].setting.optimizer != "nac":
        return curves, ""
    alphas = sorted({c.setting.value for c in curves})
    alpha = PAPER_NAC_ALPHA if PAPER_NAC_ALPHA in alphas else alphas[0]
    return [c for c in curves if c.setting.value == alpha], f", alpha = {alpha:g} only"


def _legend(curve: CurveSummary, summary: SettingSummary, one_alpha: bool = False) -> str:
    """A setting's legend entry; ``one_alpha``: the panel's title names eNAC's one alpha."""
    s = curve.setting
    solved = f" ({summary.successes}/{summary.trials} solved)"
    if s.optimizer == "cma":
        return f"sigma0 = {s.value:g}" + solved
    if s.optimizer == "random":
        return f"theta_max = {s.value:g}" + solved
    if one_alpha:
        return f"sigma = {s.nac_sigma:g}" + solved
    return f"alpha = {s.value:g}, sigma = {s.nac_sigma:g}" + solved


def figure1(result: DoublePoleResult) -> Any:
    """Fig. 1: one panel per optimizer, one line (median) and band (quartiles) per setting."""
    optimizers = list(dict.fromkeys(c.setting.optimizer for c in result.curves))
    fig, axes = subplots(
        len(optimizers),
        1,
        figsize=page_size(0.6 + 2.35 * len(optimizers)),
        squeeze=False,
        sharey=True,
    )
    summaries = {s.label: s for s in result.settings}
    for ax, name in zip((row[0] for row in axes), optimizers, strict=True):
        curves, cut = _panel_curves([c for c in result.curves if c.setting.optimizer == name])
        band_alpha = 0.15 if len(curves) <= 4 else 0.07  # many bands at 0.15 paint it over
        for i, c in enumerate(curves):
            style = series_style(i, len(curves))
            color = style["color"]
            summary = summaries[c.setting.label]
            # a budget of 1 leaves one point per curve, on the axis' edge: a line through it
            # would not show, a marker clipped there would show half
            single = len(c.episodes) == 1
            if single:
                style.update(marker="o", markevery=None)
            ax.plot(
                c.episodes,
                c.median,
                lw=1.5,
                clip_on=not single,
                label=_legend(c, summary, one_alpha=bool(cut)),
                **style,
            )
            ax.fill_between(
                c.episodes, at_least_zero(c.q25), c.q75, color=color, alpha=band_alpha, lw=0
            )
        if not any(summaries[c.setting.label].successes for c in curves):
            note_on_axes(ax, "no trial solved", x=0.75, y=0.95)
        title = TITLES[name]
        if name == "nac" and result.config.start_radius is not None:
            radius = result.config.start_radius
            title = f"episodic NAC from within r = {radius:g} of theta* (Fig. 1d)"
        ax.set_title(title + cut, fontsize=10)
        ax.set_xscale("log")
        ax.set_xlim(1, max(2, result.config.budget))  # a budget of 1 would be a singular axis
        plain_log_ticks(ax)
        ax.set_ylim(0, 1050)
        integer_ticks(ax, "y")
        ax.set_xlabel("episodes", fontsize=9)
        ax.set_ylabel("best steps balanced\n(median, 25-75%)", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
        # beside the panel: twelve entries inside it would hide the curves
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    trials = result.config.trials
    per = f"{trials} trial{'s' if trials != 1 else ''} per setting"
    fig.suptitle(f"Double-pole balancing, {per}", fontsize=11)
    return fig


def figures(result: DoublePoleResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    return [("figure1.png", figure1(result))]
