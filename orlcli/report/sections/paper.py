"""The whole paper (``orl paper``): Table 1 row by row, Fig. 1, the statements, Fig. 2."""

from __future__ import annotations

from typing import Any

from orlcli.report.model import MISSING, Code, Section, Table, Text, estimate, number
from orlcli.report.runfiles import RunFiles, anchor, command_line
from orlcli.report.sections.common import make_section, make_table, quoted, source_of

#: Table 1's rows in the paper's order: (optimizer, heading, swept parameter's name).
PAPER_ROWS = (
    ("cma", "CMA-ES", "sigma0"),
    ("random", "random weight guessing", "theta_max"),
    ("nac", "episodic NAC", "alpha"),
)


def _against_paper(settings: list[dict[str, Any]], optimizer: str, source: str) -> Table:
    nac = optimizer == "nac"
    rows = []
    for s in settings:
        row = [number(s.get("value"))] + ([number(s.get("nac_sigma"))] if nac else [])
        row += [
            f"{number(s.get('successes'))}/{number(s.get('trials'))}",
            estimate(s.get("success_rate"), s.get("ci_low"), s.get("ci_high"), 3),
            MISSING
            if s.get("paper_successes") is None
            else f"{number(s.get('paper_successes'))}/500",
            number(s.get("paper_p_value"), 3),
            number(s.get("episodes_median_solved")),
            number(s.get("best_steps_median")),
        ]
        if optimizer == "cma":
            row += [number(s.get("redraws")), number(s.get("fallbacks"))]
        rows.append(row)
    name = next(p for o, _, p in PAPER_ROWS if o == optimizer)
    header = [name] + (["sigma_NAC"] if nac else [])
    header += ["ours", "rate [Wilson 95% CI]", "paper", "Fisher p vs paper"]
    header += ["median episodes (solved)", "median best steps"]
    header += ["redraws", "fallbacks"] if optimizer == "cma" else []
    return make_table(
        "Successes out of trials beside the paper's out of 500 (Fisher's exact test of the two)",
        header,
        rows,
        source,
        "n" * len(header),
    )


def _statement_section(run: RunFiles, index: int, statement: dict[str, Any]) -> Section:
    key = f"statements[{index}]"
    rows = [
        [
            c.get("case", MISSING),
            c.get("test", MISSING),
            number(c.get("statistic"), 3),
            number(c.get("p_value"), 2),
            "holds" if c.get("holds") else "does not hold",
            c.get("reading", MISSING),
        ]
        for c in statement.get("cases") or []
    ]
    cases = make_table(
        "Each case on our counts (chi2: Pearson's, without continuity correction)",
        ["case", "test", "chi2", "p", "verdict", "reading"],
        rows,
        source_of(run, f"{key}.cases"),
        "ttnntt",
    )
    return make_section(
        f"Statement {number(statement.get('number'))}",
        quoted(run, statement.get("claim"), f"{key}.claim"),
        quoted(run, statement.get("reading"), f"{key}.reading"),
        cases,
    )


def paper(run: RunFiles) -> list[Section]:
    results = run.results
    commands = results.get("commands") or {}
    lines = [command_line(["orl", *words]) for words in commands.values()]
    shell = "\n".join(f"$ {line}" for line in lines if line)
    what = make_section(
        "What ran",
        Text(
            f"{number(results.get('trials'))} trials per setting, "
            f"{number(results.get('budget'))} episodes per trial (the paper's: 500 and 10000), "
            "all in one run with one trial log. Each piece equals the command for it below."
        ),
        Code(shell, "The same trials, one command per piece (Table 1, Fig. 1d, Fig. 2)", "console")
        if shell
        else None,
    )
    table1 = results.get("table1") or {}
    settings = table1.get("settings") or []
    rows = []
    for optimizer, heading, _ in PAPER_ROWS:
        mine = [s for s in settings if s.get("optimizer") == optimizer]
        if mine:
            source = source_of(run, "table1.settings")
            rows.append(
                make_section(f"Table 1: {heading}", _against_paper(mine, optimizer, source))
            )
    differ = results.get("differs_from_paper") or []
    with_count = sum(1 for s in settings if s.get("paper_p_value") is not None)
    totals = table1.get("totals") or {}
    summary = Text(
        f"{number(len(differ))} of {number(with_count)} settings with a count in the paper "
        "differ from it at the 5% level (Fisher's exact test); where the counts truly agree, "
        "about one such test in twenty differs by chance. Totals: "
        + ", ".join(f"{k.replace('_', ' ')} {number(v)}" for k, v in totals.items())
        + "."
    )
    differing = [
        [
            s.get("label", MISSING),
            f"{number(s.get('successes'))}/{number(s.get('trials'))}",
            estimate(s.get("success_rate"), s.get("ci_low"), s.get("ci_high"), 3),
            f"{number(s.get('paper_successes'))}/500",
            number(s.get("paper_rate"), 3),
            number(s.get("paper_p_value"), 2),
        ]
        for s in settings
        if s.get("label") in differ
    ]
    not_reproduced = make_table(
        "Where the paper is not reproduced: ours against the paper's count, p < .05",
        ["setting", "ours", "rate [Wilson 95% CI]", "paper", "paper rate", "Fisher p"],
        differing,
        source_of(run, "table1.settings"),
    )
    fig1d_results = results.get("fig1d") or {}
    near = (fig1d_results.get("settings") or [{}])[0]
    fig1d = make_section(
        "Figure 1d: eNAC near theta*",
        Text(
            f"eNAC at alpha = {number(near.get('value'))}, sigma_NAC = "
            f"{number(near.get('nac_sigma'))}, started uniformly within r = "
            f"{number(fig1d_results.get('start_radius'))} of theta*: "
            f"{number(near.get('successes'))} of {number(near.get('trials'))} trials solved, "
            f"rate {estimate(near.get('success_rate'), near.get('ci_low'), near.get('ci_high'), 3)}"
            f" (Wilson 95%), median {number(near.get('episodes_median_solved'))} episodes to "
            "success among the solved. The paper gives no count for it."
        ),
        *run.figures(("figure1d.png", "Figure 1d: eNAC started near theta*")),
    )
    statements = results.get("statements") or []
    held = results.get("statements_holding")
    checked = Section(
        anchor("The paper's statements"),
        "The paper's statements, checked",
        (
            Text(
                f"{number(held)} of {number(len(statements))} statements of the paper's "
                "section 4 hold on our counts, each tested as the paper states it (its "
                "chi-square test at p < .05; Fisher's exact test where the chi-square is "
                "undefined or where our count is set against the paper's)."
            ),
        ),
        tuple(_statement_section(run, i, s) for i, s in enumerate(statements)),
    )
    landscape_run = (results.get("landscape") or {}).get("slices") or []
    slices = [
        [
            f"theta_{s['slice'][0]} x theta_{s['slice'][1]}",
            number(s.get("cells")),
            number(s.get("successes")),
            number(s.get("median_steps")),
            f"{number(s.get('largest_plateau_steps'))} steps on "
            f"{number(s.get('largest_plateau_fraction'), 3)} of the cells",
            number(s.get("neighbour_change_fraction"), 3),
        ]
        for s in landscape_run
    ]
    figure2 = make_section(
        "Figure 2: the fitness landscape around theta*",
        make_table(
            "Steps balanced on each slice, the other four coordinates at theta*",
            [
                "slice",
                "cells",
                "cells at 1000",
                "median steps",
                "largest plateau",
                "neighbours that differ",
            ],
            slices,
            source_of(run, "landscape.slices"),
            "tnnntn",
        ),
        *run.figures(("figure2.png", "Figure 2: steps balanced on two slices through theta*")),
    )
    return [
        what,
        *rows,
        make_section("Table 1 against the paper", summary, not_reproduced if differing else None),
        make_section(
            "Figure 1: median best steps against episodes",
            *run.figures(("figure1.png", "Figure 1a-c: CMA-ES, random search, eNAC (alpha 0.1)")),
        ),
        fig1d,
        checked,
        figure2,
    ]
