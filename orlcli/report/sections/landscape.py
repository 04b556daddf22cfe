"""The paper's Figure 2 (``orl landscape``)."""

from __future__ import annotations

from orlcli.report.model import Section, Text, interval, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import make_section, make_table, source_of


def landscape(run: RunFiles) -> list[Section]:
    results = run.results
    center = results.get("center") or []
    rows = [
        [
            f"theta_{s['slice'][0]}, theta_{s['slice'][1]}",
            interval(*s.get("theta_i_range", [None, None])),
            interval(*s.get("theta_j_range", [None, None])),
            number(s.get("cells")),
            number(s.get("successes")),
            number(s.get("success_fraction"), 3),
            number(s.get("center_steps")),
            number(s.get("mean_steps")),
            number(s.get("median_steps")),
            number(s.get("largest_plateau_fraction"), 3),
            number(s.get("neighbour_change_fraction"), 3),
        ]
        for s in results.get("slices") or []
    ]
    header = ["slice", "theta_i range", "theta_j range", "cells", "successes", "success share"]
    header += ["steps at centre", "mean steps", "median steps", "largest plateau share"]
    header += ["neighbour change share"]
    centre = "theta* of the paper" if results.get("center_is_theta_star") else "the given centre"
    return [
        make_section(
            "Slices",
            Text(f"Centre ({centre}): ({', '.join(number(c, 6) for c in center)})."),
            make_table("Steps balanced on each 2-D slice", header, rows, source_of(run, "slices")),
        ),
        make_section("Figures", *run.figures(("landscape.png", "Figure 2: the fitness landscape"))),
    ]
