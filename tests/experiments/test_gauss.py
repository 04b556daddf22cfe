"""The Gaussian-fact checks against analytic truth, including claims that must fail."""

from __future__ import annotations

import numpy as np
import pytest

from orlcli.errors import ConfigError
from orlcli.experiments.gauss import (
    GaussConfig,
    check_gaussian_sample,
    false_alarm_bound,
    ks_critical,
    run_gauss,
    svd_rank,
)


def test_all_claims_hold_for_true_facts() -> None:
    result = run_gauss(GaussConfig(dim=4, samples=20_000, seed=11))
    assert result.all_passed, [c for c in result.claims if not c.passed]
    ids = {c.id for c in result.claims}
    assert {"aaT.rank", "aaT.eigenvector", "aaT.eigenvalue", "likelihood.argmax"} <= ids
    for m in (2, 4, 8):  # n//2, n, 2n
        for label in (f"z[m={m}]", f"z_w[m={m}]"):
            assert {
                f"{label}.mean",
                f"{label}.variance",
                f"{label}.covariance",
                f"{label}.normal",
            } <= ids
        assert f"scatter.rank[m={m}]" in ids


def test_likelihood_argmax_matches_analytic_value() -> None:
    result = run_gauss(GaussConfig(dim=3, samples=100, seed=5))
    claim = next(c for c in result.claims if c.id == "likelihood.argmax")
    assert claim.theory == pytest.approx(result.a[0] ** 2, rel=1e-15)
    assert claim.observed == pytest.approx(result.a[0] ** 2, rel=1e-6)


def test_wrong_covariance_is_reported_as_failing() -> None:
    rng = np.random.default_rng(0)
    m, n = 3, 4
    z = rng.standard_normal((50_000, m, n)).sum(axis=1)
    direction = np.ones(n) / 2.0
    right = check_gaussian_sample("z", z, m * np.eye(n), direction)
    wrong = check_gaussian_sample("z", z, (m + 1) * np.eye(n), direction)  # a false claim
    assert all(c.passed for c in right)
    verdicts = {c.id: c.passed for c in wrong}
    assert verdicts["z.variance"] is False
    assert verdicts["z.normal"] is False  # the wrong scale also shows in the KS distance
    shifted = check_gaussian_sample("z", z + 0.1, m * np.eye(n), direction)
    assert {c.id: c.passed for c in shifted}["z.mean"] is False


def test_wrong_off_diagonal_is_caught() -> None:
    rng = np.random.default_rng(1)
    correlated = np.array([[1.0, 0.3], [0.3, 1.0]])
    samples = rng.multivariate_normal(np.zeros(2), correlated, size=50_000)
    claims = {
        c.id: c.passed for c in check_gaussian_sample("x", samples, np.eye(2), np.ones(2) / 2**0.5)
    }
    assert claims["x.covariance"] is False


def test_svd_rank() -> None:
    a = np.array([1.0, 2.0, 3.0])
    assert svd_rank(np.outer(a, a)) == 1
    assert svd_rank(np.zeros((3, 3))) == 0
    assert svd_rank(np.eye(4)) == 4
    x = np.random.default_rng(2).standard_normal((2, 5))
    assert svd_rank(x.T @ x) == 2


def test_same_seed_same_numbers_other_seed_other_numbers() -> None:
    def observed(seed: int) -> list[float]:
        return [c.observed for c in run_gauss(GaussConfig(dim=3, samples=2000, seed=seed)).claims]

    assert observed(4) == observed(4)
    assert observed(4) != observed(5)


def test_ks_critical_and_bound() -> None:
    assert ks_critical(10_000) == pytest.approx(0.0265, abs=5e-4)
    assert 0 < false_alarm_bound(GaussConfig(dim=10)) < 1e-2


@pytest.mark.parametrize(
    ("kwargs", "option"),
    [
        ({"dim": 0}, "--dim"),
        ({"samples": 1}, "--samples"),
        ({"m": (0,)}, "--m"),
        ({"weights": (1.0, 2.0), "m": (3,)}, "--weights"),
        ({"weights": (0.0,)}, "--weights"),
    ],
)
def test_config_validation(kwargs: dict, option: str) -> None:
    with pytest.raises(ConfigError) as info:
        GaussConfig(**kwargs)
    assert info.value.option == option


def test_weights_imply_m() -> None:
    assert GaussConfig(weights=(1.0, 2.0, 3.0)).m_values == (3,)
    assert GaussConfig(dim=5).m_values == (2, 5, 10)
    assert GaussConfig(dim=1).m_values == (1, 2)


def test_the_from_python_snippets_of_the_docs_run_and_match_the_cli(
    runner, tmp_path, monkeypatch, capsys
) -> None:
    import re
    from pathlib import Path

    from orlcli.cli.app import app

    docs = Path(__file__).resolve().parents[2] / "docs"
    monkeypatch.chdir(tmp_path)
    for page in ("gauss.md", "architecture.md"):
        section = (docs / page).read_text().split("## From Python", 1)[1]
        snippet = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
        exec(compile(snippet, f"docs/{page}", "exec"), {})
    assert capsys.readouterr().out == "True\n"
    cli = tmp_path / "cli"
    argv = ["gauss", "--dim", "5", "--samples", "1e4", "--seed", "1", "--no-plots", "-q"]
    result = runner.invoke(app, [*argv, "--out", str(cli)])
    assert result.exit_code == 0, result.output
    library = tmp_path / "runs" / "gauss-py"
    for csv in ("claims.csv", "rank_by_m.csv", "covariance_zw.csv"):
        assert (library / csv).read_bytes() == (cli / csv).read_bytes(), csv
