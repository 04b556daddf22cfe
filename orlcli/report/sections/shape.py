"""Part 3 of the assignment: potential-based reward shaping."""

from __future__ import annotations

from typing import Any

from orlcli.report.model import MISSING, Section, Text, number, verdict
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import cell_text, make_section, make_table, quoted, source_of


def shape(run: RunFiles) -> list[Section]:
    results, config = run.results, run.config
    actions = results.get("actions") or []
    states = results.get("states") or []
    names = results.get("state_names")
    phi = results.get("phi") or []
    reward, shaped = results.get("reward") or [], results.get("shaped_reward") or []
    header = ["s", *(["name"] if names else []), "Phi(s)"]
    header += [f"R(s, {a})" for a in actions] + [f"R'(s, {a})" for a in actions]
    rows = []
    for i, s in enumerate(states):
        row = [number(s), *([names[i]] if names else []), number(phi[i], 6)]
        row += [number(reward[i][a], 6) for a in range(len(actions))]
        row += [number(shaped[i][a], 6) for a in range(len(actions))]
        rows.append(row)
    source = (
        f"{number(len(states))}-state RiverSwim"
        if results.get("mdp") == "riverswim"
        else (str(results.get("mdp")))
    )
    rewards_table = make_table(
        f"R and R'(s, a) = R(s, a) + sum_s' P(s'|s, a) (gamma Phi(s') - Phi(s)) of {source}, "
        f"gamma = {number(results.get('gamma'))}, Phi(s) = {results.get('phi_expression')}",
        header,
        rows,
        source_of(run, "reward, shaped_reward"),
        "".join("t" if h == "name" else "n" for h in header),
    )
    sections = [
        make_section(
            "R and R'",
            rewards_table,
            *run.figures(("rewards.png", "R and R' for each action, by state")),
        )
    ]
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
            "V*_M' = V*_M - Phi",
            "max error",
            number(results.get("value_identity_max_error"), 3),
            tolerance,
            verdict(results.get("value_identity_holds")),
        ],
    ]
    if results.get("vstar_potential_zero_value") is not None:
        checks.append(
            [
                "Phi = V*_M gives V*_M' = 0",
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
    values = run.csv("values.csv")
    value_rows = [
        [
            cell_text(v.get("state")),
            number(v.get("phi"), 6),
            number(v.get("v_star"), 6),
            number(v.get("shaped_v_star"), 6),
            number(v.get("v_star_minus_phi"), 6),
            v.get("optimal_actions", MISSING),
            v.get("shaped_optimal_actions", MISSING),
        ]
        for v in values
    ]
    values_table = make_table(
        "Optimal values and optimal actions of M and M' by state",
        ["s", "Phi(s)", "V*_M(s)", "V*_M'(s)", "V*_M(s) - Phi(s)", "pi*_M(s)", "pi*_M'(s)"],
        value_rows,
        run.rel("values.csv"),
        "nnnnntt",
    )
    holds = results.get("identities_hold")
    sections.append(
        make_section(
            "Verification",
            Text(f"All identities hold: {number(holds)}." if holds is not None else MISSING),
            verification,
            quoted(run, results.get("tolerance_rule"), "tolerance_rule"),
            values_table if value_rows else None,
        )
    )
    learning = results.get("learning")
    if isinstance(learning, dict):
        sections.append(_shape_learning(run, learning, config))
    return sections


def _shape_learning(run: RunFiles, learning: dict[str, Any], config: dict[str, Any]) -> Section:
    rows = []
    for st in learning.get("settings") or []:
        rows.append(
            [
                st.get("name", MISSING),
                f"{number(st.get('settled_runs'))}/{number(st.get('runs'))}",
                _never(st.get("median_settled_step")),
                _never(st.get("median_first_optimal_step")),
                number(st.get("final_policy_diff_mean"), 3),
                number(st.get("final_v_error_mean"), 4),
            ]
        )
    header = ["setting", "settled runs", "median settle step", "median first optimal step"]
    header += ["final PolicyDiff (mean)", "final ||V* - V_t|| (mean)"]
    caption = (
        f"Q-learning on M with each potential: {number(config.get('runs'))} runs x "
        f"{number(config.get('steps'))} steps, epsilon = {number(config.get('epsilon'))}"
    )
    return make_section(
        "Learning with and without shaping",
        make_table(caption, header, rows, source_of(run, "learning.settings")),
        quoted(run, learning.get("step_size"), "learning.step_size"),
        quoted(run, learning.get("band"), "learning.band"),
        *run.figures(("learning.png", "PolicyDiff and value error of Q-learning against steps")),
    )


def _never(value: Any) -> str:
    return "never" if value is None else number(value)
