"""Part 1.1 of the assignment: the facts about Gaussians."""

from __future__ import annotations

from orlcli.report.model import Section, Text, number, verdict
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import make_section, make_table, quoted, source_of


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
    claims_table = make_table(
        "Each claim: the theoretical value, the value observed by the run, the tolerance "
        "and the verdict (|observed - theory| <= tolerance)",
        ["claim", "theory", "observed", "tolerance", "verdict"],
        rows,
        source_of(run, "claims"),
        "tnnnt",
    )
    summary = Text(f"{passed} of {len(claims)} claims hold within their tolerance.")
    rule = quoted(run, results.get("tolerance_rule"), "tolerance_rule")
    bound = results.get("false_alarm_bound")
    alarm = None
    if bound is not None:
        alarm = Text(f"Chance that a true claim fails its check (bound): {number(bound, 3)}.")
    ranks = [
        [number(r["m"]), number(r["rank"]), number(r["min_m_n"])]
        for r in results.get("rank_by_m") or []
    ]
    rank_table = make_table(
        "Rank of the scatter matrix sum_i x_i x_i^T of m vectors in R^n, "
        f"n = {number(results.get('dim'))}",
        ["m", "rank", "min(m, n)"],
        ranks,
        source_of(run, "rank_by_m"),
        "nnn",
    )
    figures = run.figures(
        ("likelihood.png", "The likelihood of one observation a under N(0, sigma^2)"),
        ("projections.png", "Projections of z and z_w on a random unit vector u"),
        ("covariance_zw.png", "Empirical and theoretical covariance of z_w"),
        ("rank.png", "Rank of the scatter matrix against m"),
    )
    return [
        make_section("Claims", summary, claims_table, rule, alarm),
        make_section("Rank of sums of outer products", rank_table),
        make_section("Figures", *figures),
    ]
