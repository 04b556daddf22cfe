"""One section builder per command: what its run measured, as tables, quotes and figures.

A builder takes the ``RunFiles`` of one command's directory and returns its
subsections. Every number comes from that directory's ``summary.json`` or CSVs;
the text a builder adds is labels and captions, and sentences the engines wrote
are quoted as ``Quote`` with the key they were read from. A builder never
answers a question of the assignment beyond what the run measured.
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from typing import Any

from orlcli.report.model import (
    MISSING,
    Block,
    Code,
    Quote,
    Section,
    Table,
    Text,
    estimate,
    interval,
    number,
    verdict,
)
from orlcli.report.reader import SUMMARY, RunFiles, anchor, command_line

#: The heading of each command's report when it ran on its own.
TITLES = {
    "assignment": "the whole assignment",
    "gauss": "Facts about Gaussians",
    "neuroevo": "CMA-ES neuroevolution on CartPole",
    "riverswim": "Certainty-equivalence learning on RiverSwim",
    "shape": "Potential-based reward shaping",
    "doublepole": "Double-pole balancing (the paper's Table 1 and Figure 1)",
    "landscape": "The double-pole fitness landscape (the paper's Figure 2)",
    "paper": "Heidrich-Meisner & Igel (2008), Table 1 and Figures 1 and 2",
}


def title_of(command: str) -> str:
    return TITLES.get(command, "run report")


def part_title(name: str) -> str:
    """The assignment's heading of part ``name``, or the name of an unknown part."""
    from orlcli.experiments.assignment import PARTS

    return next((part.title for part in PARTS if part.name == name), name)


def _section(title: str, *blocks: Block | None) -> Section:
    return Section(anchor(title), title, tuple(b for b in blocks if b is not None))


def _table(
    caption: str, header: list[str], rows: list[list[str]], source: str, kinds: str = ""
) -> Table:
    """A table; ``kinds`` has a letter per column, ``t`` for text (left) and ``n`` for numbers.

    By default the first column is text and the others numbers.
    """
    kinds = kinds or "t" + "n" * (len(header) - 1)
    numeric = tuple(kind == "n" for kind in kinds)
    return Table(caption, tuple(header), tuple(tuple(r) for r in rows), numeric, source)


def _source(run: RunFiles, key: str = "") -> str:
    return f"{run.rel(SUMMARY)}: results{'.' + key if key else ''}"


def _quote(run: RunFiles, text: Any, key: str) -> Quote | None:
    return Quote(text, _source(run, key)) if isinstance(text, str) and text else None


# ----------------------------------------------------------------------------- part 1.1


def gauss(run: RunFiles) -> list[Section]:
    results = run.results
    claims = results.get("claims") or []
    passed = sum(1 for c in claims if c.get("passed"))
    rows = [
        [
            c["statement"],
            number(c["theory"], 6),
            number(c["observed"], 6),
            number(c["tolerance"], 3),
            verdict(c["passed"]),
        ]
        for c in claims
    ]
    claims_table = _table(
        "Each claim: the theoretical value, the value observed by the run, the tolerance "
        "and the verdict (|observed - theory| <= tolerance)",
        ["claim", "theory", "observed", "tolerance", "verdict"],
        rows,
        _source(run, "claims"),
        "tnnnt",
    )
    summary = Text(f"{passed} of {len(claims)} claims hold within their tolerance.")
    rule = _quote(run, results.get("tolerance_rule"), "tolerance_rule")
    bound = results.get("false_alarm_bound")
    alarm = None
    if bound is not None:
        alarm = Text(f"Chance that a true claim fails its check (bound): {number(bound, 3)}.")
    ranks = [
        [number(r["m"]), number(r["rank"]), number(r["min_m_n"])]
        for r in results.get("rank_by_m") or []
    ]
    rank_table = _table(
        "Rank of the scatter matrix sum_i x_i x_i^T of m vectors in R^n, "
        f"n = {number(results.get('dim'))}",
        ["m", "rank", "min(m, n)"],
        ranks,
        _source(run, "rank_by_m"),
        "nnn",
    )
    figures = run.figures(
        ("likelihood.png", "The likelihood of one observation a under N(0, sigma^2)"),
        ("projections.png", "Projections of z and z_w on a random unit vector u"),
        ("covariance_zw.png", "Empirical and theoretical covariance of z_w"),
        ("rank.png", "Rank of the scatter matrix against m"),
    )
    return [
        _section("Claims", summary, claims_table, rule, alarm),
        _section("Rank of sums of outer products", rank_table),
        _section("Figures", *figures),
    ]


# ----------------------------------------------------------------------------- part 1.2


def network_source() -> list[Code]:
    """The network's definition as installed: the layout constants and ``MLPPolicy``.

    Read as text with ``ast`` (the module imports torch; reading it does not).
    """
    import importlib.util
    from pathlib import Path

    excerpts = []
    for module, names in (
        ("orlcli.policies.layout", ("INPUTS", "HIDDEN", "OUTPUTS", "n_params")),
        ("orlcli.policies.mlp", ("MLPPolicy",)),
    ):
        spec = importlib.util.find_spec(module)
        if spec is None or spec.origin is None:
            continue
        path = Path(spec.origin)
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        spans = []
        for node in ast.parse(text).body:
            targets = [getattr(t, "id", None) for t in getattr(node, "targets", [])]
            name = getattr(node, "name", None)
            if name in names or any(t in names for t in targets):
                start = min([node.lineno, *(d.lineno for d in getattr(node, "decorator_list", []))])
                spans.append((start, _definition_end(node)))
        if not spans:
            continue
        shown: list[tuple[int, int]] = []
        for start, end in spans:  # adjacent definitions read as one excerpt
            if shown and start == shown[-1][1] + 1:
                shown[-1] = (shown[-1][0], end)
            else:
                shown.append((start, end))
        body = "\n\n".join("\n".join(lines[s - 1 : e]) for s, e in shown)
        where = ", ".join(f"{s}-{e}" for s, e in shown)
        relative = "/".join(module.split(".")) + ".py"
        excerpts.append(Code(body, f"{relative}, lines {where}, read from the installed package"))
    return excerpts


def _definition_end(node: ast.stmt) -> int:
    """The last line of a definition; for a class, of its ``forward`` method if it has one.

    A network's definition is its layers and its forward pass; the helpers after
    ``forward`` (loading and saving weights) are not part of it.
    """
    if isinstance(node, ast.ClassDef):
        for item in node.body:
            if isinstance(item, ast.FunctionDef) and item.name == "forward":
                return item.end_lineno or item.lineno
    return node.end_lineno or node.lineno


def _ci(value: dict[str, Any] | None) -> str:
    if not isinstance(value, dict):
        return MISSING
    return estimate(value.get("estimate"), value.get("low"), value.get("high"))


def neuroevo(run: RunFiles) -> list[Section]:
    results = run.results
    architectures = list((results.get("by_architecture") or {}).values())
    sections = []
    weights = [f"{a['architecture']}: {number(a.get('parameters'))} weights" for a in architectures]
    sections.append(
        _section(
            "The network",
            Text(
                "The 4-5-1 tanh network trained by CMA-ES, as defined in the installed package"
                + (f" ({'; '.join(weights)})." if weights else ".")
            ),
            *network_source(),
        )
    )
    rows = []
    methods = {}
    for a in architectures:
        rows.append(
            [
                a["architecture"],
                number(a.get("parameters")),
                f"{number(a.get('solved'))}/{number(a.get('trials'))}",
                _ci(a.get("evaluations_mean")),
                _ci(a.get("evaluations_median")),
                _ci(a.get("test_mean_steps")),
                _ci(a.get("test_median_steps")),
                number(a.get("test_frac_500"), 3),
            ]
        )
        for key in ("evaluations_mean", "evaluations_median", "test_mean_steps"):
            if isinstance(a.get(key), dict):
                methods[key] = a[key].get("method")
    caption = (
        "Per architecture, 95% confidence intervals in brackets (evaluations mean: "
        f"{methods.get('evaluations_mean', MISSING)}; medians: "
        f"{methods.get('evaluations_median', MISSING)}; test mean: "
        f"{methods.get('test_mean_steps', MISSING)})"
    )
    header = ["architecture", "weights", "solved", "evaluations mean", "evaluations median"]
    header += ["test steps mean", "test steps median", "test episodes at 500"]
    notes = [
        _quote(run, a.get("note"), f"by_architecture.{a['architecture']}.note")
        for a in architectures
    ]
    test_episodes = run.config.get("test_episodes")
    sections.append(
        _section(
            "Per architecture",
            _table(caption, header, rows, _source(run, "by_architecture")),
            Text(
                f"Each solution is tested on {number(test_episodes)} episodes from random "
                "starts; test steps are per solution means, summarised over the solved trials."
            )
            if test_episodes is not None
            else None,
            *notes,
        )
    )
    comparison = results.get("comparison")
    if isinstance(comparison, dict):
        named = [(key, v) for key, v in comparison.items() if isinstance(v, dict)]
        tests = [v for _, v in named]
        rows = [
            [
                t.get("quantity", MISSING),
                number(t.get("n_bias")),
                number(t.get("n_nobias")),
                number(t.get("median_bias")),
                number(t.get("median_nobias")),
                number(t.get("u_bias")),
                number(t.get("p_value"), 3),
            ]
            for t in tests
        ]
        header = ["quantity", "n bias", "n no bias", "median bias", "median no bias"]
        header += ["U (bias)", "p"]
        sections.append(
            _section(
                "Mann-Whitney tests",
                _table(
                    "Two-sided Mann-Whitney U tests between the architectures",
                    header,
                    rows,
                    _source(run, "comparison"),
                ),
                *(_quote(run, t.get("note"), f"comparison.{key}.note") for key, t in named),
                _quote(run, comparison.get("reading"), "comparison.reading"),
            )
        )
    trials = run.csv("trials.csv")
    if trials:
        columns = ["architecture", "trial", "solved", "evaluations", "generations", "stop_reason"]
        columns += ["test_mean_steps", "test_median_steps", "test_min_steps", "test_max_steps"]
        header = ["architecture", "trial", "solved", "evaluations", "generations", "stop"]
        header += ["test mean", "test median", "test min", "test max"]
        rows = [[_cell(t.get(c)) for c in columns] for t in trials]
        sections.append(
            _section(
                "Trials",
                _table(
                    "Every trial: its budget use and its solution's test episode lengths",
                    header,
                    rows,
                    run.rel("trials.csv"),
                    "tntnntnnnn",
                ),
            )
        )
    figures = run.figures(
        ("curves.png", "Learning curves: best episode length so far against evaluations"),
        ("distributions.png", "Evaluations to solve, and test episode lengths of the solutions"),
    )
    sections.append(_section("Figures", *figures))
    sections += _policy_animation(run)
    return sections


def _cell(value: str | None) -> str:
    """A CSV cell as table text (``true``/``false`` as yes/no)."""
    if value in ("true", "false"):
        return "yes" if value == "true" else "no"
    return number(value)


# ----------------------------------------------------------------------------- part 2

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
    q_table = _table(
        f"Q* of {number(results.get('states'))}-state RiverSwim, gamma = "
        f"{number(config.get('gamma'))} ({results.get('state_numbering', '')})",
        ["state", "Q*(s, left)", "Q*(s, right)", "V*(s)", "pi*(s)"],
        rows,
        _source(run, "q_star"),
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
        _section(
            "Q* and the optimal policy",
            q_table,
            _quote(run, solver.get("method"), "solver.method"),
            solve,
        )
    ]
    sections.append(
        _section(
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
    final_table = _table(
        f"At T = {number(config.get('horizon'))}: means over {number(config.get('runs'))} runs "
        "with 95% t-intervals; settle time = first t after which the greedy policy stays optimal",
        header,
        rows,
        _source(run, "variants"),
    )
    sections.append(_section("Final values", final_table))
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
        table = _table(
            f"Part (iii): {b} against {a} at level {number(comparison.get('level'))}",
            header,
            rows,
            _source(run, "comparison"),
            "tnnnnntt",
        )
        statements = [
            _quote(run, r.get("statement"), f"comparison.rows[{i}].statement")
            for i, r in enumerate(comparison.get("rows") or [])
        ]
        notes = [
            _quote(run, r.get("note"), f"comparison.rows[{i}].note")
            for i, r in enumerate(comparison.get("rows") or [])
        ]
        sections.append(
            _section(
                f"Part (iii): {b} against {a}",
                table,
                *statements,
                *notes,
                _quote(run, comparison.get("statement"), "comparison.statement"),
            )
        )
    return sections


def _mean_of(stats: Any) -> str:
    if not isinstance(stats, dict):
        return MISSING
    if "mean" in stats:
        return number(stats["mean"])
    return number(stats.get("settled_mean"))


# ----------------------------------------------------------------------------- part 3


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
    rewards_table = _table(
        f"R and R'(s, a) = R(s, a) + sum_s' P(s'|s, a) (gamma Phi(s') - Phi(s)) of {source}, "
        f"gamma = {number(results.get('gamma'))}, Phi(s) = {results.get('phi_expression')}",
        header,
        rows,
        _source(run, "reward, shaped_reward"),
        "".join("t" if h == "name" else "n" for h in header),
    )
    sections = [
        _section(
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
    verification = _table(
        "The identities of potential-based shaping, checked on the exact solutions of M and M'",
        ["claim", "measure", "measured", "tolerance", "verdict"],
        checks,
        _source(run),
        "ttnnt",
    )
    values = run.csv("values.csv")
    value_rows = [
        [
            _cell(v.get("state")),
            number(v.get("phi"), 6),
            number(v.get("v_star"), 6),
            number(v.get("shaped_v_star"), 6),
            number(v.get("v_star_minus_phi"), 6),
            v.get("optimal_actions", MISSING),
            v.get("shaped_optimal_actions", MISSING),
        ]
        for v in values
    ]
    values_table = _table(
        "Optimal values and optimal actions of M and M' by state",
        ["s", "Phi(s)", "V*_M(s)", "V*_M'(s)", "V*_M(s) - Phi(s)", "pi*_M(s)", "pi*_M'(s)"],
        value_rows,
        run.rel("values.csv"),
        "nnnnntt",
    )
    holds = results.get("identities_hold")
    sections.append(
        _section(
            "Verification",
            Text(f"All identities hold: {number(holds)}." if holds is not None else MISSING),
            verification,
            _quote(run, results.get("tolerance_rule"), "tolerance_rule"),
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
    return _section(
        "Learning with and without shaping",
        _table(caption, header, rows, _source(run, "learning.settings")),
        _quote(run, learning.get("step_size"), "learning.step_size"),
        _quote(run, learning.get("band"), "learning.band"),
        *run.figures(("learning.png", "PolicyDiff and value error of Q-learning against steps")),
    )


def _never(value: Any) -> str:
    return "never" if value is None else number(value)


# ----------------------------------------------------------------------------- the paper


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
    table1 = _table(
        "Table 1: successes per setting beside the paper's counts",
        header,
        rows,
        _source(run, "settings"),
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
    comparisons = _table(
        "CMA-ES against the other optimizers (chi-square and Fisher exact tests)",
        header,
        rows,
        _source(run, "comparisons"),
        "tnnnnnnnt",
    )
    totals = results.get("totals") or {}
    total = Text(
        "Totals: "
        + ", ".join(f"{key.replace('_', ' ')} {number(value)}" for key, value in totals.items())
        + "."
    )
    return [
        _section("Table 1", table1, total if totals else None),
        _section("Comparisons", comparisons if rows else None),
        _section("Figures", *run.figures(("figure1.png", "Figure 1: learning curves"))),
        *_policy_animation(run),
    ]


def _policy_animation(run: RunFiles) -> list[Section]:
    """The run's best policy, animated (HTML plays it; the PDF shows its filmstrip)."""
    caption = "The best policy of the run, animated"
    if run.has("best_policy.txt"):
        caption = (run.path / "best_policy.txt").read_text(encoding="utf-8").strip()
    media = run.media("best_policy.gif", caption, still="best_policy_filmstrip.png")
    return [] if media is None else [_section("The best policy, animated", media)]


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
        _section(
            "Slices",
            Text(f"Centre ({centre}): ({', '.join(number(c, 6) for c in center)})."),
            _table("Steps balanced on each 2-D slice", header, rows, _source(run, "slices")),
        ),
        _section("Figures", *run.figures(("landscape.png", "Figure 2: the fitness landscape"))),
    ]


# ----------------------------------------------------------------------------- orl paper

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
    return _table(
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
    cases = _table(
        "Each case on our counts (chi2: Pearson's, without continuity correction)",
        ["case", "test", "chi2", "p", "verdict", "reading"],
        rows,
        _source(run, f"{key}.cases"),
        "ttnntt",
    )
    return _section(
        f"Statement {number(statement.get('number'))}",
        _quote(run, statement.get("claim"), f"{key}.claim"),
        _quote(run, statement.get("reading"), f"{key}.reading"),
        cases,
    )


def paper(run: RunFiles) -> list[Section]:
    results = run.results
    commands = results.get("commands") or {}
    lines = [command_line(["orl", *words]) for words in commands.values()]
    shell = "\n".join(f"$ {line}" for line in lines if line)
    what = _section(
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
            source = _source(run, "table1.settings")
            rows.append(_section(f"Table 1: {heading}", _against_paper(mine, optimizer, source)))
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
    not_reproduced = _table(
        "Where the paper is not reproduced: ours against the paper's count, p < .05",
        ["setting", "ours", "rate [Wilson 95% CI]", "paper", "paper rate", "Fisher p"],
        differing,
        _source(run, "table1.settings"),
    )
    fig1d_results = results.get("fig1d") or {}
    near = (fig1d_results.get("settings") or [{}])[0]
    fig1d = _section(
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
    figure2 = _section(
        "Figure 2: the fitness landscape around theta*",
        _table(
            "Steps balanced on each slice, the other four coordinates at theta*",
            ["slice", "cells", "cells at 1000", "median steps", "largest plateau"]
            + ["neighbours that differ"],
            slices,
            _source(run, "landscape.slices"),
            "tnnntn",
        ),
        *run.figures(("figure2.png", "Figure 2: steps balanced on two slices through theta*")),
    )
    return [
        what,
        *rows,
        _section("Table 1 against the paper", summary, not_reproduced if differing else None),
        _section(
            "Figure 1: median best steps against episodes",
            *run.figures(("figure1.png", "Figure 1a-c: CMA-ES, random search, eNAC (alpha 0.1)")),
        ),
        fig1d,
        checked,
        figure2,
    ]


# ----------------------------------------------------------------------------- any command


def generic(run: RunFiles) -> list[Section]:
    """A command without a builder: its scalar results and each CSV's size."""
    scalars = [
        [key, number(value)]
        for key, value in run.results.items()
        if value is None or isinstance(value, (bool, int, float, str))
    ]
    files = [
        [name, number(len(run.csv(name)))]
        for name in run.summary.get("files") or []
        if name.endswith(".csv") and run.has(name)
    ]
    return [
        _section(
            "Results",
            _table("Scalar results", ["result", "value"], scalars, _source(run))
            if scalars
            else None,
            _table("Tables written", ["file", "rows"], files, run.rel(SUMMARY)) if files else None,
        )
    ]


def settings(run: RunFiles) -> Section:
    """The resolved options of the run (summary.json's ``config``), short values only."""
    rows = []
    for key, value in run.config.items():
        if (
            isinstance(value, list)
            and len(value) <= 12
            and all(v is None or isinstance(v, (bool, int, float, str)) for v in value)
        ):
            rows.append([key, ", ".join(number(v, 6) for v in value) or "(none)"])
        elif value is None or isinstance(value, (bool, int, float, str)):
            rows.append([key, number(value, 6)])
    return _section(
        "Settings",
        _table(
            "Every option as the run resolved it",
            ["option", "value"],
            rows,
            f"{run.rel(SUMMARY)}: config",
            "tt",
        ),
    )


BUILDERS: dict[str, Callable[[RunFiles], list[Section]]] = {
    "gauss": gauss,
    "neuroevo": neuroevo,
    "riverswim": riverswim,
    "shape": shape,
    "doublepole": doublepole,
    "landscape": landscape,
    "paper": paper,
}
