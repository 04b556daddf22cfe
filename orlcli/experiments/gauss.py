"""Monte Carlo and exact checks of the Gaussian facts of assignment part 1.1.

Every fact of the assignment's part 1.1 (see docs/gauss.md) becomes one or more ``Claim`` rows:
what theory says, what was observed, the tolerance, and the verdict.

Tolerances are statistical, not fixed epsilons: a sample mean or covariance
entry may deviate from theory by at most ``K_SE`` standard errors (a true entry
fails with probability 5.7e-7), and a Kolmogorov-Smirnov distance by at most
its critical value at level ``KS_ALPHA``. ``false_alarm_bound`` adds these up
(a union bound) over every entry checked, so a run reports how likely a false
"failed" verdict was.
Ranks come from the SVD: singular values above ``max(shape) * eps * s_max``
count (numpy's ``matrix_rank`` rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from orlcli.errors import ConfigError, check_range
from orlcli.progress import SILENT, Progress
from orlcli.records import Table, to_json
from orlcli.seeding import child_sequences, generator

#: Allowed deviation of a sample moment, in standard errors.
K_SE = 5.0
#: Level of the Kolmogorov-Smirnov normality checks.
KS_ALPHA = 1e-6
#: Random vectors a drawn for the exact rank / eigenvector claims.
A_DRAWS = 100
#: Independent draws of sum x_i x_i^T per m for the rank claim.
RANK_DRAWS = 200
#: Samples generated per chunk, to keep memory flat for large --samples.
CHUNK = 20_000


@dataclass(frozen=True)
class GaussConfig:
    """Options of ``orl gauss``."""

    dim: int = 5  # n, the dimension of the random vectors
    m: tuple[
        int, ...
    ] = ()  # numbers of vectors summed; empty = (n//2, n, 2n), covering m<n and m>=n
    samples: int = 100_000  # Monte Carlo samples of z and z_w per m
    weights: tuple[float, ...] = ()  # w_i for z_w; empty = random positive (Unif(0.1, 1)) per m
    seed: int = 0  # run seed; every draw derives from it

    RESOLVED: ClassVar[tuple[str, ...]] = ("m_values",)

    def __post_init__(self) -> None:
        check_range("dim", self.dim, 1, 200, "an integer from 1 to 200")
        check_range("samples", self.samples, 2, 10_000_000, "an integer from 2 to 10000000")
        for m in self.m:
            check_range("m", m, 1, 1000, "integers from 1 to 1000")
        if len(set(self.m)) != len(self.m):
            listed = ",".join(map(str, self.m))
            raise ConfigError("m", "distinct integers (each m is checked once)", listed)
        if self.weights:
            if not all(math.isfinite(w) for w in self.weights) or not any(self.weights):
                raise ConfigError("weights", "finite numbers, not all zero", list(self.weights))
            if self.m and any(m != len(self.weights) for m in self.m):
                raise ConfigError(
                    "weights",
                    f"one weight per summed vector ({len(self.weights)} given)",
                    f"--m {','.join(map(str, self.m))}",
                )

    @property
    def m_values(self) -> tuple[int, ...]:
        """The m values checked: given, implied by --weights, or (n//2, n, 2n)."""
        if self.m:
            return tuple(self.m)
        if self.weights:
            return (len(self.weights),)
        return tuple(sorted({max(1, self.dim // 2), self.dim, 2 * self.dim}))


@dataclass(frozen=True)
class Claim:
    """One checked statement: ``passed`` iff ``|observed - theory| <= tolerance``."""

    id: str
    statement: str
    theory: float
    observed: float
    tolerance: float
    passed: bool


def check_close(
    claim_id: str, statement: str, theory: float, observed: float, tolerance: float
) -> Claim:
    passed = bool(abs(observed - theory) <= tolerance)
    return Claim(claim_id, statement, float(theory), float(observed), float(tolerance), passed)


def svd_rank(matrix: np.ndarray) -> int:
    """Rank by SVD: singular values above ``max(shape) * eps * s_max``."""
    singular = np.linalg.svd(matrix, compute_uv=False)
    if singular.size == 0 or singular[0] == 0.0:
        return 0
    threshold = max(matrix.shape) * np.finfo(matrix.dtype).eps * singular[0]
    return int(np.sum(singular > threshold))


def ks_critical(n_samples: int, alpha: float = KS_ALPHA) -> float:
    """Asymptotic critical value of the one-sample KS distance at level ``alpha``."""
    return math.sqrt(-0.5 * math.log(alpha / 2.0) / n_samples)


def check_gaussian_sample(
    label: str, samples: np.ndarray, covariance: np.ndarray, direction: np.ndarray
) -> list[Claim]:
    """Claims that ``samples`` (N x n) come from N(0, covariance), with 5-SE tolerances.

    Mean entries have SE sqrt(C_jj/N); covariance entries have SE
    sqrt((C_jk^2 + C_jj C_kk)/N) (Isserlis); the projection on ``direction``
    is KS-tested against its theoretical normal law.
    """
    from scipy import stats

    n_samples = samples.shape[0]
    mean = samples.mean(axis=0)
    mean_se = np.sqrt(np.diag(covariance) / n_samples)
    worst_mean = int(np.argmax(np.abs(mean) / mean_se))
    centred = samples - mean
    empirical = centred.T @ centred / (n_samples - 1)
    diag = np.diag(covariance)
    cov_se = np.sqrt((covariance**2 + np.outer(diag, diag)) / n_samples)
    z_scores = np.abs(empirical - covariance) / cov_se
    on_diag = np.eye(len(diag), dtype=bool)
    j = int(np.argmax(np.where(on_diag, z_scores, -1.0).diagonal()))
    claims = [
        check_close(
            f"{label}.mean",
            f"{label}: every mean entry is 0 (worst entry {worst_mean + 1})",
            0.0,
            mean[worst_mean],
            K_SE * mean_se[worst_mean],
        ),
        check_close(
            f"{label}.variance",
            f"{label}: every variance is {diag[j]:g} (worst entry {j + 1})",
            diag[j],
            empirical[j, j],
            K_SE * cov_se[j, j],
        ),
    ]
    if len(diag) > 1:
        off = np.where(on_diag, -1.0, z_scores)
        r, c = np.unravel_index(int(np.argmax(off)), off.shape)
        claims.append(
            check_close(
                f"{label}.covariance",
                f"{label}: every covariance off the diagonal is {covariance[r, c]:g}"
                f" (worst entry {r + 1},{c + 1})",
                covariance[r, c],
                empirical[r, c],
                K_SE * cov_se[r, c],
            )
        )
    scale = math.sqrt(float(direction @ covariance @ direction))
    distance = stats.kstest(samples @ direction / scale, "norm").statistic
    claims.append(
        check_close(
            f"{label}.normal",
            f"{label}: a projection is normal (KS distance, level {KS_ALPHA:g})",
            0.0,
            distance,
            ks_critical(n_samples),
        )
    )
    return claims


@dataclass(frozen=True)
class SumSamples:
    """Draws of z = sum x_i and z_w = sum w_i x_i for one m, and what the figures need."""

    m: int
    weights: np.ndarray
    z: np.ndarray
    z_w: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class RankPoint:
    """Row of rank_by_m.csv: the rank of sum_{i<=m} x_i x_i^T, beside min(m, n)."""

    m: int
    rank: int
    min_m_n: int


@dataclass(frozen=True)
class CovarianceEntry:
    """Row of covariance_zw.csv: one entry (1-based row, col) of Cov(z_w), observed and theory."""

    m: int
    row: int
    col: int
    empirical: float
    theory: float


@dataclass(frozen=True)
class GaussResult:
    config: GaussConfig
    claims: list[Claim]
    a: np.ndarray  # the random vector a of the first claims
    sums: list[SumSamples]
    rank_curve: list[tuple[int, int]]  # (m, rank of sum_{i<=m} x_i x_i^T) for m = 1..2n
    empirical_cov_zw: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def all_passed(self) -> bool:
        return all(c.passed for c in self.claims)

    def rank_points(self) -> list[RankPoint]:
        n = self.config.dim
        return [RankPoint(m, r, min(m, n)) for m, r in self.rank_curve]

    def covariance_entries(self) -> list[CovarianceEntry]:
        n = self.config.dim
        return [
            CovarianceEntry(
                s.m,
                i + 1,
                j + 1,
                float(self.empirical_cov_zw[s.m][i, j]),
                float(s.weights @ s.weights) if i == j else 0.0,
            )
            for s in self.sums
            for i in range(n)
            for j in range(n)
        ]

    def tables(self) -> tuple[Table, ...]:
        return (
            Table("claims.csv", Claim, self.claims),
            Table("rank_by_m.csv", RankPoint, self.rank_points()),
            Table("covariance_zw.csv", CovarianceEntry, self.covariance_entries()),
        )

    def results(self) -> dict[str, Any]:
        """The ``results`` block of summary.json."""
        return {
            "claims": [to_json(c) for c in self.claims],
            "all_passed": self.all_passed,
            "dim": self.config.dim,
            "m": list(self.config.m_values),
            "weights": {str(s.m): s.weights.tolist() for s in self.sums},
            "rank_by_m": [to_json(p) for p in self.rank_points()],
            "false_alarm_bound": false_alarm_bound(self.config),
            "tolerance_rule": f"{K_SE:g} standard errors per moment; KS at level {KS_ALPHA:g}; "
            "SVD rank threshold max(shape)*eps*s_max",
        }


def draw_sums(
    rng: np.random.Generator,
    n: int,
    m: int,
    samples: int,
    weights: np.ndarray,
    progress: Progress = SILENT,
) -> tuple[np.ndarray, np.ndarray]:
    """``samples`` draws of z and z_w, generated in chunks so memory stays flat."""
    z = np.empty((samples, n))
    z_w = np.empty((samples, n))
    for start in range(0, samples, CHUNK):
        stop = min(start + CHUNK, samples)
        x = rng.standard_normal((stop - start, m, n))
        z[start:stop] = x.sum(axis=1)
        z_w[start:stop] = np.einsum("i,kij->kj", weights, x)
        progress.advance(stop - start)
    return z, z_w


def _vector_claims(rng: np.random.Generator, n: int) -> tuple[list[Claim], np.ndarray]:
    from scipy.optimize import minimize_scalar

    draws = rng.standard_normal((A_DRAWS, n))
    a = draws[0]
    ranks = [svd_rank(np.outer(v, v)) for v in draws]
    residuals = [
        np.linalg.norm(np.outer(v, v) @ v - (v @ v) * v) / np.linalg.norm(v) ** 3 for v in draws
    ]
    squared_norm = float(a @ a)
    top_eigenvalue = float(np.linalg.eigvalsh(np.outer(a, a))[-1])
    scalar = float(a[0])
    # Maximise log L(v) = -0.5 log(2 pi v) - a^2 / (2 v) over log v, so the search is scale-free.
    fit = minimize_scalar(
        lambda u: 0.5 * u + scalar**2 / (2.0 * math.exp(u)),
        bounds=(math.log(scalar**2) - 10, math.log(scalar**2) + 10),
        method="bounded",
        options={"xatol": 1e-10},
    )
    argmax = math.exp(fit.x)
    claims = [
        check_close(
            "aaT.rank",
            f"rank(aaᵀ) = 1 (fraction of {A_DRAWS} random a in ℝ{superscript(n)} with SVD rank 1)",
            1.0,
            float(np.mean(np.equal(ranks, 1))),
            0.0,
        ),
        check_close(
            "aaT.eigenvector",
            f"a is an eigenvector of aaᵀ (max ‖Ca − ‖a‖²a‖ / ‖a‖³ over {A_DRAWS} a)",
            0.0,
            float(max(residuals)),
            1e-12,
        ),
        check_close(
            "aaT.eigenvalue",
            "its eigenvalue is ‖a‖² (largest eigenvalue of aaᵀ, first a)",
            squared_norm,
            top_eigenvalue,
            1e-10 * squared_norm,
        ),
        check_close(
            "likelihood.argmax",
            f"N(0, σ²) likelihood of a = {scalar:.4g} is maximal at σ² = a²",
            scalar**2,
            argmax,
            1e-6 * scalar**2,
        ),
    ]
    return claims, a


_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def superscript(value: int) -> str:
    """``value`` in superscript digits (ℝ⁵ reads as R to the 5 in plain text)."""
    return str(value).translate(_SUPERSCRIPTS)


def _rank_claim(rng: np.random.Generator, n: int, m: int) -> Claim:
    hits = 0
    for _ in range(RANK_DRAWS):
        x = rng.standard_normal((m, n))
        hits += svd_rank(x.T @ x) == min(m, n)
    return check_close(
        f"scatter.rank[m={m}]",
        f"rank(Σᵢ xᵢxᵢᵀ) = min(m, n) = {min(m, n)} (fraction of {RANK_DRAWS} draws)",
        1.0,
        hits / RANK_DRAWS,
        0.0,
    )


def run_gauss(config: GaussConfig, *, workers: int = 1, progress: Progress = SILENT) -> GaussResult:
    """Check every claim; the same config (seed included) gives the same numbers.

    One process does it all (``workers`` is accepted for the common engine signature).
    """
    n = config.dim
    m_values = config.m_values
    vector_seq, rank_seq, *m_seqs = child_sequences(config.seed, 2 + len(m_values))
    progress.start(f"samples of z and z_w, n = {n}", config.samples * len(m_values))
    claims, a = _vector_claims(generator(vector_seq), n)
    sums: list[SumSamples] = []
    empirical_cov: dict[int, np.ndarray] = {}
    for m, seq in zip(m_values, m_seqs, strict=True):
        rng = generator(seq)
        weights = (
            np.array(config.weights, dtype=float)
            if config.weights
            else rng.uniform(0.1, 1.0, size=m)
        )
        direction = rng.standard_normal(n)
        direction /= np.linalg.norm(direction)
        z, z_w = draw_sums(rng, n, m, config.samples, weights, progress)
        identity = np.eye(n)
        claims += check_gaussian_sample(f"z[m={m}]", z, m * identity, direction)
        claims += check_gaussian_sample(
            f"z_w[m={m}]", z_w, float(weights @ weights) * identity, direction
        )
        claims.append(_rank_claim(rng, n, m))
        sums.append(SumSamples(m, weights, z, z_w, direction))
        centred = z_w - z_w.mean(axis=0)
        empirical_cov[m] = centred.T @ centred / (config.samples - 1)
    rank_rng = generator(rank_seq)
    curve = []
    for m in range(1, 2 * n + 1):
        x = rank_rng.standard_normal((m, n))
        curve.append((m, svd_rank(x.T @ x)))
    return GaussResult(config, claims, a, sums, curve, empirical_cov)


def false_alarm_bound(config: GaussConfig) -> float:
    """Union bound on the chance that some true moment claim fails by sampling noise alone."""
    from scipy import stats

    n = config.dim
    entries_per_sample = n + n + n * (n - 1) // 2  # means, variances, covariances
    per_entry = 2.0 * stats.norm.sf(K_SE)
    samples_checked = 2 * len(config.m_values)  # z and z_w per m
    return samples_checked * (entries_per_sample * per_entry + KS_ALPHA)
