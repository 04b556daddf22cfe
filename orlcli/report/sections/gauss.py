"""Part 1.1 of the assignment, the facts about Gaussians: items 1.1.1(a)-(c) and 1.1.2(a)-(c).

Each item's answer is the package's proof (``orlcli.report.answers``) with this run's
Monte Carlo and exact checks quoted in it; its evidence is the claims the run checked
for that item, and the figure that shows them.
"""

from __future__ import annotations

import re
from typing import Any

from orlcli.report.model import Section, Table, Text, number, verdict
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import item_section, make_section, make_table, quoted, source_of

#: Which claims (by id) are the evidence of which item.
CLAIMS_OF = {
    "1.1.1(a)": re.compile(r"^aaT\.rank$"),
    "1.1.1(b)": re.compile(r"^aaT\.eigen"),
    "1.1.1(c)": re.compile(r"^likelihood\."),
    "1.1.2(a)": re.compile(r"^z\[m="),
    "1.1.2(b)": re.compile(r"^z_w\[m="),
    "1.1.2(c)": re.compile(r"^scatter\.rank\[m="),
}


def _claims_table(run: RunFiles, claims: list[dict[str, Any]], what: str) -> Table:
    rows = [
        [
            str(c.get("statement", "")),
            number(c.get("theory"), 6),
            number(c.get("observed"), 6),
            number(c.get("tolerance"), 3),
            verdict(c.get("passed")),
        ]
        for c in claims
    ]
    return make_table(
        f"The claims of {what} checked by the run: theory, observed, tolerance and verdict "
        "(a claim holds when |observed − theory| ≤ tolerance)",
        ["claim", "theory", "observed", "tolerance", "verdict"],
        rows,
        source_of(run, "claims"),
        "tnnnt",
    )


def _sums(claims: dict[str, dict[str, Any]], prefix: str, m_values: list[Any]) -> list[dict]:
    """Per m: the worst variance and covariance entries and the KS distance of ``prefix``."""
    rows = []
    for m in m_values:
        key = f"{prefix}[m={m}]"
        parts = [claims.get(f"{key}.{name}") or {} for name in ("mean", "variance")]
        parts += [claims.get(f"{key}.{name}") or {} for name in ("covariance", "normal")]
        _mean, variance, covariance, normal = parts
        rows.append(
            {
                "m": m,
                "theory": variance.get("theory"),
                "variance": variance.get("observed"),
                "covariance": covariance.get("observed"),
                "ks": normal.get("observed"),
                "ks_critical": normal.get("tolerance"),
                "passed": all(p.get("passed") for p in parts),
            }
        )
    return rows


def gauss(run: RunFiles) -> list[Section]:
    results = run.results
    claims_list = [c for c in results.get("claims") or [] if isinstance(c, dict)]
    claims = {str(c.get("id")): c for c in claims_list}
    n = results.get("dim")
    samples = number(run.config.get("samples"))
    m_values = list(results.get("m") or [])

    def of(item: str) -> list[dict[str, Any]]:
        return [c for c in claims_list if CLAIMS_OF[item].match(str(c.get("id", "")))]

    def held(item: str) -> bool:
        return all(c.get("passed") for c in of(item))

    rank = claims.get("aaT.rank") or {}
    vector, value = claims.get("aaT.eigenvector") or {}, claims.get("aaT.eigenvalue") or {}
    likelihood = claims.get("likelihood.argmax") or {}
    rank_rows = [r for r in results.get("rank_by_m") or [] if isinstance(r, dict)]
    fractions = ", ".join(
        f"{number(c.get('observed'))} at m = {c['id'].split('=')[1].rstrip(']')}"
        for c in of("1.1.2(c)")
    )
    rank_table = make_table(
        f"Numerical rank of one draw of Σᵢ xᵢxᵢᵀ for each m, n = {number(n)}",
        ["m", "rank", "min(m, n)"],
        [[number(r.get("m")), number(r.get("rank")), number(r.get("min_m_n"))] for r in rank_rows],
        source_of(run, "rank_by_m"),
        "nnn",
    )
    figures = {
        name: run.figures((name, caption))
        for name, caption in (
            ("likelihood.png", "The likelihood L(σ²) of one observation a, maximal at σ² = a²"),
            (
                "projections.png",
                "Projections of z and z_w on a random unit vector, against the theory",
            ),
            ("covariance_zw.png", "Empirical minus theoretical covariance of z_w, for each m"),
            ("rank.png", "Rank of Σᵢ xᵢxᵢᵀ against m, beside min(m, n)"),
        )
    }
    items = [
        item_section(
            "1.1.1(a)",
            {"n": n, "observed": number(rank.get("observed")), "passed": held("1.1.1(a)")},
            [_claims_table(run, of("1.1.1(a)"), "1.1.1(a)")],
        ),
        item_section(
            "1.1.1(b)",
            {
                "residual": vector.get("observed"),
                "residual_tolerance": vector.get("tolerance"),
                "norm2": value.get("theory"),
                "eigenvalue": value.get("observed"),
                "passed": held("1.1.1(b)"),
            },
            [_claims_table(run, of("1.1.1(b)"), "1.1.1(b)")],
        ),
        item_section(
            "1.1.1(c)",
            {
                "a2": likelihood.get("theory"),
                "argmax": likelihood.get("observed"),
                "tolerance": likelihood.get("tolerance"),
                "passed": held("1.1.1(c)"),
            },
            [_claims_table(run, of("1.1.1(c)"), "1.1.1(c)"), *figures["likelihood.png"]],
        ),
        item_section(
            "1.1.2(a)",
            {"n": n, "samples": samples, "rows": _sums(claims, "z", m_values)},
            [_claims_table(run, of("1.1.2(a)"), "1.1.2(a)"), *figures["projections.png"]],
        ),
        item_section(
            "1.1.2(b)",
            {"samples": samples, "rows": _sums(claims, "z_w", m_values)},
            [_claims_table(run, of("1.1.2(b)"), "1.1.2(b)"), *figures["covariance_zw.png"]],
        ),
        item_section(
            "1.1.2(c)",
            {
                "n": n,
                "rank_agrees": all(r.get("rank") == r.get("min_m_n") for r in rank_rows),
                "m_first": number(rank_rows[0].get("m")) if rank_rows else "n/a",
                "m_last": number(rank_rows[-1].get("m")) if rank_rows else "n/a",
                "fractions": fractions or "not recorded",
            },
            [rank_table, _claims_table(run, of("1.1.2(c)"), "1.1.2(c)"), *figures["rank.png"]],
        ),
    ]
    passed = sum(1 for c in claims_list if c.get("passed"))
    bound = results.get("false_alarm_bound")
    method = make_section(
        "How the claims are checked",
        Text(f"{passed} of {len(claims_list)} claims hold within their tolerance."),
        quoted(run, results.get("tolerance_rule"), "tolerance_rule"),
        None
        if bound is None
        else Text(
            f"The chance that a true claim fails its check anywhere in this run is at most "
            f"{number(bound, 3)} (a union bound over the claims)."
        ),
    )
    return [*items, method]
