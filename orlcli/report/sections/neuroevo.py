"""Part 1.2 of the assignment, CMA-ES neuroevolution on CartPole: items 1.2.1 and 1.2.2.

1.2.1's answer shows the network as installed (read with ``ast``, without importing
torch); 1.2.2's answer quotes the run's times to solve, test lengths and tests, and
explains them; the evidence is the per-architecture table, the tests, the figures
and the best policy animated.
"""

from __future__ import annotations

import ast
from typing import Any

from orlcli.report.model import MISSING, Block, Code, Section, interval, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import (
    cell_text,
    ci_text,
    item_section,
    make_section,
    make_table,
    policy_media,
    quoted,
    source_of,
)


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


def _architecture_values(a: dict[str, Any], trials: list[dict[str, str]]) -> dict[str, Any]:
    """The numbers of one architecture that the answer to 1.2.2 quotes."""
    name = str(a.get("architecture"))
    mine = [t for t in trials if t.get("architecture") == name]
    solved = [float(t["evaluations"]) for t in mine if t.get("solved") == "true"]
    evaluations = a.get("evaluations_mean") or {}
    median = a.get("evaluations_median") or {}
    test = a.get("test_mean_steps") or {}
    trials_n, solved_n = a.get("trials") or 0, a.get("solved") or 0
    return {
        "label": "biases" if a.get("bias") else "no biases",
        "weights": number(a.get("parameters")),
        "popsize": number(mine[0].get("popsize")) if mine else "n/a",
        "solved": number(solved_n),
        "trials": number(trials_n),
        "unsolved": number(trials_n - solved_n) if trials_n - solved_n else "",
        "eval_mean": number(evaluations.get("estimate")),
        "eval_mean_ci": interval(evaluations.get("low"), evaluations.get("high")),
        "eval_median": number(median.get("estimate")),
        "eval_median_ci": interval(median.get("low"), median.get("high")),
        "eval_min": number(min(solved)) if solved else "n/a",
        "eval_max": number(max(solved)) if solved else "n/a",
        "test_mean": number(test.get("estimate")),
        "test_mean_ci": interval(test.get("low"), test.get("high")),
        "frac_500": number(a.get("test_frac_500"), 3),
        "mirror": _percent(a.get("mirror_agreement")),
    }


#: The columns of trials.csv that the report reads (``orlcli.experiments.neuroevo.TrialRow``).
TRIAL_COLUMNS = (
    "architecture",
    "trial",
    "solved",
    "evaluations",
    "generations",
    "popsize",
    "stop_reason",
    "test_mean_steps",
    "test_median_steps",
    "test_min_steps",
    "test_max_steps",
)


def _percent(value: Any) -> str:
    return f"{100 * value:.0f}%" if isinstance(value, (int, float)) else "n/a"


def _answer_values(run: RunFiles, architectures: list[dict[str, Any]]) -> dict[str, Any]:
    trials = run.csv("trials.csv", TRIAL_COLUMNS)
    archs = [_architecture_values(a, trials) for a in architectures]
    by_bias = {bool(a.get("bias")): v for a, v in zip(architectures, archs, strict=True)}
    comparison = run.results.get("comparison") or {}
    evaluations = comparison.get("evaluations") or {}
    test = comparison.get("test_steps") or {}
    level = 0.05
    median_bias, median_nobias = evaluations.get("median_bias"), evaluations.get("median_nobias")
    p_eval, p_test = evaluations.get("p_value"), test.get("p_value")
    faster = (
        isinstance(p_eval, float)
        and p_eval < level
        and isinstance(median_bias, (int, float))
        and isinstance(median_nobias, (int, float))
        and median_nobias < median_bias
    )
    ratio = ""
    if faster and median_nobias and median_bias != float("inf"):
        ratio = number(median_bias / median_nobias, 2)
    none = {"mirror": "n/a"}
    return {
        "archs": archs,
        "budget": number(run.config.get("budget")),
        "test_episodes": number(run.config.get("test_episodes")),
        "nobias_faster": faster,
        "median_bias_all": number(median_bias),
        "median_nobias_all": number(median_nobias),
        "u_eval": number(evaluations.get("u_bias")),
        "p_eval": number(p_eval, 3),
        "ratio": ratio,
        "test_differ": isinstance(p_test, float) and p_test < level,
        "p_test": number(p_test, 3),
        "mirror_bias": by_bias.get(True, none)["mirror"],
        "mirror_nobias": by_bias.get(False, none)["mirror"],
    }


def neuroevo(run: RunFiles) -> list[Section]:
    results = run.results
    architectures = [
        a for a in (results.get("by_architecture") or {}).values() if isinstance(a, dict)
    ]
    weights = " and ".join(
        f"{number(a.get('parameters'))} weights {'with' if a.get('bias') else 'without'} biases"
        for a in architectures
    )
    rows = []
    methods = {}
    for a in architectures:
        rows.append(
            [
                str(a.get("architecture")),
                number(a.get("parameters")),
                f"{number(a.get('solved'))}/{number(a.get('trials'))}",
                ci_text(a.get("evaluations_mean")),
                ci_text(a.get("evaluations_median")),
                ci_text(a.get("test_mean_steps")),
                ci_text(a.get("test_median_steps")),
                number(a.get("test_frac_500"), 3),
                number(a.get("mirror_agreement"), 3),
            ]
        )
        for key in ("evaluations_mean", "evaluations_median", "test_mean_steps"):
            if isinstance(a.get(key), dict):
                methods[key] = a[key].get("method")
    caption = (
        "Per architecture, over the solved trials, 95% confidence intervals in brackets "
        f"(mean evaluations: {methods.get('evaluations_mean', MISSING)}; medians: "
        f"{methods.get('evaluations_median', MISSING)}; mean test steps: "
        f"{methods.get('test_mean_steps', MISSING)})"
    )
    header = ["architecture", "weights", "solved", "mean evaluations (solved)"]
    header += ["median evaluations (solved)", "mean test steps", "median test steps"]
    header += ["test episodes at 500", "mirror agreement"]
    notes = [
        quoted(run, a.get("note"), f"by_architecture.{a.get('architecture')}.note")
        for a in architectures
    ]
    per_architecture = make_table(caption, header, rows, source_of(run, "by_architecture"))
    sections = [
        item_section(
            "1.2.1",
            {"weights": weights or "no recorded architecture"},
            [per_architecture],
            answer_blocks=tuple(network_source()),
        )
    ]
    evidence: list[Block | None] = [per_architecture, *notes]
    comparison = results.get("comparison")
    if isinstance(comparison, dict):
        named = [(key, v) for key, v in comparison.items() if isinstance(v, dict)]
        rows = [
            [
                str(test.get("quantity", MISSING)),
                number(test.get("n_bias")),
                number(test.get("n_nobias")),
                number(test.get("median_bias")),
                number(test.get("median_nobias")),
                number(test.get("u_bias")),
                number(test.get("p_value"), 3),
            ]
            for _, test in named
        ]
        header = ["quantity", "n bias", "n no bias", "median bias", "median no bias"]
        header += ["U (bias)", "p"]
        evidence.append(
            make_table(
                "Two-sided Mann–Whitney U tests between the architectures (evaluations: all "
                "trials, an unsolved trial ranked as the slowest; test steps: one value per "
                "solution)",
                header,
                rows,
                source_of(run, "comparison"),
            )
        )
        evidence += [quoted(run, v.get("note"), f"comparison.{key}.note") for key, v in named]
        evidence.append(quoted(run, comparison.get("reading"), "comparison.reading"))
    evidence += run.figures(
        ("curves.png", "Learning curves: best episode length so far against evaluations"),
        ("distributions.png", "Evaluations to solve, and test episode lengths of the solutions"),
    )
    media = policy_media(run)
    evidence.append(media)
    sections.append(item_section("1.2.2", _answer_values(run, architectures), evidence))
    trials = run.csv("trials.csv", TRIAL_COLUMNS)
    if trials:
        columns = ["architecture", "trial", "solved", "evaluations", "generations", "stop_reason"]
        columns += ["test_mean_steps", "test_median_steps", "test_min_steps", "test_max_steps"]
        header = ["architecture", "trial", "solved", "evaluations", "generations", "stop"]
        header += ["test mean", "test median", "test min", "test max"]
        rows = [[cell_text(t.get(c)) for c in columns] for t in trials]
        sections.append(
            make_section(
                "Every trial",
                make_table(
                    "Every trial: its budget use and its solution's test episode lengths",
                    header,
                    rows,
                    run.rel("trials.csv"),
                    "tntnntnnnn",
                ),
            )
        )
    return sections
