"""The sentences that read a run's statistics aloud: verdicts of tests and comparisons.

Pure text from numbers (no files, no terminal): engines quote these sentences in
their ``results()`` and the console prints them. Each command's verdicts have a
section of their own below.
"""

from __future__ import annotations

import math
from typing import Any

# ----------------------------------------------------------------------------- neuroevo
# ``rank_test`` below is an ``orlcli.experiments.neuroevo.MannWhitney`` (bias vs no bias).


def neuroevo_number(x: float | None) -> str:
    """A median as the reading says it: ``n/a`` when undefined, ``unsolved`` when infinite."""
    if x is None:
        return "n/a"
    if math.isinf(x):
        return "unsolved"
    return f"{x:.4g}"


def neuroevo_verdict(rank_test: Any, what: str, median: str, lower_is_better: bool) -> str:
    """One sentence: the two medians, U and p, and which network is better at 5% (if any).

    ``median`` says what the medians are taken over, e.g. ``"median with unsolved trials
    ranked last"``.
    """
    if rank_test.p_value is None:
        return f"{what}: not testable ({rank_test.note.split('; ')[-1]})."
    better = None
    if rank_test.median_bias != rank_test.median_nobias:
        bias_better = (rank_test.median_bias < rank_test.median_nobias) == lower_is_better
        better = "with bias" if bias_better else "without bias"
    medians = (
        f"{median}, {neuroevo_number(rank_test.median_bias)} with bias"
        f" vs {neuroevo_number(rank_test.median_nobias)} without"
    )
    stat = f"Mann-Whitney U = {rank_test.u_bias:g}, p = {rank_test.p_value:.3g}"
    if rank_test.p_value < 0.05 and better is not None:
        return f"{what}: {medians} ({stat}); the network {better} is better, significant at 5%."
    return f"{what}: {medians} ({stat}); no significant difference at the 5% level."


def neuroevo_reading(evaluations: Any, lengths: Any) -> str:
    """The comparison's paragraph: speed, then balance length, then the sample's caveat."""
    return " ".join(
        [
            neuroevo_verdict(
                evaluations,
                "Evaluations to solve",
                "median with unsolved trials ranked last",
                lower_is_better=True,
            ),
            neuroevo_verdict(
                lengths,
                "Balance length from random starts",
                "median over the solutions of each one's mean test length",
                lower_is_better=False,
            ),
            f"Sample: {evaluations.n_bias} and {evaluations.n_nobias} trials; a p-value is for "
            "this seed's trials, and small samples detect only large differences.",
        ]
    )


# ----------------------------------------------------------------------------- riverswim
# The part (iii) comparison of `orl riverswim`: variant b (uniform-reward) against a (standard).

#: How the settle-time row of the comparison is read.
RIVERSWIM_SETTLE_NOTE = (
    "settle time = first t after which the greedy policy stays optimal up to T; "
    "an unsettled run counts as T + 1 (ranked last), so the Mann-Whitney test "
    "decides"
)


def riverswim_number(x: float | None) -> str:
    """A number of the comparison's sentences: three significant digits, ``n/a`` if undefined."""
    return "n/a" if x is None else f"{x:.3g}"


def riverswim_difference(
    quantity: str,
    names: tuple[str, str],
    difference: float | None,
    difference_ci: list[float] | None,
    welch_p: float | None,
    mann_whitney_p: float | None,
    *,
    primary: str,
    meaningful: bool,
    identical: float | None,
    n_runs: tuple[int, int],
    level: float,
) -> str:
    """One quantity's sentence: b - a of the means over runs, its CI, both tests, and a verdict.

    ``primary`` (``"welch"`` or ``"mann-whitney"``) is the test that decided
    ``meaningful``; ``identical`` is the common value when every run of both variants
    gave the same one (else None).
    """
    number = riverswim_number
    ci = ""
    if difference_ci is not None:
        ci = f", 95% CI [{number(difference_ci[0])}, {number(difference_ci[1])}]"
    tests = f"Welch t-test p = {number(welch_p)}; Mann-Whitney p = {number(mann_whitney_p)}"
    head = (
        f"{quantity}, mean over runs: {names[1]} - {names[0]} = {number(difference)}{ci} ({tests})"
    )
    p = welch_p if primary == "welch" else mann_whitney_p
    n_a, n_b = n_runs
    if identical is not None:
        verdict = f"identical in every run (all {number(identical)}), so there is no difference"
    elif p is None:
        verdict = "too few runs to test a difference"
    elif meaningful:
        other, other_name = (
            (mann_whitney_p, "Mann-Whitney") if primary == "welch" else (welch_p, "Welch")
        )
        verdict = (
            f"a statistically meaningful difference at the {level:g} level "
            f"with n = {n_a} and {n_b} runs"
        )
        if other is not None and other >= level:
            verdict += f", but borderline: the {other_name} test does not confirm it"
    else:
        verdict = (
            f"no meaningful difference detectable at the {level:g} level with n = {n_a} and "
            f"{n_b} runs; differences inside the CI cannot be ruled out"
        )
    return f"{head}: {verdict}."


def riverswim_overall(n_runs: int, meaningful: list[str], level: float) -> str:
    """The comparison's closing sentence: which quantities differ meaningfully, if any."""
    if n_runs < 2:
        return "With 1 run per variant no test is possible; use --runs 2 or more."
    if meaningful:
        return (
            f"With {n_runs} runs per variant, meaningful differences (p < {level:g}) in: "
            + ", ".join(meaningful)
            + "."
        )
    return f"With {n_runs} runs per variant, no difference is meaningful at the {level:g} level."
