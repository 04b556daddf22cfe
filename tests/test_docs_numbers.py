"""Every result a docs page quotes is a committed run's, and the page names that run.

The committed runs are ``docs/assignment/run`` (``orl assignment --seed 2025``, one
sub-directory per part), ``docs/paper/run`` (``orl paper --seed 2008``) and the small
runs under ``docs/<page>/`` whose ``summary.json`` records the command that made them.

``QUOTES`` below is the explicit table: for each page, a piece of its text with ``{}``
where the numbers go, and for each ``{}`` the committed value and the format the page uses.
The test formats the committed values into the text and looks for the result in the page
(whitespace-normalised), so it fails when the page or the committed file changes a number.
It reads the numbers of ``results`` (and the CSVs), never the engines' sentences, so a
regenerated run with the same seed passes.
"""

from __future__ import annotations

import csv
import json
import re
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
ASSIGNMENT = "docs/assignment/run"
PAPER = "docs/paper/run"
#: The parts of the committed assignment run, by the assignment's numbering.
PARTS = {
    "1.1": "part1_1-gauss",
    "1.2": "part1_2-neuroevo",
    "2": "part2-riverswim",
    "3": "part3-shape",
}
#: The small runs committed beside a page: their ``summary.json`` records their command.
EXTRA = {
    "ne-seed-1": "docs/neuroevo/seed-1",
    "ne-seed-2": "docs/neuroevo/seed-2",
    "ne-seed-3": "docs/neuroevo/seed-3",
    "rs-runs-50": "docs/riverswim/runs-50",
    "shape-epsilon-1": "docs/shape/epsilon-1",
    "ls-ridge": "docs/landscape/ridge",
    "ls-1e-3": "docs/landscape/span-1e-3",
    "ls-1e-9": "docs/landscape/span-1e-9",
    "ls-3e-9": "docs/landscape/span-3e-9",
    "ls-1e-8": "docs/landscape/span-1e-8",
    "ls-1e-7": "docs/landscape/span-1e-7",
    "dp-cma-stop": "docs/doublepole/cma-stop",
    "dp-active-50": "docs/doublepole/active-50",
    "dp-active-stop-50": "docs/doublepole/active-stop-50",
}


def directory(run: str) -> str:
    if run == "assignment":
        return ASSIGNMENT
    if run == "paper":
        return PAPER
    if run in PARTS:
        return f"{ASSIGNMENT}/{PARTS[run]}"
    return EXTRA[run]


@dataclass(frozen=True)
class Committed:
    """One committed run's ``summary.json`` (``results``, ``config``) and its CSVs."""

    run: str
    summary: dict[str, Any]

    @property
    def results(self) -> dict[str, Any]:
        return self.summary["results"]

    def csv(self, name: str) -> list[dict[str, str]]:
        with open(ROOT / directory(self.run) / name, newline="") as handle:
            return list(csv.DictReader(handle))


@cache
def committed(run: str) -> Committed:
    return Committed(run, json.loads((ROOT / directory(run) / "summary.json").read_text()))


def names(run: str) -> list[str]:
    """What a page must state to name ``run``: its directory and the commands that made it."""
    top = committed("assignment").summary
    if run == "assignment" or run in PARTS:
        assert top["environment"]["argv"][:4] == ["orl", "assignment", "--seed", str(top["seed"])]
        stated = [f"orl assignment --seed {top['seed']}", ASSIGNMENT]
        if run in PARTS:
            arguments = top["config"]["part_arguments"][PARTS[run]]
            assert committed(run).summary["command"] == arguments[0]
            stated.append("orl " + shlex.join(a for a in arguments if a != "--quiet"))
        return stated
    summary = committed(run).summary
    argv = [a for a in summary["environment"]["argv"] if a not in ("--quiet", "--json")]
    if run == "paper":
        assert argv[:4] == ["orl", "paper", "--seed", str(summary["seed"])]
        return [shlex.join(argv[:4]), PAPER]
    assert argv[-2:] == ["--out", directory(run)], argv  # it was written where it is
    return [shlex.join(argv)]


# ----------------------------------------------------------------------------- the table

Format = str | Callable[[Any], str]


@dataclass(frozen=True)
class Value:
    """A committed value: ``get`` of the runs' files, shown with ``fmt``."""

    runs: tuple[str, ...]
    get: Callable[..., Any]
    fmt: Format = "{}"

    def render(self, files: dict[str, Committed]) -> str:
        value = self.get(*(files[r] for r in self.runs))
        return self.fmt(value) if callable(self.fmt) else self.fmt.format(value)


@dataclass(frozen=True)
class Quote:
    page: str
    text: str  # the page's text with "{}" for each value
    values: tuple[Value, ...]

    def render(self, files: dict[str, Committed]) -> str:
        return self.text.format(*(v.render(files) for v in self.values))

    @property
    def runs(self) -> set[str]:
        return {r for v in self.values for r in v.runs}


def dig(data: Any, path: str) -> Any:
    for key in path.split("."):
        data = data[int(key)] if isinstance(data, list) else data[key]
    return data


def J(run: str, path: str, fmt: Format = "{}") -> Value:
    """``results.<path>`` of the run's ``summary.json`` (list items by number)."""
    return Value((run,), lambda c: dig(c.results, path), fmt)


def D(runs: str | Sequence[str], get: Callable[..., Any], fmt: Format = "{}") -> Value:
    """A value derived from one or more runs (a count, a minimum, a ratio)."""
    return Value((runs,) if isinstance(runs, str) else tuple(runs), get, fmt)


def C(run: str, file: str, where: dict[str, str], column: str, fmt: Format = "{}") -> Value:
    """The cell ``column`` of the one row of the run's CSV ``file`` that matches ``where``."""

    def cell(c: Committed) -> float:
        (row,) = [r for r in c.csv(file) if all(r[k] == v for k, v in where.items())]
        return float(row[column])

    return Value((run,), cell, fmt)


def Q(page: str, text: str, *values: Value) -> Quote:
    assert text.count("{}") == len(values), text
    return Quote(page, text, values)


def sig(digits: int) -> Callable[[float], str]:
    """``digits`` significant digits, exponents as the pages write them (7.5e-5, not 7.5e-05)."""
    return lambda x: re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{x:.{digits}g}")


def step(x: float | None) -> str:
    return "never" if x is None else f"{x:g}"


WORDS = {1: "one", 2: "two", 3: "three", 4: "four"}


def word(n: int) -> str:
    return WORDS[n]


def only(values: Sequence[Any]) -> Any:
    """The value all of ``values`` share (a page states it once for all)."""
    assert len(set(values)) == 1, values
    return values[0]


# ----------------------------------------------------------------------------- neuroevo

NEUROEVO = ("1.2", "ne-seed-1", "ne-seed-2", "ne-seed-3")  # the committed run, then seeds 1-3
BA = "by_architecture"
ARCH = ("bias", "nobias")


def trials(c: Committed, bias: bool, solved: bool | None = None) -> list[dict[str, Any]]:
    return [
        t
        for t in c.results["trials"]
        if t["bias"] is bias and (solved is None or t["solved"] is solved)
    ]


def neuroevo_row(run: str, label: str) -> Quote:
    """A row of the page's table of the four runs."""
    interval = ("estimate", "low", "high")
    values = [J(run, f"{BA}.{a}.solved") for a in ARCH]
    values += [J(run, f"{BA}.{a}.evaluations_median.{k}", "{:g}") for a in ARCH for k in interval]
    values += [J(run, f"{BA}.{a}.test_mean_steps.{k}", "{:.0f}") for a in ARCH for k in interval]
    values += [J(run, f"{BA}.{a}.test_frac_500", "{:.2f}") for a in ARCH]
    values += [J(run, f"comparison.{q}.p_value", "{:#.2g}") for q in ("evaluations", "test_steps")]
    cells = (
        " | {} / {} | {} [{}, {}] | {} [{}, {}] | {} [{}, {}] | {} [{}, {}] | {} / {} | {}; {} |"
    )
    return Q("neuroevo.md", f"| {label}{cells}", D(run, lambda c: c.summary["seed"]), *values)


def ratio_of_medians(c: Committed) -> float:
    b = c.results[BA]
    return (
        b["bias"]["evaluations_median"]["estimate"] / b["nobias"]["evaluations_median"]["estimate"]
    )


def no_overlap(*cs: Committed) -> float:
    """The U of every run, when in every run it is n_bias * n_nobias (no sample overlaps)."""
    e = [c.results["comparison"]["evaluations"] for c in cs]
    assert all(x["u_bias"] == x["n_bias"] * x["n_nobias"] for x in e)
    return only([x["u_bias"] for x in e])


def count(cs: Sequence[Committed], bias: bool, solved: bool | None) -> int:
    return sum(len(trials(c, bias, solved)) for c in cs)


def solutions(cs: Sequence[Committed]) -> list[dict[str, Any]]:
    return [t for c in cs for t in c.results["trials"] if t["solved"]]


def stagnated(c: Committed) -> list[dict[str, Any]]:
    return [t for t in trials(c, True, False) if t["stop_reason"] == "pycma:tolstagnation"]


def fastest(c: Committed) -> dict[str, Any]:
    return min(trials(c, True, True), key=lambda t: t["evaluations"])


N1 = "1.2"
NEUROEVO_QUOTES = [
    Q(
        "neuroevo.md",
        "In the committed run, {} of {} with-bias trials and {} of {} bias-free trials solved",
        J(N1, f"{BA}.bias.solved"),
        J(N1, f"{BA}.bias.trials"),
        J(N1, f"{BA}.nobias.solved"),
        J(N1, f"{BA}.nobias.trials"),
    ),
    Q(
        "neuroevo.md",
        "| evaluations to solve, median over the solved trials [95% CI] | {} [{}, {}] ({} trials) "
        "| {} [{}, {}] ({} trials) |",
        *[
            J(N1, f"{BA}.{a}.evaluations_median.{k}", "{:g}")
            for a in ARCH
            for k in ("estimate", "low", "high", "n")
        ],
    ),
    Q(
        "neuroevo.md",
        "| evaluations to solve, mean over the solved trials [95% CI] | {} [{}, {}] "
        "| {} [{}, {}] |",
        *[J(N1, f"{BA}.bias.evaluations_mean.{k}", "{:.0f}") for k in ("estimate", "low", "high")],
        *[
            J(N1, f"{BA}.nobias.evaluations_mean.{k}", "{:.1f}")
            for k in ("estimate", "low", "high")
        ],
    ),
    Q(
        "neuroevo.md",
        "| evaluations to solve, median with unsolved trials ranked last | {} | {} |",
        J(N1, "comparison.evaluations.median_bias", "{:g}"),
        J(N1, "comparison.evaluations.median_nobias", "{:g}"),
    ),
    Q(
        "neuroevo.md",
        "| mean test length of a solution, mean over the solutions [95% CI] | {} [{}, {}] "
        "| {} [{}, {}] |",
        *[
            J(N1, f"{BA}.{a}.test_mean_steps.{k}", "{:.1f}")
            for a in ARCH
            for k in ("estimate", "low", "high")
        ],
    ),
    Q(
        "neuroevo.md",
        "| mean test length of a solution, median over the solutions | {} | {} |",
        J(N1, f"{BA}.bias.test_median_steps.estimate", "{:g}"),
        J(N1, f"{BA}.nobias.test_median_steps.estimate", "{:g}"),
    ),
    Q(
        "neuroevo.md",
        "| fraction of all test episodes that reached 500 | {} | {} |",
        J(N1, f"{BA}.bias.test_frac_500", "{:.2f}"),
        J(N1, f"{BA}.nobias.test_frac_500", "{:.2f}"),
    ),
    Q(
        "neuroevo.md",
        "| `mirror_agreement`, mean over the solutions | {} | {} |",
        J(N1, f"{BA}.bias.mirror_agreement", "{:.2f}"),
        J(N1, f"{BA}.nobias.mirror_agreement", "{:g}"),
    ),
    Q(
        "neuroevo.md",
        "give U = {}, p = {} for evaluations to solve (all {} trials each, unsolved ranked last) "
        "and U = {}, p = {} for the mean test length",
        J(N1, "comparison.evaluations.u_bias", "{:g}"),
        J(N1, "comparison.evaluations.p_value", "{:#.2g}"),
        D(N1, lambda c: only([c.results[BA][a]["trials"] for a in ARCH])),
        J(N1, "comparison.test_steps.u_bias", "{:g}"),
        J(N1, "comparison.test_steps.p_value", "{:#.2g}"),
    ),
    neuroevo_row(N1, "part 1.2, seed {}"),
    neuroevo_row("ne-seed-1", "seed {}"),
    neuroevo_row("ne-seed-2", "seed {}"),
    neuroevo_row("ne-seed-3", "seed {}"),
    Q(
        "neuroevo.md",
        "All {} bias-free trials of the four runs solved, and {} of the {} with-bias trials.",
        D(NEUROEVO, lambda *cs: only([count(cs, False, None), count(cs, False, True)])),
        D(NEUROEVO, lambda *cs: count(cs, True, True)),
        D(NEUROEVO, lambda *cs: count(cs, True, None)),
    ),
    Q(
        "neuroevo.md",
        "one (part 1.2, trial {}) used the whole budget of {} evaluations "
        "(`stop_reason` `budget`), and {} ({} with seed 2, {} with seed 3) stopped on "
        "`pycma:tolstagnation` after {} generations ({} evaluations)",
        D(N1, lambda c: only([t["trial"] for t in trials(c, True, False)])),
        D(N1, lambda c: only([t["evaluations"] for t in trials(c, True, False)])),
        D(NEUROEVO[1:], lambda *cs: sum(len(stagnated(c)) for c in cs), word),
        D("ne-seed-2", lambda c: len(stagnated(c)), word),
        D("ne-seed-3", lambda c: len(stagnated(c)), word),
        D(NEUROEVO[1:], lambda *cs: only([t["generations"] for c in cs for t in stagnated(c)])),
        D(NEUROEVO[1:], lambda *cs: only([t["evaluations"] for c in cs for t in stagnated(c)])),
    ),
    Q(
        "neuroevo.md",
        "The ratio of the medians over the solved trials is {} in the committed run ({} / {}), "
        "and {}, {} and {} with seeds 1, 2 and 3. The difference is significant in {} run",
        D(N1, ratio_of_medians, "{:.0f}"),
        J(N1, f"{BA}.bias.evaluations_median.estimate", "{:g}"),
        J(N1, f"{BA}.nobias.evaluations_median.estimate", "{:g}"),
        *[D(run, ratio_of_medians, "{:.0f}") for run in NEUROEVO[1:]],
        D(
            NEUROEVO,
            lambda *cs: all(c.results["comparison"]["evaluations"]["p_value"] < 0.05 for c in cs),
            lambda every: "every" if every else "NOT every",
        ),
    ),
    Q(
        "neuroevo.md",
        "(U = {} of {}: every with-bias trial",
        D(NEUROEVO, no_overlap, "{:g}"),
        D(NEUROEVO, lambda *cs: only([len(trials(c, True)) * len(trials(c, False)) for c in cs])),
    ),
    Q(
        "neuroevo.md",
        "In the committed run the fastest with-bias trial needed {} generations ({} evaluations), "
        "and the median over the solved trials is {} evaluations.",
        D(N1, lambda c: fastest(c)["generations"]),
        D(N1, lambda c: fastest(c)["evaluations"]),
        J(N1, f"{BA}.bias.evaluations_median.estimate", "{:g}"),
    ),
    Q(
        "neuroevo.md",
        "in the committed run {} of the {} bias-free trials solved in their first generation, "
        "and all {} within {} generations.",
        D(N1, lambda c: sum(t["generations"] == 1 for t in trials(c, False, True))),
        D(N1, lambda c: len(trials(c, False))),
        D(N1, lambda c: len(trials(c, False, True))),
        D(N1, lambda c: max(t["generations"] for t in trials(c, False, True))),
    ),
    Q(
        "neuroevo.md",
        "(`mirror_agreement` = {}, `mirror_steps` = `steps`). With biases, the two lengths agree "
        "on {} of test starts in the committed run and on {}, {} and {} with seeds 1, 2 and 3",
        D(
            NEUROEVO,
            lambda *cs: only([c.results[BA]["nobias"]["mirror_agreement"] for c in cs]),
            "{:g}",
        ),
        *[J(run, f"{BA}.bias.mirror_agreement", "{:.0%}") for run in NEUROEVO],
    ),
    Q(
        "neuroevo.md",
        "the fractions of test episodes that reached 500 are {}, {}, {} and {} without bias "
        "against {}, {}, {} and {} with bias",
        *[J(run, f"{BA}.nobias.test_frac_500", "{:.2f}") for run in NEUROEVO],
        *[J(run, f"{BA}.bias.test_frac_500", "{:.2f}") for run in NEUROEVO],
    ),
    Q(
        "neuroevo.md",
        "is significant in only {} of the four runs (p = {} with seed 3, against {}, {} and {})",
        D(
            NEUROEVO,
            lambda *cs: sum(c.results["comparison"]["test_steps"]["p_value"] < 0.05 for c in cs),
            word,
        ),
        *[
            J(run, "comparison.test_steps.p_value", "{:#.2g}")
            for run in ("ne-seed-3", "1.2", "ne-seed-1", "ne-seed-2")
        ],
    ),
    Q(
        "neuroevo.md",
        "nearly equal ({} with bias, {} without). With {}-{} solutions per architecture",
        J(N1, f"{BA}.bias.test_mean_steps.estimate", "{:.1f}"),
        J(N1, f"{BA}.nobias.test_mean_steps.estimate", "{:.1f}"),
        D(NEUROEVO, lambda *cs: min(c.results[BA][a]["solved"] for c in cs for a in ARCH)),
        D(NEUROEVO, lambda *cs: max(c.results[BA][a]["solved"] for c in cs for a in ARCH)),
    ),
    Q(
        "neuroevo.md",
        "(mean test lengths from {} to {} over the four runs' solutions)",
        D(NEUROEVO, lambda *cs: min(t["test_mean_steps"] for t in solutions(cs)), "{:g}"),
        D(NEUROEVO, lambda *cs: max(t["test_mean_steps"] for t in solutions(cs)), "{:g}"),
    ),
]

# ----------------------------------------------------------------------------- riverswim

R2, R50 = "2", "rs-runs-50"
VARIANTS = ("standard", "uniform-reward")


def runs(c: Committed) -> list[dict[str, Any]]:
    return [r for v in VARIANTS for r in c.results["variants"][v]["runs"]]


def row(c: Committed, metric: str) -> dict[str, Any]:
    (found,) = [r for r in c.results["comparison"]["rows"] if r["metric"] == metric]
    return found


def compared(run: str, metric: str, path: str, fmt: Format) -> Value:
    """``path`` of the comparison's row for ``metric`` (``final q_error``, ``settle time``)."""
    return D(run, lambda c: dig(row(c, metric), path), fmt)


def QE(run: str, path: str, fmt: Format) -> Value:
    """``path`` of the comparison's row of the final Q error."""
    return compared(run, "final q_error", path, fmt)


def variant_runs(c: Committed, variant: str) -> list[dict[str, Any]]:
    return c.results["variants"][variant]["runs"]


def settled_by(c: Committed, t: int) -> int:
    return sum(r["settle_time"] is not None and r["settle_time"] <= t for r in runs(c))


def q_star_row(state: int) -> Quote:
    return Q(
        "riverswim.md",
        f"| {state} | {{}} | {{}} | {{}} |",
        J(R2, f"q_star.{state - 1}.0", "{:.4f}"),
        J(R2, f"q_star.{state - 1}.1", "{:.4f}"),
        J(R2, f"optimal_policy.{state - 1}"),
    )


def riverswim_row(variant: str) -> Quote:
    v = f"variants.{variant}"
    return Q(
        "riverswim.md",
        f"| {variant} | {{}} [{{}}, {{}}] | 0 in {{}}/{{}} runs | 0 in {{}}/{{}} runs "
        "| {}; {} |",
        J(R2, f"{v}.final.q_error", "{:.2g}"),
        J(R2, f"{v}.final_ci95.q_error.0", "{:.2g}"),
        J(R2, f"{v}.final_ci95.q_error.1", "{:.2g}"),
        J(R2, f"{v}.runs_with_policy_diff_zero"),
        J(R2, f"{v}.settle_time.n_runs"),
        D(R2, lambda c: sum(r["final"]["return_loss"] == 0 for r in variant_runs(c, variant))),
        J(R2, f"{v}.settle_time.n_runs"),
        J(R2, f"{v}.settle_time.median", "{:g}"),
        D(R2, lambda c: max(c.results["variants"][variant]["settle_time"]["per_run"]), "{:,}"),
    )


RIVERSWIM_QUOTES = [
    *[q_star_row(s) for s in (1, 2, 3, 4)],
    Q(
        "riverswim.md",
        "(at most {} evaluations per step on average over a run, in every run of part 2",
        D(R2, lambda c: max(r["evaluations_per_step"] for r in runs(c)), "{:.6g}"),
    ),
    Q(
        "riverswim.md",
        "({} at most over the {} runs of 10^6 steps of that part)",
        J(R2, "solver.max_bellman_residual", sig(2)),
        D(R2, lambda c: len(runs(c))),
    ),
    Q(
        "riverswim.md",
        "At t = 10^6 it is between {} and {} in the {} runs of part 2",
        D(R2, lambda c: min(r["final"]["q_error"] for r in runs(c)), "{:.2g}"),
        D(R2, lambda c: max(r["final"]["q_error"] for r in runs(c)), "{:.2g}"),
        D(R2, lambda c: len(runs(c))),
    ),
    Q(
        "riverswim.md",
        "in the committed run, {} of the {} runs have settled by t = 10^5 (the last one at t = {})",
        D(R2, lambda c: settled_by(c, 10**5)),
        D(R2, lambda c: len(runs(c))),
        D(R2, lambda c: max(r["settle_time"] for r in runs(c)), "{:,}"),
    ),
    riverswim_row("standard"),
    riverswim_row("uniform-reward"),
    Q(
        "riverswim.md",
        "the gap between right and left at state 1 ({} in Q*)",
        D(R2, lambda c: c.results["q_star"][0][1] - c.results["q_star"][0][0], "{:.2f}"),
    ),
    Q(
        "riverswim.md",
        "(difference of the means over runs {}, 95% CI [{}, {}], Welch p = {}, "
        "Mann-Whitney p = {})",
        QE(R2, "difference", "{:#.2g}"),
        QE(R2, "difference_ci95.0", "{:#.2g}"),
        QE(R2, "difference_ci95.1", "{:#.2g}"),
        QE(R2, "welch_p", "{:.2f}"),
        QE(R2, "mann_whitney_p", "{:.2f}"),
    ),
    Q(
        "riverswim.md",
        "(sd {} and {} over the runs)",
        *[QE(R2, f"{v}.sd", "{:.2g}") for v in VARIANTS],
    ),
    Q(
        "riverswim.md",
        "With {} runs per variant, made by",
        J(R50, "comparison.n_runs"),
    ),
    Q(
        "riverswim.md",
        "the mean uniform-reward Q error is larger by {} (95% CI [{}, {}]; means over the {} runs "
        "{} against {}; Welch p = {}, Mann-Whitney p = {}, so borderline)",
        QE(R50, "difference", "{:.2g}"),
        QE(R50, "difference_ci95.0", "{:.2g}"),
        QE(R50, "difference_ci95.1", "{:.2g}"),
        J(R50, "comparison.n_runs"),
        QE(R50, "uniform-reward.mean", "{:.2g}"),
        QE(R50, "standard.mean", "{:.2g}"),
        QE(R50, "welch_p", "{:.2g}"),
        QE(R50, "mann_whitney_p", "{:.2g}"),
    ),
    Q(
        "riverswim.md",
        "(Mann-Whitney p = {} with {} runs, {} with {})",
        compared(R2, "settle time", "mann_whitney_p", "{:.2f}"),
        J(R2, "comparison.n_runs"),
        compared(R50, "settle time", "mann_whitney_p", "{:.2f}"),
        J(R50, "comparison.n_runs"),
    ),
    Q(
        "riverswim.md",
        "(medians over the runs {} and {} in the committed run, {} and {} with {} runs)",
        *[J(R2, f"variants.{v}.settle_time.median", "{:g}") for v in VARIANTS],
        *[J(R50, f"variants.{v}.settle_time.median", "{:g}") for v in VARIANTS],
        J(R50, "comparison.n_runs"),
    ),
]

# ----------------------------------------------------------------------------- shape

S3, S_EPS = "3", "shape-epsilon-1"
SETTINGS = ("Phi = 0", "Phi = s/2", "Phi = V*")
IDENTITY_ERRORS = ("action_gap_max_difference", "value_identity_max_error")


def setting(c: Committed, name: str) -> dict[str, Any]:
    (found,) = [s for s in c.results["learning"]["settings"] if s["name"] == name]
    return found


def shape_row(name: str) -> Quote:
    def get(key: str, fmt: Format = "{}") -> Value:
        return D(S3, lambda c: setting(c, name)[key], fmt)

    return Q(
        "shape.md",
        f"| {name} | {{}}/{{}} | {{}} | {{}} | {{}} | {{}} |",
        get("settled_runs"),
        get("runs"),
        get("median_settled_step", step),
        get("median_first_optimal_step", step),
        get("final_policy_diff_mean", "{:g}"),
        get("final_v_error_mean", "{:.2f}"),
    )


def shaped(state: int, action: str) -> Value:
    where = {"state": str(state), "action": action}
    return C(S3, "rewards.csv", where, "shaped_reward", "{:.4g}")


SHAPE_QUOTES = [
    Q("shape.md", "| 1 | 0.05 + 0.98(0.5) - 0.5 = **{}** |", shaped(1, "left")),
    Q("shape.md", "0.98(0.6·0.5 + 0.4·1) - 0.5 = **{}** |", shaped(1, "right")),
    Q(
        "shape.md",
        "**-(0.98 + 0.02 s)/2**: {}, {}, {}, {} |",
        *[shaped(s, "left") for s in (2, 3, 4, 5)],
    ),
    Q(
        "shape.md",
        "**(0.343 - 0.02 s)/2**: {}, {}, {}, {} |",
        *[shaped(s, "right") for s in (2, 3, 4, 5)],
    ),
    Q("shape.md", "| 6 | 0.98(2.5) - 3 = **{}** |", shaped(6, "left")),
    Q("shape.md", "1 + 0.98(0.6·3 + 0.4·2.5) - 3 = **{}** |", shaped(6, "right")),
    Q(
        "shape.md",
        "{} for both the gap comparison and the value identity",
        D(S3, lambda c: only([sig(2)(c.results[k]) for k in IDENTITY_ERRORS])),
    ),
    *[shape_row(name) for name in SETTINGS],
    Q(
        "shape.md",
        "(||V* - V_t|| stays at V*(6) = {})",
        J(S3, "v_star.5", "{:.2f}"),
    ),
    Q(
        "shape.md",
        "(the slowest run settles at step {},",
        D(S3, lambda c: max(setting(c, "Phi = s/2")["settled_steps"])),
    ),
    Q(
        "shape.md",
        "its greedy policy is first optimal within {} to {} steps in every run",
        D(S3, lambda c: min(setting(c, "Phi = V*")["first_optimal_steps"])),
        D(S3, lambda c: max(setting(c, "Phi = V*")["first_optimal_steps"])),
    ),
    Q(
        "shape.md",
        "settle step, median over the {} runs, {} for Phi = 0, {} for Phi = s/2 and {} for "
        "Phi = V*; final ||V* - V_t||, mean over the {} runs, {}, {} and {}.",
        D(S_EPS, lambda c: only([setting(c, n)["runs"] for n in SETTINGS])),
        *[D(S_EPS, lambda c, n=n: setting(c, n)["median_settled_step"], step) for n in SETTINGS],
        D(S_EPS, lambda c: only([setting(c, n)["runs"] for n in SETTINGS])),
        D(S_EPS, lambda c: setting(c, "Phi = 0")["final_v_error_mean"], "{:.1f}"),
        D(S_EPS, lambda c: setting(c, "Phi = s/2")["final_v_error_mean"], "{:.1f}"),
        D(S_EPS, lambda c: setting(c, "Phi = V*")["final_v_error_mean"], "{:.2f}"),
    ),
    Q(
        "shape.md",
        "--learn --epsilon 1 --seed {} --no-plots --out docs/shape/epsilon-1",  # part 3's seed
        D(S3, lambda c: c.summary["seed"]),
    ),
]

# ----------------------------------------------------------------------------- gauss

G = "1.1"
GAUSS_QUOTES = [
    Q(
        "gauss.md",
        "checks {} claims, and all {} hold.",
        D(G, lambda c: len(c.results["claims"])),
        D(G, lambda c: sum(claim["passed"] for claim in c.results["claims"])),
    ),
    Q(
        "gauss.md",
        "and {} for n = {} in part 1.1 of the committed run.",
        J(G, "false_alarm_bound", sig(2)),
        J(G, "dim"),
    ),
]

# ----------------------------------------------------------------------------- the assignment


def part_seed(part: str) -> Value:
    def get(c: Committed) -> str:
        arguments = c.summary["config"]["part_arguments"][PARTS[part]]
        return arguments[arguments.index("--seed") + 1]

    return D("assignment", get)


ASSIGNMENT_QUOTES = [
    Q(
        "assignment.md",
        f"| `{PARTS[part]}/` | `orl {command}` | {{}} |",
        part_seed(part),
    )
    for part, command in (
        ("1.1", "gauss --dim 5 --samples 1e5"),
        ("1.2", "neuroevo --compare --trials 10 --test-episodes 100"),
        ("2", "riverswim --variant standard --variant uniform-reward --horizon 1e6 --runs 10"),
        ("3", "shape --states 6 --phi s/2 --learn"),
    )
]

# ----------------------------------------------------------------------------- landscape


def fig2(key: str, fmt: Format = "{}") -> list[Value]:
    """``key`` of both slices of the committed paper run's Fig. 2, (2,6) then (2,5)."""
    return [J("paper", f"landscape.slices.{i}.{key}", fmt) for i in (0, 1)]


def percent(digits: int) -> Callable[[float], str]:
    return lambda x: f"{100 * x:.{digits}f}%"


def share(c: Committed, i: int) -> float:
    return c.results["slices"][i]["success_fraction"]


def small_row(run: str, half_width: str) -> Quote:
    def cell(x: float) -> str:
        return "all" if x == 1.0 else f"{x:.0%}"

    return Q(
        "landscape.md",
        f"| ±{half_width} | {{}} | {{}} |",
        *[D(run, lambda c, i=i: share(c, i), cell) for i in (0, 1)],
    )


def half_range(c: Committed, i: int, axis: str) -> float:
    low, high = c.results["landscape"]["slices"][i][f"theta_{axis}_range"]
    return (high - low) / 2


def theta(axis: str) -> Quote:
    def center(i: int) -> Value:
        def get(c: Committed) -> float:
            index = c.results["landscape"]["slices"][i]["slice"][0 if axis == "i" else 1]
            return c.results["landscape"]["center"][index - 1]

        return D("paper", get, "{:g}")

    return Q(
        "landscape.md",
        f"| theta_{axis} | {{}} ± {{}} | {{}} ± {{}} |",
        center(0),
        D("paper", lambda c: half_range(c, 0, axis), "{:g}"),
        center(1),
        D("paper", lambda c: half_range(c, 1, axis), "{:g}"),
    )


LANDSCAPE_QUOTES = [
    Q("landscape.md", "({} episodes)", J("paper", "landscape.episodes")),
    theta("i"),
    theta("j"),
    Q(
        "landscape.md",
        "| cells at 1000 | {} ({}) | {} ({}) |",
        J("paper", "landscape.slices.0.successes"),
        J("paper", "landscape.slices.0.success_fraction", percent(3)),
        J("paper", "landscape.slices.1.successes"),
        J("paper", "landscape.slices.1.success_fraction", percent(2)),
    ),
    Q("landscape.md", "| median steps | {} | {} |", *fig2("median_steps", "{:g}")),
    Q("landscape.md", "| distinct values | {} | {} |", *fig2("distinct_values")),
    Q(
        "landscape.md",
        "| largest plateau | {} steps, {} of cells | {} steps, {} of cells |",
        J("paper", "landscape.slices.0.largest_plateau_steps"),
        J("paper", "landscape.slices.0.largest_plateau_fraction", "{:.1%}"),
        J("paper", "landscape.slices.1.largest_plateau_steps"),
        J("paper", "landscape.slices.1.largest_plateau_fraction", "{:.1%}"),
    ),
    Q(
        "landscape.md",
        "| neighbour change | {} | {} |",
        *fig2("neighbour_change_fraction", "{:.3f}"),
    ),
    Q("landscape.md", "| center cell | {} | {} |", *fig2("center_cell")),
    Q(
        "landscape.md",
        "In (theta_2, theta_6), {} of the cells fail at exactly step {}.",
        J("paper", "landscape.slices.0.largest_plateau_fraction", "{:.1%}"),
        J("paper", "landscape.slices.0.largest_plateau_steps"),
    ),
    Q(
        "landscape.md",
        "only {} of the {} cells hit it at ±5.",
        J("paper", "landscape.slices.0.successes"),
        J("paper", "landscape.slices.0.cells"),
    ),
    Q(
        "landscape.md",
        "(docs/landscape/ridge) {} of the {} cells reach 1000",
        J("ls-ridge", "slices.0.successes"),
        J("ls-ridge", "slices.0.cells"),
    ),
    Q(
        "landscape.md",
        "| ±1e-3 | {} and {} | {} and {} |",
        J("ls-1e-3", "slices.0.success_fraction", "{:.1%}"),
        J("ls-1e-3", "slices.1.success_fraction", "{:.1%}"),
        J("ls-1e-3", "slices.0.neighbour_change_fraction", "{:.3f}"),
        J("ls-1e-3", "slices.1.neighbour_change_fraction", "{:.3f}"),
    ),
    Q(
        "landscape.md",
        "Every cell still balances at least {} steps (the fewest: {} and {})",
        D("ls-1e-3", lambda c: min(s["min_steps"] for s in c.results["slices"])),
        J("ls-1e-3", "slices.0.min_steps"),
        J("ls-1e-3", "slices.1.min_steps"),
    ),
    small_row("ls-1e-9", "1e-9"),
    small_row("ls-3e-9", "3e-9"),
    small_row("ls-1e-8", "1e-8"),
    small_row("ls-1e-7", "1e-7"),
    Q(
        "landscape.md",
        "(the fewest at ±1e-7: {} and {})",
        J("ls-1e-7", "slices.0.min_steps"),
        J("ls-1e-7", "slices.1.min_steps"),
    ),
]

# ----------------------------------------------------------------------------- doublepole, paper

SIGMA0 = (0.001, 0.01, 0.1, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 50.0)


def cma(c: Committed, sigma0: float) -> dict[str, Any]:
    """The CMA-ES setting ``sigma0`` of a run's Table 1 (the paper run's, or a sweep's)."""
    settings = c.results["table1"]["settings"] if "table1" in c.results else c.results["settings"]
    (found,) = [s for s in settings if s["optimizer"] == "cma" and s["value"] == sigma0]
    return found


def table1(sigma0: float, key: str, fmt: Format = "{}", run: str = "paper") -> Value:
    return D(run, lambda c: cma(c, sigma0)[key], fmt)


def paper_count(sigma0: float) -> Value:
    def show(count: int | None) -> str:
        if count is None:
            return "illegible"
        return f"~{count}" if sigma0 == 1.0 else str(count)  # the damaged column, read as ~224

    return table1(sigma0, "paper_successes", show)


def against_paper(sigma0: float, label: str) -> Quote:
    return Q(
        "paper.md",
        f"{label}, {{}} against {{}} (p = {{}})",
        table1(sigma0, "successes"),
        table1(sigma0, "paper_successes"),
        table1(sigma0, "paper_p_value", "{:#.2g}"),
    )


def shortfall(sigma0: float) -> Value:
    return D("paper", lambda c: cma(c, sigma0)["paper_rate"] - cma(c, sigma0)["success_rate"])


DOUBLEPOLE_QUOTES = [
    Q(
        "doublepole.md",
        "| ours: active update off (the default, batched) |" + " {} |" * len(SIGMA0),
        *[table1(s, "successes") for s in SIGMA0],
    ),
    Q("doublepole.md", "| the paper |" + " {} |" * len(SIGMA0), *[paper_count(s) for s in SIGMA0]),
    Q(
        "doublepole.md",
        "{} of {} trials solved at sigma0 = 0.001 and {} at 0.01, against {} at 0.1 (the "
        "committed run `orl paper --seed 2008`, Table 1)",
        table1(0.001, "successes"),
        table1(0.001, "trials"),
        table1(0.01, "successes"),
        table1(0.1, "successes"),
    ),
    Q(
        "doublepole.md",
        "the {} trials of the first run use {} episodes in all): {} of {} solved each, where the "
        "paper solves {} and {}.",
        J("dp-cma-stop", "totals.trials"),
        J("dp-cma-stop", "totals.episodes"),
        D("dp-cma-stop", lambda c: only([cma(c, s)["successes"] for s in (0.001, 0.01)])),
        D("dp-cma-stop", lambda c: only([cma(c, s)["trials"] for s in (0.001, 0.01)])),
        table1(0.001, "paper_successes", run="dp-cma-stop"),
        table1(0.01, "paper_successes", run="dp-cma-stop"),
    ),
    Q(
        "doublepole.md",
        "the same {} trials solve {} of {} either way, with {} episodes in all without "
        "`--cma-stop` and {} with it.",
        J("dp-active-50", "totals.trials"),
        D(
            ("dp-active-50", "dp-active-stop-50"),
            lambda *cs: only([c.results["totals"]["successes"] for c in cs]),
        ),
        D(
            ("dp-active-50", "dp-active-stop-50"),
            lambda *cs: only([c.results["totals"]["trials"] for c in cs]),
        ),
        J("dp-active-50", "totals.episodes"),
        J("dp-active-stop-50", "totals.episodes"),
    ),
    Q(
        "doublepole.md",
        "the batched engine's is the committed run's {} of {})",
        table1(1.0, "successes"),
        table1(1.0, "trials"),
    ),
]

PAPER_QUOTES = [
    Q(
        "paper.md",
        "no variant reaches the paper's {}-{} ({} and {} of {})",
        table1(0.001, "paper_rate", lambda rate: f"{100 * rate:.0f}"),
        table1(0.01, "paper_rate", "{:.0%}"),
        table1(0.001, "paper_successes"),
        table1(0.01, "paper_successes"),
        table1(0.001, "trials"),
    ),
    Q(
        "paper.md",
        "the committed run (CMA-ES without the active update, {} trials) {} and {} of {}.",
        table1(0.001, "trials"),
        table1(0.001, "successes"),
        table1(0.01, "successes"),
        table1(0.01, "trials"),
    ),
    against_paper(1.0, "sigma0 = 1"),
    against_paper(10.0, "10"),
    against_paper(15.0, "15"),
    against_paper(20.0, "20"),
    Q(
        "paper.md",
        "ours is lower: {} of {}, {} [{}, {}] (Wilson 95%) against the paper's {} ({} of {}), "
        "p = {}, a shortfall of {} whose interval excludes the paper's rate.",
        table1(50.0, "successes"),
        table1(50.0, "trials"),
        table1(50.0, "success_rate", "{:.3f}"),
        table1(50.0, "ci_low", "{:.3f}"),
        table1(50.0, "ci_high", "{:.3f}"),
        table1(50.0, "paper_rate", "{:.3f}"),
        table1(50.0, "paper_successes"),
        table1(50.0, "trials"),
        table1(50.0, "paper_p_value", "{:#.2g}"),
        D("paper", lambda c: cma(c, 50.0)["paper_rate"] - cma(c, 50.0)["success_rate"], "{:.3f}"),
    ),
    Q(
        "paper.md",
        "At 10 and 15 ours is also lower, by {}, but within noise.",
        D(
            "paper",
            lambda c: only(
                [f"{cma(c, s)['paper_rate'] - cma(c, s)['success_rate']:.3f}" for s in (10.0, 15.0)]
            ),
        ),
    ),
]

QUOTES = [
    *NEUROEVO_QUOTES,
    *RIVERSWIM_QUOTES,
    *SHAPE_QUOTES,
    *GAUSS_QUOTES,
    *ASSIGNMENT_QUOTES,
    *LANDSCAPE_QUOTES,
    *DOUBLEPOLE_QUOTES,
    *PAPER_QUOTES,
]
#: The pages that quote results of a seed or of a committed run.
PAGES = sorted({q.page for q in QUOTES})
RUNS = ["assignment", "paper", *PARTS, *EXTRA]


def normalised(text: str) -> str:
    return " ".join(text.split())


@cache
def page_text(page: str) -> str:
    text = (DOCS / page).read_text()
    if page == "paper.md":  # the report generated below the marker has its own test
        from orlcli.report.page import MARKER

        text = text.split(MARKER, 1)[0]
    return normalised(text)


def all_files() -> dict[str, Committed]:
    return {run: committed(run) for run in RUNS}


# ----------------------------------------------------------------------------- the tests


@pytest.mark.parametrize("page", PAGES)
def test_the_numbers_a_page_quotes_are_the_committed_runs(page: str) -> None:
    files = all_files()
    text = page_text(page)
    missing = [q.render(files) for q in QUOTES if q.page == page and q.render(files) not in text]
    assert not missing, f"docs/{page} does not say, as the committed files do:\n" + "\n".join(
        missing
    )


@pytest.mark.parametrize("page", PAGES)
def test_a_page_names_every_run_it_quotes(page: str) -> None:
    quoted = sorted({run for q in QUOTES if q.page == page for run in q.runs})
    text = page_text(page)
    unnamed = [f"{run}: {name}" for run in quoted for name in names(run) if name not in text]
    assert not unnamed, f"docs/{page} quotes these runs without naming them:\n" + "\n".join(unnamed)


def test_every_committed_run_is_known_and_quoted() -> None:
    """No committed run is left without a page, and every run of the table is committed."""
    on_disk = {p.parent.relative_to(ROOT).as_posix() for p in DOCS.rglob("summary.json")}
    assert on_disk == {directory(run) for run in RUNS}
    quoted = {run for q in QUOTES for run in q.runs} | {"assignment"}
    assert quoted == set(RUNS)


def test_the_check_fails_when_a_committed_number_changes() -> None:
    files = all_files()
    quote = next(q for q in QUOTES if "median over the solved trials [95% CI] |" in q.text)
    assert quote.render(files) in page_text("neuroevo.md")
    summary = json.loads(json.dumps(files["1.2"].summary))
    summary["results"]["by_architecture"]["bias"]["evaluations_median"]["estimate"] += 1
    changed = {**files, "1.2": Committed("1.2", summary)}
    assert quote.render(changed) not in page_text("neuroevo.md")


def test_no_page_quotes_a_single_command_at_the_assignment_seed() -> None:
    """The assignment's parts run at derived seeds: ``orl riverswim ... --seed 2025`` is
    not the committed run's part 2, so a page quoting it would quote numbers nobody can find."""
    seed = committed("assignment").summary["seed"]
    pattern = re.compile(rf"`orl (?!assignment\b)[a-z]+ [^`]*--seed {seed}\b")
    hits = [
        f"{p.name}: {m.group(0)}"
        for p in DOCS.glob("*.md")
        for m in pattern.finditer(p.read_text())
    ]
    assert not hits, hits


def test_the_formats_write_numbers_as_the_pages_do() -> None:
    assert sig(2)(7.479637725100639e-05) == "7.5e-5"
    assert sig(2)(1.4210854715202004e-14) == "1.4e-14"
    assert percent(3)(4.950372515531794e-05) == "0.005%"
    assert step(None) == "never"
    assert step(80.5) == "80.5"
