"""The paper's Table 1 and Figure 1 (``orl doublepole``), and the best policy animated."""

from __future__ import annotations

from orlcli.report.model import MISSING, Section, Text, estimate, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import make_section, make_table, policy_animation, source_of


def doublepole(run: RunFiles) -> list[Section]:
    results = run.results
    rows = [
        [
            s.get("label", MISSING),
            number(s.get("trials")),
            number(s.get("successes")),
            estimate(s.get("success_rate"), s.get("ci_low"), s.get("ci_high"), 3),
            number(s.get("paper_successes")),
            number(s.get("paper_rate"), 3),
            number(s.get("paper_p_value"), 3),
            number(s.get("episodes_median_solved")),
            number(s.get("best_steps_median")),
        ]
        for s in results.get("settings") or []
    ]
    header = ["setting", "trials", "successes", "success rate [95% Wilson CI]"]
    header += ["paper successes", "paper rate", "p vs paper", "median episodes (solved)"]
    header += ["median best steps"]
    table1 = make_table(
        "Table 1: successes per setting beside the paper's counts",
        header,
        rows,
        source_of(run, "settings"),
    )
    rows = [
        [
            c.get("other", MISSING),
            number(c.get("cma_value")),
            number(c.get("other_value")),
            f"{number(c.get('cma_successes'))}/{number(c.get('trials_cma'))}",
            f"{number(c.get('other_successes'))}/{number(c.get('trials_other'))}",
            number(c.get("chi2"), 3),
            number(c.get("chi2_p_value"), 3),
            number(c.get("fisher_p_value"), 3),
            c.get("better") or MISSING,
        ]
        for c in results.get("comparisons") or []
    ]
    header = ["against", "CMA-ES value", "other value", "CMA-ES successes", "other successes"]
    header += ["chi2", "chi2 p", "Fisher p", "better"]
    comparisons = make_table(
        "CMA-ES against the other optimizers (chi-square and Fisher exact tests)",
        header,
        rows,
        source_of(run, "comparisons"),
        "tnnnnnnnt",
    )
    totals = results.get("totals") or {}
    total = Text(
        "Totals: "
        + ", ".join(f"{key.replace('_', ' ')} {number(value)}" for key, value in totals.items())
        + "."
    )
    return [
        make_section("Table 1", table1, total if totals else None),
        make_section("Comparisons", comparisons if rows else None),
        make_section("Figures", *run.figures(("figure1.png", "Figure 1: learning curves"))),
        *policy_animation(run),
    ]
