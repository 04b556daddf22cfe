"""Part 3 of the assignment, potential-based reward shaping: items 3(i), 3(ii) and 3(iii).

3(i) and 3(ii) are proofs, checked on the exact solutions of M and M' and by Q-learning
with each potential; 3(iii) derives R' of RiverSwim with Φ(s) = s/2 in closed form, and
the report evaluates that closed form beside the run's R', an independent check.
"""

from __future__ import annotations

from typing import Any

from markupsafe import Markup

from orlcli.report.model import MISSING, Section, Table, number, verdict
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import (
    cell_text,
    item_section,
    make_table,
    quoted,
    source_of,
)

#: The columns of values.csv that the report reads.
VALUE_COLUMNS = (
    "state",
    "phi",
    "v_star",
    "shaped_v_star",
    "v_star_minus_phi",
    "optimal_actions",
    "shaped_optimal_actions",
)


def riverswim_shaped_reward(states: int, gamma: float) -> list[tuple[float, float]]:
    """R'(s, left), R'(s, right) of RiverSwim with Φ(s) = s/2, states 1..S: the closed form.

    Written from the derivation in the answer to 3(iii), not from the model arrays, so
    it checks the engine's R' = R + γ P Φ − Φ independently.
    """
    rows = []
    for s in range(1, states + 1):
        left = 0.05 + (gamma - 1) / 2 if s == 1 else -((1 - gamma) * s + gamma) / 2
        if s == 1:
            right = 0.7 * gamma - 0.5
        elif s < states:
            right = 0.175 * gamma - (1 - gamma) * s / 2
        else:
            right = 1 + (gamma * (states - 0.4) - states) / 2
        rows.append((left, right))
    return rows


def _is_assignment_case(results: dict[str, Any]) -> bool:
    phi = str(results.get("phi_expression", "")).replace(" ", "")
    return (
        results.get("mdp") == "riverswim"
        and results.get("index_base") == 1
        and phi in ("s/2", "0.5*s", "s*0.5")
        and results.get("actions") == ["left", "right"]
        and len(results.get("states") or []) >= 2
    )


def _markdown_table(header: list[str], rows: list[list[str]]) -> Markup:
    """A small pipe table of numbers for the answer's text (cells are ours, not the run's)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return Markup("\n".join(lines))


def _ranges(shaped: list[list[float]]) -> dict[str, str]:
    """The spans of R'(s, right) in the river and of R'(s, left) away from the left bank."""
    river = [row[1] for row in shaped[1:-1]] or [shaped[0][1]]
    left = [row[0] for row in shaped[1:]] or [shaped[0][0]]
    return {
        "right_low": number(min(river), 4),
        "right_high": number(max(river), 4),
        "left_low": number(min(left), 4),
        "left_high": number(max(left), 4),
    }


def _learning_values(learning: Any) -> list[dict[str, Any]]:
    if not isinstance(learning, dict):
        return []
    out = []
    for st in learning.get("settings") or []:
        if not isinstance(st, dict):
            continue
        out.append(
            {
                "name": str(st.get("name", MISSING)).replace("Phi", "Φ"),
                "settled": number(st.get("settled_runs")),
                "runs": number(st.get("runs")),
                "median_settled": ""
                if st.get("median_settled_step") is None
                else number(st.get("median_settled_step")),
                "median_first": _never(st.get("median_first_optimal_step")),
                "final_pd": number(st.get("final_policy_diff_mean"), 3),
                "settled_steps": st.get("median_settled_step"),
                "first_steps": st.get("median_first_optimal_step"),
                "settled_n": st.get("settled_runs"),
            }
        )
    return out


def shape(run: RunFiles) -> list[Section]:
    results, config = run.results, run.config
    actions = [str(a) for a in results.get("actions") or []]
    states = results.get("states") or []
    names = results.get("state_names")
    phi = results.get("phi") or []
    reward, shaped = results.get("reward") or [], results.get("shaped_reward") or []
    gamma = g if isinstance(g := results.get("gamma"), (int, float)) else None
    case = _is_assignment_case(results) and gamma is not None
    closed = [] if gamma is None or not case else riverswim_shaped_reward(len(states), gamma)
    header = ["s", *(["name"] if names else []), "Φ(s)"]
    header += [f"R(s, {a})" for a in actions] + [f"R'(s, {a})" for a in actions]
    header += [f"closed form R'(s, {a})" for a in actions] if case else []
    rows = []
    for i, s in enumerate(states):
        row = [number(s), *([str(names[i])] if names else []), number(phi[i], 6)]
        row += [number(reward[i][a], 6) for a in range(len(actions))]
        row += [number(shaped[i][a], 6) for a in range(len(actions))]
        row += [number(v, 6) for v in closed[i]] if case else []
        rows.append(row)
    mdp = (
        f"{number(len(states))}-state RiverSwim"
        if results.get("mdp") == "riverswim"
        else str(results.get("mdp"))
    )
    rewards_table = make_table(
        f"R and R'(s, a) = R(s, a) + Σₛ′ P(s′|s, a)(γΦ(s′) − Φ(s)) of {mdp}, "
        f"γ = {number(gamma)}, Φ(s) = {results.get('phi_expression')}, states numbered "
        f"from {number(results.get('index_base'))}"
        + ("; the closed form of the derivation beside the run's R'" if case else ""),
        header,
        rows,
        source_of(run, "reward, shaped_reward"),
        "".join("t" if h == "name" else "n" for h in header),
    )
    verification, values_table = _verification(run, results)
    learning = _learning_values(results.get("learning"))
    by_name = {s["name"]: s for s in learning}
    plain, half, vstar = (by_name.get(n) for n in ("Φ = 0", "Φ = s/2", "Φ = V*"))
    vstar_slower = bool(
        half
        and vstar
        and isinstance(half["settled_steps"], (int, float))
        and isinstance(vstar["settled_steps"], (int, float))
        and vstar["settled_steps"] > half["settled_steps"]
        and isinstance(vstar["first_steps"], (int, float))
        and isinstance(half["first_steps"], (int, float))
        and vstar["first_steps"] < half["first_steps"]
    )
    tolerance = results.get("tolerance")
    common = {"mdp": mdp, "gamma": gamma, "phi": str(results.get("phi_expression"))}
    max_difference = 0.0
    for i in range(len(closed)):
        for a in range(2):
            max_difference = max(max_difference, abs(shaped[i][a] - closed[i][a]))
    answer_rows = [
        [number(s), *(number(shaped[i][a], 6) for a in range(len(actions)))]
        for i, s in enumerate(states)
    ]
    learning_section = _learning(run, results.get("learning"), config)
    return [
        item_section(
            "3(i)",
            {
                **common,
                "policy": ", ".join(map(str, results.get("optimal_policy") or [])),
                "shaped_policy": ", ".join(map(str, results.get("shaped_optimal_policy") or [])),
                "gap_difference": results.get("action_gap_max_difference"),
                "tolerance": tolerance,
                "invariant": bool(results.get("policy_invariant")),
            },
            [verification, values_table],
        ),
        item_section(
            "3(ii)",
            {
                "value_error": results.get("value_identity_max_error"),
                "tolerance": tolerance,
                "value_holds": bool(results.get("value_identity_holds")),
                "vstar_zero": results.get("vstar_potential_zero_value"),
                "shaped_max": results.get("shaped_value_max_abs"),
                "learning": learning,
                "runs": number(config.get("runs")),
                "steps": number(config.get("steps")),
                "epsilon": config.get("epsilon"),
                "plain_fails": bool(plain and plain["settled_n"] == 0),
                "vstar_slower": vstar_slower,
            },
            [values_table, *learning_section],
        ),
        item_section(
            "3(iii)",
            {
                **common,
                "riverswim": case,
                "S": len(states),
                "table": _markdown_table(["s", *(f"R'(s, {a})" for a in actions)], answer_rows),
                "r_right_S": number(shaped[-1][1], 4) if case else MISSING,
                **(_ranges(shaped) if case else {}),
                "max_difference": max_difference,
            },
            [rewards_table, *run.figures(("rewards.png", "R and R' for each action, by state"))],
        ),
    ]


def _verification(run: RunFiles, results: dict[str, Any]) -> tuple[Table, Table | None]:
    tolerance = number(results.get("tolerance"), 3)
    checks = [
        [
            "optimal policies of M and M' coincide",
            "max action-gap difference",
            number(results.get("action_gap_max_difference"), 3),
            tolerance,
            verdict(results.get("policy_invariant")),
        ],
        [
            "V*_M' = V*_M − Φ",
            "max error",
            number(results.get("value_identity_max_error"), 3),
            tolerance,
            verdict(results.get("value_identity_holds")),
        ],
    ]
    if results.get("vstar_potential_zero_value") is not None:
        checks.append(
            [
                "Φ = V*_M gives V*_M' = 0",
                "max |V*_M'|",
                number(results.get("shaped_value_max_abs"), 3),
                tolerance,
                verdict(results.get("vstar_potential_zero_value")),
            ]
        )
    verification = make_table(
        "The identities of potential-based shaping, checked on the exact solutions of M and M'",
        ["claim", "measure", "measured", "tolerance", "verdict"],
        checks,
        source_of(run),
        "ttnnt",
    )
    value_rows = [
        [
            cell_text(v.get("state")),
            number(v.get("phi"), 6),
            number(v.get("v_star"), 6),
            number(v.get("shaped_v_star"), 6),
            number(v.get("v_star_minus_phi"), 6),
            str(v.get("optimal_actions", MISSING)),
            str(v.get("shaped_optimal_actions", MISSING)),
        ]
        for v in run.csv("values.csv", VALUE_COLUMNS)
    ]
    values_table = make_table(
        "Optimal values and optimal actions of M and M' by state",
        ["s", "Φ(s)", "V*_M(s)", "V*_M'(s)", "V*_M(s) − Φ(s)", "π*_M(s)", "π*_M'(s)"],
        value_rows,
        run.rel("values.csv"),
        "nnnnntt",
    )
    return verification, values_table if value_rows else None


def _learning(run: RunFiles, learning: Any, config: dict[str, Any]) -> list[Any]:
    if not isinstance(learning, dict):
        return []
    rows = []
    for st in learning.get("settings") or []:
        rows.append(
            [
                str(st.get("name", MISSING)).replace("Phi", "Φ"),
                f"{number(st.get('settled_runs'))}/{number(st.get('runs'))}",
                _never(st.get("median_settled_step")),
                _never(st.get("median_first_optimal_step")),
                number(st.get("final_policy_diff_mean"), 3),
                number(st.get("final_v_error_mean"), 4),
            ]
        )
    header = ["setting", "settled runs", "median settle step (settled runs)"]
    header += ["median first optimal step", "final PolicyDiff (mean)", "final ‖V* − Vₜ‖∞ (mean)"]
    caption = (
        f"Q-learning on M' with each potential: {number(config.get('runs'))} runs × "
        f"{number(config.get('steps'))} steps, ε = {number(config.get('epsilon'))}"
    )
    return [
        make_table(caption, header, rows, source_of(run, "learning.settings")),
        quoted(run, learning.get("step_size"), "learning.step_size"),
        quoted(run, learning.get("band"), "learning.band"),
        *run.figures(("learning.png", "PolicyDiff and value error of Q-learning against steps")),
    ]


def _never(value: Any) -> str:
    return "never" if value is None else number(value)
