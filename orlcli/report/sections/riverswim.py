"""Part 2 of the assignment, CE-OPO on RiverSwim: items 2(i), 2(ii) and 2(iii).

Each answer quotes the run: Q* and its action gaps, the final metrics of each variant
with their intervals, settle times, visit counts, and the part (iii) tests. The
evidence is the Q* table, the three metric figures, the final values and the tests.
"""

from __future__ import annotations

import math
from typing import Any

from orlcli.report.model import MISSING, Section, Text, estimate, interval, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import item_section, make_table, quoted, source_of

METRIC_NAMES = {
    "q_error": "Q error ‖Q* − Qₜ‖∞",
    "policy_diff": "PolicyDiff",
    "return_loss": "ReturnLoss",
}
#: The variant of each of the parts (i) and (ii).
STANDARD, UNIFORM = "standard", "uniform-reward"
#: The variance of Unif[0, 2], the noisy reward of part (ii).
UNIFORM_VARIANCE = 1.0 / 3.0
ACTIONS = ("left", "right")


def _mean_visits(variant: dict[str, Any]) -> list[list[float]]:
    """The visit counts N(s, a) at T, averaged over the variant's runs."""
    visits = [r.get("visits") for r in variant.get("runs") or [] if isinstance(r, dict)]
    tables = [t for t in visits if isinstance(t, list) and t]
    if not tables:
        return []
    return [
        [sum(t[s][a] for t in tables) / len(tables) for a in range(len(tables[0][s]))]
        for s in range(len(tables[0]))
    ]


def _variant_values(results: dict[str, Any], name: str, gamma: float) -> dict[str, Any]:
    variant = (results.get("variants") or {}).get(name)
    if not isinstance(variant, dict):
        return {"present": False}
    final, ci = variant.get("final") or {}, variant.get("final_ci95") or {}
    settle = variant.get("settle_time") or {}
    per_run = [s for s in settle.get("per_run") or [] if s is not None]
    visits = _mean_visits(variant)
    values: dict[str, Any] = {
        "present": True,
        "q_error": number(final.get("q_error")),
        "q_error_ci": interval(*(ci.get("q_error") or [None, None])[:2]),
        "return_loss": number(final.get("return_loss")),
        "pd0": number(variant.get("runs_with_policy_diff_zero")),
        "all_settled": settle.get("n_settled") == settle.get("n_runs"),
        "n_settled": number(settle.get("n_settled")),
        "settle_median": number(settle.get("median")),
        "settle_list": ", ".join(number(s) for s in settle.get("per_run") or []) or "none",
        "early": number(sum(1 for s in per_run if s <= 1000)),
        "slowest": number(max(per_run)) if per_run else MISSING,
        "rare_state": MISSING,
        "rare_action": MISSING,
        "rare_visits": MISSING,
    }
    if visits:
        pairs = [(visits[s][a], s, a) for s in range(len(visits)) for a in range(len(visits[s]))]
        count, s, a = min(pairs)
        values.update(rare_state=number(s + 1), rare_action=ACTIONS[a], rare_visits=number(count))
        noisy = results.get("noisy_reward") or {}
        state = noisy.get("state", len(visits))
        n_noisy = visits[int(state) - 1][1] if isinstance(state, int) else 0
        if n_noisy > 0:
            sd = math.sqrt(UNIFORM_VARIANCE / n_noisy)
            values.update(
                noisy_state=number(state),
                noisy_visits=number(n_noisy),
                noisy_share=f"{100 * n_noisy / sum(map(sum, visits)):.0f}%",
                noise_sd=number(sd, 2),
                noise_q=number(sd / (1.0 - gamma), 2),
            )
    values.setdefault("noisy_state", MISSING)
    values.setdefault("noisy_visits", MISSING)
    values.setdefault("noisy_share", MISSING)
    values.setdefault("noise_sd", MISSING)
    values.setdefault("noise_q", MISSING)
    return values


def _common_values(results: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    q_star = [q for q in results.get("q_star") or [] if isinstance(q, list) and len(q) == 2]
    gaps = [q[1] - q[0] for q in q_star]
    solver = results.get("solver") or {}
    smallest = min(range(len(gaps)), key=lambda s: abs(gaps[s])) if gaps else None
    v_star = results.get("v_star") or [None]
    return {
        "alpha": config.get("alpha"),
        "epsilon": config.get("epsilon"),
        "states": results.get("states"),
        "horizon": config.get("horizon"),
        "runs": number(config.get("runs")),
        "solver": str(solver.get("method", "solver not recorded")),
        "residual": solver.get("max_bellman_residual"),
        "pi_star": ", ".join(str(p) for p in results.get("optimal_policy") or []),
        "v1": v_star[0],
        "gaps": ", ".join(f"{number(g)} (state {s + 1})" for s, g in enumerate(gaps)) or MISSING,
        "min_gap": number(gaps[smallest]) if smallest is not None else MISSING,
        "min_gap_state": number(smallest + 1) if smallest is not None else MISSING,
    }


def _comparison_values(results: dict[str, Any], config: dict[str, Any], noise_q: str) -> dict:
    comparison = results.get("comparison")
    variants = list((results.get("variants") or {}).keys())
    if not isinstance(comparison, dict):
        return {"compared": False, "variants": ", ".join(variants) or "no variant"}
    a, b = (comparison.get("variants") or [STANDARD, UNIFORM])[:2]
    rows = []
    for row in comparison.get("rows") or []:
        low, high = (row.get("difference_ci95") or [None, None])[:2]
        rows.append(
            {
                "metric": str(row.get("metric", MISSING)),
                "difference": number(row.get("difference")),
                "ci": interval(low, high),
                "welch": number(row.get("welch_p"), 3),
                "mw": number(row.get("mann_whitney_p"), 3),
                "meaningful": bool(row.get("meaningful")),
            }
        )
    variants_block = results.get("variants") or {}
    settle = {name: (variants_block.get(name) or {}).get("settle_time") or {} for name in (a, b)}
    slowest = {
        name: max((s for s in settle[name].get("per_run") or [] if s is not None), default=None)
        for name in (a, b)
    }
    finals = {name: (variants_block.get(name) or {}).get("final") or {} for name in (a, b)}
    return {
        "compared": True,
        "a": a,
        "b": b,
        "runs": number(config.get("runs")),
        "rows": rows,
        "any_meaningful": any(r["meaningful"] for r in rows),
        "noise_q": noise_q if noise_q != MISSING else "0",
        "q_standard": number(finals[a].get("q_error")),
        "q_uniform": number(finals[b].get("q_error")),
        "standard_slowest": (slowest[a] or 0) > (slowest[b] or 0),
        "slowest_standard": number(slowest[a]),
        "slowest_uniform": number(slowest[b]),
        "median_standard": number(settle[a].get("median")),
        "median_uniform": number(settle[b].get("median")),
    }


def riverswim(run: RunFiles) -> list[Section]:
    results, config = run.results, run.config
    gamma = g if isinstance(g := config.get("gamma"), (int, float)) else 0.98
    q_star = results.get("q_star") or []
    v_star = results.get("v_star") or []
    policy = results.get("optimal_policy") or []
    rows = [
        [
            number(s + 1),
            number(q[0], 6),
            number(q[1], 6),
            number(q[1] - q[0], 4),
            number(v, 6),
            str(p),
        ]
        for s, (q, v, p) in enumerate(zip(q_star, v_star, policy, strict=False))
    ]
    q_table = make_table(
        f"Q* of {number(results.get('states'))}-state RiverSwim, γ = {number(gamma)} "
        f"({results.get('state_numbering', '')}), solved exactly",
        ["state", "Q*(s, left)", "Q*(s, right)", "gap right − left", "V*(s)", "π*(s)"],
        rows,
        source_of(run, "q_star"),
        "nnnnnt",
    )
    solver = results.get("solver") or {}
    solve = None
    if solver:
        solve = Text(
            f"Exact solve at every step: max Bellman residual "
            f"{number(solver.get('max_bellman_residual'), 3)}, so ‖Qₜ − Q*ₜ‖∞ ≤ "
            f"{number(solver.get('error_bound'), 3)} at every step, where Q*ₜ is the optimal "
            "Q-function of the estimated model."
        )
    figures = run.figures(
        ("q_error.png", "Q error ‖Q* − Qₜ‖∞ against t, mean and 95% band over runs"),
        ("policy_diff.png", "PolicyDiff(t): states whose greedy action is not optimal"),
        ("return_loss.png", "ReturnLoss(t) = Q*(1, right) − Q^πₜ(1, right)"),
    )
    final_rows = []
    for name, v in (results.get("variants") or {}).items():
        final, ci = v.get("final") or {}, v.get("final_ci95") or {}
        settle = v.get("settle_time") or {}
        row = [str(name)]
        for metric in METRIC_NAMES:
            low, high = (ci.get(metric) or [None, None])[:2]
            row.append(estimate(final.get(metric), low, high))
        row.append(number(v.get("runs_with_policy_diff_zero")))
        row.append(
            f"{number(settle.get('median'))} ({number(settle.get('n_settled'))}/"
            f"{number(settle.get('n_runs'))} settled)"
        )
        final_rows.append(row)
    header = ["variant", *METRIC_NAMES.values(), "runs with PolicyDiff 0"]
    header += ["median settle step"]
    final_table = make_table(
        f"At T = {number(config.get('horizon'))}: means over {number(config.get('runs'))} runs "
        "with 95% t-intervals (kept inside the range each quantity can take); the settle step "
        "is the first t after which the greedy policy stays optimal (median over the runs)",
        header,
        final_rows,
        source_of(run, "variants"),
    )
    common = _common_values(results, config)
    standard = _variant_values(results, STANDARD, gamma)
    uniform = _variant_values(results, UNIFORM, gamma)
    evidence_iii: list[Any] = [final_table]
    comparison = results.get("comparison")
    if isinstance(comparison, dict):
        a, b = (comparison.get("variants") or ["a", "b"])[:2]
        test_rows = []
        for r in comparison.get("rows") or []:
            low, high = (r.get("difference_ci95") or [None, None])[:2]
            test_rows.append(
                [
                    str(r.get("metric", MISSING)),
                    _mean_of(r.get(a)),
                    _mean_of(r.get(b)),
                    estimate(r.get("difference"), low, high),
                    number(r.get("welch_p"), 3),
                    number(r.get("mann_whitney_p"), 3),
                    str(r.get("primary_test", MISSING)),
                    number(r.get("meaningful")),
                ]
            )
        header = ["quantity", f"mean {a}", f"mean {b}", f"difference {b} − {a} [95% CI]"]
        header += ["Welch p", "Mann–Whitney p", "deciding test", "meaningful"]
        evidence_iii.append(
            make_table(
                f"{b} against {a} at level {number(comparison.get('level'))} (settle time: "
                "means over the settled runs; the rank test decides)",
                header,
                test_rows,
                source_of(run, "comparison"),
                "tnnnnntt",
            )
        )
        evidence_iii += [
            quoted(run, r.get("note"), f"comparison.rows[{i}].note")
            for i, r in enumerate(comparison.get("rows") or [])
        ]
        evidence_iii.append(quoted(run, comparison.get("statement"), "comparison.statement"))
    return [
        item_section(
            "2(i)",
            {**common, "v": standard},
            [q_table, quoted(run, solver.get("method"), "solver.method"), solve, *figures],
        ),
        item_section(
            "2(ii)",
            {**common, "v": uniform},
            [Text("The table of Q* and the figures of part (i) show both variants."), final_table],
        ),
        item_section(
            "2(iii)",
            _comparison_values(results, config, uniform.get("noise_q", MISSING)),
            evidence_iii,
        ),
    ]


def _mean_of(stats: Any) -> str:
    if not isinstance(stats, dict):
        return MISSING
    if "mean" in stats:
        return number(stats["mean"])
    return number(stats.get("settled_mean"))
