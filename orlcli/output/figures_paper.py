"""Figures of ``orl paper``: Fig. 1a-c, Fig. 1d and Fig. 2, drawn by their commands' modules.

``figure1.png`` is ``orl doublepole``'s Fig. 1 of the Table 1 sweep (CMA-ES, random
search, eNAC at the paper's alpha = 0.1), ``figure1d.png`` the same figure of the eNAC
sweep near theta*, ``figure2.png`` ``orl landscape``'s slices. A ``--quick`` run says on
every figure that its numbers are not the paper's.
"""

from __future__ import annotations

from typing import Any

from orlcli.experiments.paper import QUICK_BANNER, PaperResult
from orlcli.output.figures_doublepole import figure1
from orlcli.output.figures_landscape import landscape_figure


def figures(result: PaperResult) -> list[tuple[str, Any]]:
    """Every figure of a run, with its file name."""
    out = [
        ("figure1.png", figure1(result.table1)),
        ("figure1d.png", figure1(result.fig1d)),
        ("figure2.png", landscape_figure(result.landscape)),
    ]
    if result.config.quick:
        for _, figure in out:
            figure.text(0.5, 1.0, QUICK_BANNER, ha="center", va="bottom", color="C3", fontsize=9)
    return out
