"""The whole paper in one run: Table 1, Fig. 1a-d and Fig. 2 of Heidrich-Meisner & Igel (2008).

Three pieces, each the engine of its own command with the paper's settings:

- **Table 1** (and Fig. 1a-c): one ``run_doublepole`` sweep of all three rows, CMA-ES
  over the paper's ten sigma0, random search over its twelve theta_max and eNAC over
  its 5 x 8 grid of (alpha, sigma_NAC), from theta = 0;
- **Fig. 1d**: a second sweep, eNAC at alpha = 0.01, sigma_NAC = 1, started uniformly
  within r = 0.1 of the paper's theta*;
- **Fig. 2**: ``run_landscape`` over the paper's two slices around theta*.

Both sweeps share one trial log. Fig. 1d's setting has the same label as the grid's
(alpha = 0.01, sigma_NAC = 1), so each sweep sees the log through a ``PrefixedLog``
that files its keys under ``table1/`` or ``fig1d/``. A sweep's trials are those of
``orl doublepole`` with the same options and seed (``PaperConfig.commands``).

Then the significance statements of the paper's section 4 are checked one by one on
our counts, with the paper's test (Pearson's chi-square without continuity
correction at p < .05; Fisher's exact test where the chi-square is undefined or a
count is compared with the paper's).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, make_dataclass, replace
from functools import cache
from typing import Any, ClassVar, Unpack

from orlcli.errors import ConfigError
from orlcli.experiments.doublepole import (
    Comparison,
    CurvePoint,
    DoublePoleConfig,
    DoublePoleResult,
    SettingSummary,
    TrialRow,
    run_doublepole,
)
from orlcli.experiments.landscape import LandscapeConfig, LandscapeResult, run_landscape
from orlcli.experiments.published import (
    FIG1D_ALPHA,
    FIG1D_RADIUS,
    FIG1D_SIGMA,
    LEVEL,
    PAPER_ALPHA,
    PAPER_BUDGET,
    PAPER_CMA,
    PAPER_NAC_SIGMA,
    PAPER_NAC_SUCCESSES,
    PAPER_RANDOM,
    PAPER_SIGMA0,
    PAPER_THETA_MAX,
    PAPER_TRIALS,
)
from orlcli.progress import SILENT, Phase
from orlcli.records import Table, row_of, to_json
from orlcli.sweep import SweepSettings, TrialSink

#: Fig. 2's grid points per axis: our choice, not the paper's (docs/landscape.md).
PAPER_GRID = 201
#: ``--quick``: a smoke test of every code path in seconds; its numbers are not the paper's.
QUICK_TRIALS = 3
QUICK_BUDGET = 300
QUICK_GRID = 21
QUICK_BANNER = "orl paper --quick: tiny budgets, not the paper's numbers"


@dataclass(frozen=True)
class PaperConfig:
    """Options of ``orl paper``."""

    trials: int | None = None  # trials per setting; None: 500 (the paper's), 3 with quick
    quick: bool = False  # tiny budgets and grid: a smoke test, not the paper's numbers
    cma_engine: str | None = None  # passed to ``DoublePoleConfig`` (None: its default)
    cma_active: bool = False  # CMA-ES with pycma's active update (the paper's had none)
    seed: int = 0  # run seed; both sweeps use it as ``orl doublepole --seed`` does

    RESOLVED: ClassVar[tuple[str, ...]] = ("budget", "grid", "commands")

    def __post_init__(self) -> None:
        trials = self.trials
        if trials is None:
            trials = QUICK_TRIALS if self.quick else PAPER_TRIALS
        if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= 100_000:
            raise ConfigError("trials", "an integer from 1 to 100000", trials)
        object.__setattr__(self, "trials", trials)
        if isinstance(self.seed, bool) or not 0 <= self.seed <= 2**32 - 1:
            raise ConfigError("seed", "an integer from 0 to 2^32-1", self.seed)
        self.table1_config()  # the sweeps' configs check the CMA-ES options

    @property
    def budget(self) -> int:
        return QUICK_BUDGET if self.quick else PAPER_BUDGET

    @property
    def grid(self) -> int:
        return QUICK_GRID if self.quick else PAPER_GRID

    def _cma_options(self) -> dict[str, Any]:
        # Only the fields DoublePoleConfig has, so either engine's version runs.
        known = {f.name for f in fields(DoublePoleConfig)}
        wanted = {"cma_engine": self.cma_engine, "cma_active": self.cma_active}
        return {k: v for k, v in wanted.items() if k in known and v not in (None, False)}

    def table1_config(self) -> DoublePoleConfig:
        """Table 1's three rows, eNAC from theta = 0."""
        return DoublePoleConfig(
            optimizers=("cma", "random", "nac"),
            trials=int(self.trials or 0),
            budget=self.budget,
            seed=self.seed,
            **self._cma_options(),
        )

    def fig1d_config(self) -> DoublePoleConfig:
        """Fig. 1d: eNAC near theta*."""
        return DoublePoleConfig(
            optimizers=("nac",),
            alpha=(FIG1D_ALPHA,),
            nac_sigma=(FIG1D_SIGMA,),
            start_radius=FIG1D_RADIUS,
            trials=int(self.trials or 0),
            budget=self.budget,
            seed=self.seed,
        )

    def landscape_config(self) -> LandscapeConfig:
        return LandscapeConfig(grid=self.grid, seed=self.seed)

    @property
    def commands(self) -> dict[str, list[str]]:
        """The ``orl`` command lines that give each piece alone (``--out`` aside)."""
        each = [
            "--trials",
            str(self.trials),
            "--budget",
            str(self.budget),
            "--seed",
            str(self.seed),
        ]
        cma = []
        if self.cma_engine is not None:
            cma += ["--cma-engine", self.cma_engine]
        if self.cma_active:
            cma += ["--cma-active"]
        fig1d = ["--alpha", f"{FIG1D_ALPHA:g}", "--nac-sigma", f"{FIG1D_SIGMA:g}"]
        return {
            "table1": ["doublepole", "--optimizer", "cma,random,nac", *cma, *each],
            "fig1d": [
                "doublepole",
                "--optimizer",
                "nac",
                *fig1d,
                "--start-radius",
                f"{FIG1D_RADIUS:g}",
                *each,
            ],
            "fig2": ["landscape", "--grid", str(self.grid), "--seed", str(self.seed)],
        }


class PrefixedLog:
    """One sweep's view of a shared trial log: its keys are filed under ``prefix``."""

    def __init__(self, inner: TrialSink, prefix: str) -> None:
        self.inner, self.prefix = inner, prefix

    def finished(self) -> dict[str, Any]:
        n = len(self.prefix)
        return {k[n:]: v for k, v in self.inner.finished().items() if k.startswith(self.prefix)}

    def append(self, key: str, result: Any, seconds: float | None = None) -> None:
        self.inner.append(self.prefix + key, result, seconds)


# ----------------------------------------------------------------------------- statements


@dataclass(frozen=True)
class StatementCase:
    """Row of statements.csv: one case of one of the paper's statements, tested on our counts."""

    statement: int  # the statement's number, in the order of the paper's section 4
    case: str  # what is compared, e.g. "theta_max=5 against sigma0=20"
    test: str  # "chi-square", "Fisher", or "range" (a comparison without a test)
    statistic: float | None  # the chi-square statistic (None for Fisher's test and ranges)
    p_value: float | None
    holds: bool
    reading: str  # "holds: ..." or "does not hold: ..." with the counts and the test


@dataclass(frozen=True)
class Statement:
    """One statement of the paper, the verdict on every case of it, and one sentence."""

    number: int
    claim: str  # the paper's words
    holds: bool  # every case holds
    reading: str
    cases: tuple[StatementCase, ...]


def _count(s: SettingSummary) -> str:
    return f"{s.successes}/{s.trials}"


def _p(p: float | None) -> str:
    return "n/a" if p is None else f"{p:.2g}"


def paper_test(a: SettingSummary, b: SettingSummary) -> tuple[str, float | None, float]:
    """The paper's chi-square test of two counts (Fisher's where it is undefined)."""
    from orlcli.stats import two_proportions

    chi2, chi2_p, fisher_p = two_proportions(a.successes, a.trials, b.successes, b.trials)
    if chi2_p is None:
        return "Fisher", None, fisher_p
    return "chi-square", chi2, chi2_p


def _test_text(test: str, statistic: float | None, p: float) -> str:
    if statistic is None:
        return f"{test} p = {_p(p)}"
    return f"chi2 = {statistic:.3g}, p = {_p(p)}"


def _verdict(holds: bool) -> str:
    return "holds" if holds else "does not hold"


def better_case(
    number: int, case: str, a: SettingSummary, b: SettingSummary, a_name: str, b_name: str
) -> StatementCase:
    """Whether ``a`` succeeds significantly more often than ``b``."""
    test, statistic, p = paper_test(a, b)
    holds = a.success_rate > b.success_rate and p < LEVEL
    reading = (
        f"{_verdict(holds)}: {a_name} {_count(a)} against {b_name} {_count(b)}, "
        f"{_test_text(test, statistic, p)}"
    )
    return StatementCase(number, case, test, statistic, p, holds, reading)


def all_better_case(
    number: int,
    case: str,
    pairs: Sequence[tuple[str, SettingSummary, SettingSummary]],
    a_name: Callable[[SettingSummary], str],
    b_name: Callable[[SettingSummary], str],
) -> StatementCase:
    """Whether every ``(label, a, b)`` pair has ``a`` significantly better; the weakest shown."""
    checked = [
        (label, better_case(number, label, a, b, a_name(a), b_name(b))) for label, a, b in pairs
    ]
    failing = [(label, c) for label, c in checked if not c.holds]
    shown = failing or checked
    _, weakest = max(shown, key=lambda lc: -1.0 if lc[1].p_value is None else lc[1].p_value)
    if len(failing) == len(checked):
        reading = (
            f"does not hold in any of the {len(checked)} comparisons; the weakest, "
            f"{weakest.reading.split(': ', 1)[1]}"
        )
    elif failing:
        names = [label for label, _ in failing]
        where = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
        reading = (
            f"does not hold in {len(failing)} of {len(checked)} comparisons ({where}); "
            f"the weakest, {weakest.reading.split(': ', 1)[1]}"
        )
    else:
        reading = (
            f"holds in all {len(checked)} comparisons; the weakest, "
            f"{weakest.reading.split(': ', 1)[1]}"
        )
    return StatementCase(
        number, case, weakest.test, weakest.statistic, weakest.p_value, not failing, reading
    )


def consistent_case(
    number: int, case: str, successes: int, trials: int, paper: int, of: int
) -> StatementCase:
    """Whether our count is consistent with the paper's (Fisher's exact test, p >= .05)."""
    from orlcli.stats import two_proportions

    p = two_proportions(successes, trials, paper, of)[2]
    holds = p >= LEVEL
    differ = "no significant difference" if holds else "significantly different"
    reading = (
        f"{_verdict(holds)}: ours {successes}/{trials} against the paper's {paper}/{of}, "
        f"Fisher p = {_p(p)} ({differ})"
    )
    return StatementCase(number, case, "Fisher", None, p, holds, reading)


def homogeneity(rows: Sequence[SettingSummary]) -> tuple[float | None, float | None]:
    """Chi-square test that every setting has the same success rate (None if undefined)."""
    import numpy as np
    from scipy import stats

    table = np.array([[r.successes, r.trials - r.successes] for r in rows])
    if np.any(table.sum(axis=0) == 0):
        return None, None
    chi2, p, _, _ = stats.chi2_contingency(table, correction=False)
    return float(chi2), float(p)


CLAIMS = {
    1: "For theta_max in {5, 10, 15} random weight guessing succeeds significantly more "
    "frequently (chi2-test, p < .05) to balance the poles compared to the CMA-ES with the "
    "worst hyperparameter choice sigma = 20.",
    2: "For all other values of theta_max (except theta_max in {5, 20}) the purely random search "
    "performed significantly worse (chi2 test, p < .05) than the CMA-ES regardless of the "
    "choice of initial global step size sigma.",
    3: "The CMA-ES is always significantly better than the episodic NAC.",
    4: "The performance of the CMA-ES is comparatively independent of the choice of the "
    "initial step size.",
    5: "Random weight guessing requires that the search intervals fit the problem. If the "
    "boundaries are too large, it will not sample a good solution, if they are too small, "
    "there might be no good solutions in the parameter ranges at all.",
    6: "The episodic NAC never managed to balance the poles, except for (alpha = 0.001, "
    "sigma_NAC = 100), and (alpha = 0.01, sigma_NAC = 50), where it found a solution in 1 and "
    "2 out of 500 trials, respectively.",
    7: "When initializing the policy parameters close to the difficult global optimum shown in "
    "Fig. 2 the NAC works very efficiently, see Fig. 1 d).",
}


def sigma(r: SettingSummary) -> str:
    return f"CMA-ES sigma0={r.value:g}"


def box(r: SettingSummary) -> str:
    return f"random theta_max={r.value:g}"


def enac(r: SettingSummary) -> str:
    return f"eNAC alpha={r.value:g} sigma_NAC={r.nac_sigma:g}"


def _rate_range(rows: Sequence[SettingSummary]) -> tuple[float, float]:
    rates = [r.success_rate for r in rows]
    return min(rates), max(rates)


def check_statements(
    rows: Sequence[SettingSummary], near_optimum: SettingSummary
) -> tuple[Statement, ...]:
    """Every statement of the paper's section 4 on our Table 1 and Fig. 1d counts."""
    cma = {r.value: r for r in rows if r.optimizer == "cma"}
    rnd = {r.value: r for r in rows if r.optimizer == "random"}
    nac = {(r.value, r.nac_sigma): r for r in rows if r.optimizer == "nac"}
    cases: dict[int, list[StatementCase]] = {n: [] for n in CLAIMS}

    for t in (5.0, 10.0, 15.0):
        cases[1].append(
            better_case(
                1,
                f"theta_max={t:g} against sigma0=20",
                rnd[t],
                cma[20.0],
                box(rnd[t]),
                sigma(cma[20.0]),
            )
        )
    worst = min(cma.values(), key=lambda r: r.successes)
    is_worst = cma[20.0].successes == worst.successes
    cases[1].append(
        StatementCase(
            1,
            "sigma0=20 is CMA-ES's worst setting",
            "range",
            None,
            None,
            is_worst,
            f"{_verdict(is_worst)}: the fewest successes are {_count(worst)} at sigma0="
            f"{worst.value:g}; sigma0=20 has {_count(cma[20.0])}",
        )
    )

    for t in (v for v in PAPER_THETA_MAX if v not in (5.0, 10.0, 15.0, 20.0)):
        pairs = [(f"sigma0={s:g}", cma[s], rnd[t]) for s in PAPER_SIGMA0]
        cases[2].append(
            all_better_case(2, f"theta_max={t:g} against every sigma0", pairs, sigma, box)
        )

    for s in PAPER_SIGMA0:
        pairs = [
            (f"alpha={a:g} sigma_NAC={n:g}", cma[s], nac[(a, n)])
            for a in PAPER_ALPHA
            for n in PAPER_NAC_SIGMA
        ]
        cases[3].append(
            all_better_case(3, f"sigma0={s:g} against every eNAC setting", pairs, sigma, enac)
        )

    low, high = _rate_range(list(cma.values()))
    r_low, r_high = _rate_range(list(rnd.values()))
    chi2, p = homogeneity(list(cma.values()))
    narrower = high - low < r_high - r_low
    paper_cma = [PAPER_CMA[v] / PAPER_TRIALS for v in PAPER_SIGMA0 if v in PAPER_CMA]
    paper_rnd = [PAPER_RANDOM[v] / PAPER_TRIALS for v in PAPER_THETA_MAX]
    cases[4].append(
        StatementCase(
            4,
            "spread of CMA-ES's rates over sigma0 against random search's over theta_max",
            "range; chi-square of equal rates",
            chi2,
            p,
            narrower,
            f"{_verdict(narrower)}: CMA-ES's success rates span {low:.3f}-{high:.3f} over the "
            f"{len(cma)} step sizes (a spread of {high - low:.3f}; chi2 = "
            f"{'n/a' if chi2 is None else f'{chi2:.3g}'}, p = {_p(p)} for equal rates), random "
            f"search's {r_low:.3f}-{r_high:.3f} over the {len(rnd)} boxes (a spread of "
            f"{r_high - r_low:.3f}); the paper's legible counts span {min(paper_cma):.3f}-"
            f"{max(paper_cma):.3f} and {min(paper_rnd):.3f}-{max(paper_rnd):.3f}",
        )
    )

    best = max(rnd.values(), key=lambda r: r.successes)
    small = max((rnd[t] for t in PAPER_THETA_MAX if t <= 1.0), key=lambda r: r.successes)
    cases[5].append(
        better_case(
            5,
            f"too small: best theta_max={best.value:g} against the best theta_max <= 1",
            best,
            small,
            box(best),
            box(small),
        )
    )
    cases[5].append(
        better_case(
            5,
            f"too large: best theta_max={best.value:g} against theta_max=50",
            best,
            rnd[50.0],
            box(best),
            box(rnd[50.0]),
        )
    )

    for (a, n), paper in PAPER_NAC_SUCCESSES.items():
        r = nac[(a, n)]
        case = f"alpha={a:g} sigma_NAC={n:g}"
        cases[6].append(consistent_case(6, case, r.successes, r.trials, paper, PAPER_TRIALS))
    others = [r for key, r in nac.items() if key not in PAPER_NAC_SUCCESSES]
    cases[6].append(
        consistent_case(
            6,
            f"the other {len(others)} settings, pooled",
            sum(r.successes for r in others),
            sum(r.trials for r in others),
            0,
            PAPER_TRIALS * len(others),
        )
    )

    start = nac[(FIG1D_ALPHA, FIG1D_SIGMA)]
    near = better_case(
        7,
        f"from within r={FIG1D_RADIUS:g} of theta* against from theta=0, alpha="
        f"{FIG1D_ALPHA:g} sigma_NAC={FIG1D_SIGMA:g}",
        near_optimum,
        start,
        "eNAC near theta*",
        "eNAC from theta=0",
    )
    median = near_optimum.episodes_median_solved
    if median is not None:
        near = replace(near, reading=f"{near.reading}; median {median:g} episodes to success")
    cases[7].append(near)

    out = []
    for number, claim in CLAIMS.items():
        mine = tuple(cases[number])
        holds = all(c.holds for c in mine)
        held = sum(c.holds for c in mine)
        reading = f"{_verdict(holds)} ({held} of {len(mine)} cases hold)"
        out.append(Statement(number, claim, holds, reading, mine))
    return tuple(out)


# ----------------------------------------------------------------------------- the result


@cache
def in_sweep(record_type: type) -> type:
    """``record_type`` with a first column ``sweep`` naming its sweep (``table1`` or ``fig1d``)."""
    columns = [("sweep", str), *((f.name, f.type) for f in fields(record_type))]
    return make_dataclass(f"Sweep{record_type.__name__}", columns, frozen=True)


def _swept(sweep: str, record_type: type, records: Sequence[Any]) -> list[Any]:
    row = in_sweep(record_type)
    return [row(sweep, *row_of(r)) for r in records]


@dataclass(frozen=True)
class PaperResult:
    config: PaperConfig
    table1: DoublePoleResult  # Table 1's three rows, Fig. 1a-c
    fig1d: DoublePoleResult  # eNAC near theta*
    landscape: LandscapeResult  # Fig. 2
    statements: tuple[Statement, ...]

    def differs_from_paper(self) -> list[SettingSummary]:
        """Table 1's settings whose count differs from the paper's at the 5% level (Fisher)."""
        return [
            s
            for s in self.table1.settings
            if s.paper_p_value is not None and s.paper_p_value < LEVEL
        ]

    def tables(self) -> tuple[Table, ...]:
        """Table 1 and Fig. 1d beside the paper, the tests, every trial, Fig. 1's and 2's data."""
        trials = _swept("table1", TrialRow, [t.row() for t in self.table1.trials])
        trials += _swept("fig1d", TrialRow, [t.row() for t in self.fig1d.trials])
        curves = [
            p
            for sweep, result in (("table1", self.table1), ("fig1d", self.fig1d))
            for p in _swept(sweep, CurvePoint, [p for c in result.curves for p in c.points()])
        ]
        cases = [c for s in self.statements for c in s.cases]
        return (
            Table("table1.csv", SettingSummary, self.table1.settings),
            Table("fig1d.csv", SettingSummary, self.fig1d.settings),
            Table("comparisons.csv", Comparison, self.table1.comparisons),
            Table("statements.csv", StatementCase, cases),
            Table("trials.csv", in_sweep(TrialRow), trials),
            Table("curves.csv", in_sweep(CurvePoint), curves),
            *self.landscape.tables(),
        )

    def results(self) -> dict[str, Any]:
        """summary.json ``results``; the comparisons and trials are in their CSVs."""

        def sweep(result: DoublePoleResult) -> dict[str, Any]:
            full = result.results()
            return {"settings": full["settings"], "totals": full["totals"]}

        held = sum(s.holds for s in self.statements)
        return {
            "quick": QUICK_BANNER if self.config.quick else None,
            "trials": self.config.trials,
            "budget": self.config.budget,
            "commands": self.config.commands,
            "table1": sweep(self.table1),
            "fig1d": {**sweep(self.fig1d), "start_radius": self.fig1d.config.start_radius},
            "landscape": self.landscape.results(),
            "statements": [to_json(s) for s in self.statements],
            "statements_holding": held,
            "differs_from_paper": [s.label for s in self.differs_from_paper()],
        }


def run_paper(config: PaperConfig, **sweep: Unpack[SweepSettings]) -> PaperResult:
    """Table 1, Fig. 1d and Fig. 2, then the paper's statements checked on our counts.

    ``sweep``'s log is the run's one trial log; finished trials in it are reused, not rerun.
    """
    progress = sweep.get("progress", SILENT)
    log = sweep.get("log")

    def piece_sweep(name: str, prefix: str) -> SweepSettings:
        log_piece = None if log is None else PrefixedLog(log, prefix)
        return {**sweep, "progress": Phase(progress, name), "log": log_piece}

    table1, fig1d = (
        run_doublepole(piece_config(), **piece_sweep(name, prefix))
        for piece_config, name, prefix in (
            (config.table1_config, "Table 1", "table1/"),
            (config.fig1d_config, "Fig. 1d", "fig1d/"),
        )
    )
    landscape = run_landscape(config.landscape_config(), progress=Phase(progress, "Fig. 2"))
    statements = check_statements(table1.settings, fig1d.settings[0])
    return PaperResult(config, table1, fig1d, landscape, statements)
