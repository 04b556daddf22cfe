"""Part 1.2 of the assignment: CMA-ES neuroevolution on CartPole."""

from __future__ import annotations

import ast

from orlcli.report.model import MISSING, Code, Section, Text, number
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import (
    cell_text,
    ci_text,
    make_section,
    make_table,
    policy_animation,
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


def neuroevo(run: RunFiles) -> list[Section]:
    results = run.results
    architectures = list((results.get("by_architecture") or {}).values())
    sections = []
    weights = [f"{a['architecture']}: {number(a.get('parameters'))} weights" for a in architectures]
    sections.append(
        make_section(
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
                ci_text(a.get("evaluations_mean")),
                ci_text(a.get("evaluations_median")),
                ci_text(a.get("test_mean_steps")),
                ci_text(a.get("test_median_steps")),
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
        quoted(run, a.get("note"), f"by_architecture.{a['architecture']}.note")
        for a in architectures
    ]
    test_episodes = run.config.get("test_episodes")
    sections.append(
        make_section(
            "Per architecture",
            make_table(caption, header, rows, source_of(run, "by_architecture")),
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
            make_section(
                "Mann-Whitney tests",
                make_table(
                    "Two-sided Mann-Whitney U tests between the architectures",
                    header,
                    rows,
                    source_of(run, "comparison"),
                ),
                *(quoted(run, t.get("note"), f"comparison.{key}.note") for key, t in named),
                quoted(run, comparison.get("reading"), "comparison.reading"),
            )
        )
    trials = run.csv("trials.csv")
    if trials:
        columns = ["architecture", "trial", "solved", "evaluations", "generations", "stop_reason"]
        columns += ["test_mean_steps", "test_median_steps", "test_min_steps", "test_max_steps"]
        header = ["architecture", "trial", "solved", "evaluations", "generations", "stop"]
        header += ["test mean", "test median", "test min", "test max"]
        rows = [[cell_text(t.get(c)) for c in columns] for t in trials]
        sections.append(
            make_section(
                "Trials",
                make_table(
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
    sections.append(make_section("Figures", *figures))
    sections += policy_animation(run)
    return sections
