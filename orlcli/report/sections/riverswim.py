"""Part 2 of the assignment: CE-OPO on RiverSwim."""

from __future__ import annotations

from typing import Any

from orlcli.report.model import MISSING, Section, Text, estimate, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import make_section, make_table, quoted, source_of

METRIC_NAMES = {
    "q_error": "Q error ||Q* - Q_t||",
    "policy_diff": "PolicyDiff",
    "return_loss": "ReturnLoss",
}


def riverswim(run: RunFiles) -> list[Section]:
    results, config = run.results, run.config
    q_star = results.get("q_star") or []
    v_star = results.get("v_star") or []
    policy = results.get("optimal_policy") or []
    rows = [
        [number(s + 1), number(q[0], 6), number(q[1], 6), number(v, 6), p]
        for s, (q, v, p) in enumerate(zip(q_star, v_star, policy, strict=False))
    ]
    q_table = make_table(
        f"Q* of {number(results.get('states'))}-state RiverSwim, gamma = "
        f"{number(config.get('gamma'))} ({results.get('state_numbering', '')})",
        ["state", "Q*(s, left)", "Q*(s, right)", "V*(s)", "pi*(s)"],
        rows,
        source_of(run, "q_star"),
        "nnnnt",
    )
    solver = results.get("solver") or {}
    solve = None
    if solver:
        solve = Text(
            f"Exact solve at every step: max Bellman residual "
            f"{number(solver.get('max_bellman_residual'), 3)}, so ||Q_t - Q*_t|| <= "
            f"{number(solver.get('error_bound'), 3)} at every step."
        )
    sections = [
        make_section(
            "Q* and the optimal policy",
            q_table,
            quoted(run, solver.get("method"), "solver.method"),
            solve,
        )
    ]
    sections.append(
        make_section(
            "The three metrics",
            *run.figures(
                ("q_error.png", "Q error ||Q* - Q_t|| against t, mean and 95% band over runs"),
                ("policy_diff.png", "PolicyDiff(t): states whose greedy action is not optimal"),
                ("return_loss.png", "ReturnLoss(t) = Q*(1, right) - Q^pi_t(1, right)"),
            ),
        )
    )
    variants = results.get("variants") or {}
    rows = []
    for name, v in variants.items():
        final, ci = v.get("final") or {}, v.get("final_ci95") or {}
        settle = v.get("settle_time") or {}
        row = [name]
        for metric in METRIC_NAMES:
            low, high = (ci.get(metric) or [None, None])[:2]
            row.append(estimate(final.get(metric), low, high))
        row.append(number(v.get("runs_with_policy_diff_zero")))
        row.append(
            f"{number(settle.get('median'))} ({number(settle.get('n_settled'))}/"
            f"{number(settle.get('n_runs'))} settled)"
        )
        rows.append(row)
    header = ["variant", *METRIC_NAMES.values(), "runs with PolicyDiff 0", "settle time median"]
    final_table = make_table(
        f"At T = {number(config.get('horizon'))}: means over {number(config.get('runs'))} runs "
        "with 95% t-intervals; settle time = first t after which the greedy policy stays optimal",
        header,
        rows,
        source_of(run, "variants"),
    )
    sections.append(make_section("Final values", final_table))
    comparison = results.get("comparison")
    if isinstance(comparison, dict):
        a, b = (comparison.get("variants") or ["a", "b"])[:2]
        rows = []
        for r in comparison.get("rows") or []:
            low, high = (r.get("difference_ci95") or [None, None])[:2]
            rows.append(
                [
                    r.get("metric", MISSING),
                    _mean_of(r.get(a)),
                    _mean_of(r.get(b)),
                    estimate(r.get("difference"), low, high),
                    number(r.get("welch_p"), 3),
                    number(r.get("mann_whitney_p"), 3),
                    r.get("primary_test", MISSING),
                    number(r.get("meaningful")),
                ]
            )
        header = ["quantity", f"mean {a}", f"mean {b}", f"difference {b} - {a} [95% CI]"]
        header += ["Welch p", "Mann-Whitney p", "deciding test", "meaningful"]
        table = make_table(
            f"Part (iii): {b} against {a} at level {number(comparison.get('level'))}",
            header,
            rows,
            source_of(run, "comparison"),
            "tnnnnntt",
        )
        statements = [
            quoted(run, r.get("statement"), f"comparison.rows[{i}].statement")
            for i, r in enumerate(comparison.get("rows") or [])
        ]
        notes = [
            quoted(run, r.get("note"), f"comparison.rows[{i}].note")
            for i, r in enumerate(comparison.get("rows") or [])
        ]
        sections.append(
            make_section(
                f"Part (iii): {b} against {a}",
                table,
                *statements,
                *notes,
                quoted(run, comparison.get("statement"), "comparison.statement"),
            )
        )
    return sections


def _mean_of(stats: Any) -> str:
    if not isinstance(stats, dict):
        return MISSING
    if "mean" in stats:
        return number(stats["mean"])
    return number(stats.get("settled_mean"))
