"""The `orl riverswim` engine: CE-OPO on RiverSwim, several runs per variant, and the comparison.

``run_riverswim(config)`` runs ``config.runs`` independent CE-OPO runs per variant,
each a trial of ``orlcli.sweep.run_sweep`` keyed ``<variant>-<run>`` (e.g.
``standard-3``), so an interrupted sweep resumes from its trial log. It returns a
``RiverSwimResult``: the true Q* and pi*, every run's ``RunRecord`` (metrics on the
recording grid, settle time, solver figures, visit counts) and, when both variants
ran, the part (iii) comparison with confidence intervals and tests.

Seeding: run ``i`` of variant ``v`` uses child ``i`` of stream ``VARIANTS.index(v)``
of ``config.seed`` (``orlcli.seeding.child_sequences``). A variant's runs are
therefore the same whether it runs alone or beside the other, and whatever the
number of workers or wherever they run.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Unpack

import numpy as np

from orlcli.envs.riverswim import ACTION_NAMES, VARIANTS, noisy_pair, riverswim_model
from orlcli.errors import ConfigError, check_range
from orlcli.experiments.verdicts import (
    RIVERSWIM_SETTLE_NOTE,
    riverswim_difference,
    riverswim_overall,
)
from orlcli.records import Table, to_json
from orlcli.stats import mann_whitney, mean_sd_ci, welch
from orlcli.sweep import SweepSettings, run_sweep

METRICS = ("q_error", "policy_diff", "return_loss")
#: The most recorded times a run may keep (the grid's memory is the only part that grows).
MAX_RECORDED_TIMES = 1_000_000
#: The most recorded times over all runs of all variants (= rows of metrics.csv, ~0.25 GB).
MAX_TOTAL_RECORDS = 10_000_000
# Upper bounds of the inputs. Each step solves an S x S linear system (Gaussian elimination,
# S^3/3 flops) about 1.65 times: at S = 1000 that is ~0.4 s per step and ~100 MB per worker
# (the true and the empirical model, S x 2 x S doubles each, plus scratch); S = 20000 would
# need ~20 GB. Solving the true model once per worker takes ~3 s at S = 1000.
MAX_STATES = 1000
MAX_HORIZON = 1_000_000_000
MAX_RUNS = 10_000
#: The most runs x variants x states: summary.json keeps each run's visit counts (S x 2).
MAX_RUN_STATES = 2_000_000
#: gamma at most this: beyond it I - gamma P is too close to singular for an exact solve
#: in double precision (its condition number grows like 1 / (1 - gamma)).
MAX_GAMMA = 0.999999
#: The largest smoothing pseudo-count: far above any count a run can reach (T <= 1e9),
#: and alpha * S stays finite.
MAX_ALPHA = 1e9
#: Significance level of the part (iii) tests.
ALPHA_TEST = 0.05


# ---------------------------------------------------------------------------------------------
# Configuration


@dataclass(frozen=True)
class RecordSpec:
    """When metrics are recorded: ``log`` log-spaced times in 1..T, plus every ``every``-th step.

    Written ``log:N`` or ``every:K`` or both, comma-separated (``log:200,every:10000``).
    The last step T is always recorded. Log-spaced times are ``round(T**(i/(N-1)))``,
    i = 0..N-1, with duplicates removed, so early on there are fewer than N distinct times.
    """

    log: int | None = 200
    every: int | None = None

    @property
    def text(self) -> str:
        parts = []
        if self.log is not None:
            parts.append(f"log:{self.log}")
        if self.every is not None:
            parts.append(f"every:{self.every}")
        return ",".join(parts)

    def times(self, horizon: int) -> np.ndarray:
        grid = [np.array([horizon], dtype=np.int64)]
        if self.log is not None:
            grid.append(np.round(np.geomspace(1, horizon, self.log)).astype(np.int64))
        if self.every is not None and self.every <= horizon:
            grid.append(np.arange(self.every, horizon + 1, self.every, dtype=np.int64))
        return np.unique(np.concatenate(grid))

    def size_bound(self, horizon: int) -> int:
        return 1 + (self.log or 0) + (horizon // self.every if self.every else 0)


RECORD_ACCEPTS = (
    "'log:N' (N log-spaced times, 2 <= N <= 1e6), 'every:K' (every K-th step, 1 <= K <= 1e9) "
    "or both, e.g. log:200,every:10000"
)


def _parse_int(text: str) -> int:
    raw = text.strip().replace("_", "")
    try:
        return int(raw)
    except ValueError:
        value = float(raw)  # ValueError propagates
        if not math.isfinite(value) or value != int(value):
            raise ValueError(text) from None
        return int(value)


def parse_record(text: str) -> RecordSpec:
    """Parse ``--record``; raise ``ConfigError('record', ...)`` naming what it accepts."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError("record", RECORD_ACCEPTS, text)
    found: dict[str, int] = {}
    for part in text.split(","):
        key, sep, value = part.strip().partition(":")
        key = key.strip().lower()
        if not sep or key not in ("log", "every") or key in found:
            raise ConfigError("record", RECORD_ACCEPTS, text)
        try:
            number = _parse_int(value)
        except ValueError:
            raise ConfigError("record", RECORD_ACCEPTS, text) from None
        low, high = (2, MAX_RECORDED_TIMES) if key == "log" else (1, MAX_HORIZON)
        if not low <= number <= high:
            raise ConfigError("record", RECORD_ACCEPTS, text)
        found[key] = number
    return RecordSpec(log=found.get("log"), every=found.get("every"))


def _num(n: int) -> str:
    """1000 -> '1000', 1_000_000_000 -> '1e9': how the bounds read in messages."""
    return str(n) if n < 100_000 else f"{n:.0e}".replace("e+0", "e").replace("e+", "e")


def _check_int(field: str, value: object, low: int, high: int, example: str = "") -> None:
    """An int (not a bool) in low..high, else ``ConfigError(field, ...)``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(field, f"an integer from {low} to {_num(high)}{example}", value)


@dataclass(frozen=True)
class RiverSwimConfig:
    """Everything `orl riverswim` computes from, the seed included. Validated on construction.

    Fields: ``states`` S in 2..1000; ``gamma`` in (0, 0.999999]; ``epsilon`` in [0, 1];
    ``alpha`` in [0, 1e9] (smoothing); ``horizon`` T in 1..1e9 steps per run; ``variants``,
    each of ``standard`` / ``uniform-reward`` at most once; ``runs`` in 1..10000 per
    variant; ``record`` the recording grid (see ``RecordSpec``); ``seed`` in 0..2^32-1.
    Runs x variants x recorded times is at most 1e7 and runs x variants x states at most
    2e6, so memory and output stay bounded.
    """

    states: int = 4  # S, the number of states
    gamma: float = 0.98  # discount
    epsilon: float = 0.15  # exploration rate of the epsilon-greedy behaviour
    alpha: float = 0.1  # smoothing pseudo-count of P^ and R^
    horizon: int = 1_000_000  # T, steps per run
    variants: tuple[str, ...] = ("standard",)  # which reward variants run
    runs: int = 10  # independent runs per variant
    record: str = "log:200"  # when metrics are recorded (RecordSpec syntax)
    seed: int = 0  # run seed; every run's stream derives from it

    def __post_init__(self) -> None:
        _check_int("states", self.states, 2, MAX_STATES)
        if not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= MAX_GAMMA):
            raise ConfigError("gamma", f"a discount above 0 and at most {MAX_GAMMA}", self.gamma)
        if not (isinstance(self.epsilon, (int, float)) and 0.0 <= self.epsilon <= 1.0):
            raise ConfigError("epsilon", "a probability in [0, 1]", self.epsilon)
        if not (isinstance(self.alpha, (int, float)) and 0.0 <= self.alpha <= MAX_ALPHA):
            raise ConfigError("alpha", f"a number from 0 to {MAX_ALPHA:g}", self.alpha)
        _check_int("horizon", self.horizon, 1, MAX_HORIZON, " (e.g. 1e6)")
        _check_int("runs", self.runs, 1, MAX_RUNS)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ConfigError("seed", "an integer from 0 to 2^32 - 1", self.seed)
        check_range("seed", self.seed, 0, 2**32 - 1, "an integer from 0 to 2^32 - 1")
        variants = tuple(self.variants)
        if not variants:
            raise ConfigError("variant", f"one or more of {', '.join(VARIANTS)}", "none")
        for v in variants:
            if v not in VARIANTS:
                raise ConfigError("variant", f"one of {', '.join(VARIANTS)}", v)
        if len(set(variants)) != len(variants):
            raise ConfigError("variant", "each variant at most once", ",".join(variants))
        object.__setattr__(self, "variants", variants)
        n_runs = self.runs * len(variants)
        if n_runs * self.states > MAX_RUN_STATES:
            most = MAX_RUN_STATES // (len(variants) * self.states)
            raise ConfigError(
                "runs",
                f"runs x variants x states at most {_num(MAX_RUN_STATES)} (summary.json keeps "
                f"every run's visit counts): at most {most} runs with {len(variants)} "
                f"variant(s) and {self.states} states",
                self.runs,
            )
        spec = parse_record(self.record)
        n_times = spec.size_bound(self.horizon)
        if n_times > MAX_RECORDED_TIMES:
            raise ConfigError(
                "record",
                f"at most {MAX_RECORDED_TIMES} recorded times per run "
                f"(this asks for up to {n_times} at horizon {self.horizon})",
                self.record,
            )
        if n_times * n_runs > MAX_TOTAL_RECORDS:
            raise ConfigError(
                "record",
                f"at most {_num(MAX_TOTAL_RECORDS)} recorded times over all runs (this asks for "
                f"up to {n_times} times x {n_runs} runs); record fewer times or run fewer runs",
                self.record,
            )
        object.__setattr__(self, "record", spec.text)

    @property
    def record_spec(self) -> RecordSpec:
        return parse_record(self.record)

    @property
    def record_times(self) -> np.ndarray:
        return self.record_spec.times(self.horizon)


# ---------------------------------------------------------------------------------------------
# One run: a trial of the sweep (module-level functions of picklable specs, for any executor)


@dataclass(frozen=True)
class RunSpec:
    """Run ``run`` of ``variant``, on its own seed sequence."""

    config: RiverSwimConfig
    variant: str
    run: int
    seq: np.random.SeedSequence

    @property
    def key(self) -> str:
        return f"{self.variant}-{self.run}"


@dataclass(frozen=True)
class RunRecord:
    """One finished CE-OPO run, as the trial log keeps it (``to_json`` / ``from_json``).

    The metric arrays hold one value per recorded time; ``visits`` is N(s, a) (S x 2).
    ``settle_time`` is None when pi_T is not optimal; ``solve_error_bound`` bounds
    ``||Q_t - Q^_*||_inf`` at every step from the run's largest Bellman residual.
    """

    variant: str
    run: int
    q_error: np.ndarray
    policy_diff: np.ndarray
    return_loss: np.ndarray
    settle_time: int | None
    evaluations_per_step: float
    nongreedy_fraction: float
    max_bellman_residual: float
    solve_error_bound: float
    visits: np.ndarray


def run_specs(config: RiverSwimConfig) -> list[RunSpec]:
    """Every run of every variant, variant by variant."""
    from orlcli.seeding import child_sequences

    return [
        RunSpec(config, v, i, seq)
        for v in config.variants
        for i, seq in enumerate(child_sequences(config.seed, config.runs, VARIANTS.index(v)))
    ]


@functools.lru_cache(maxsize=4)
def true_riverswim(states: int, gamma: float, variant: str):
    """The solved true model (``ceopo.TrueModel``), once per process and setting: at S = 1000
    solving it takes seconds, so every run in a worker shares it (nothing writes to it)."""
    from orlcli.algos import ceopo

    P, R = riverswim_model(states)
    return ceopo.true_model(P, R, gamma, noisy_pair(states, variant))


def run_trial(spec: RunSpec) -> RunRecord:
    """One CE-OPO run."""
    from orlcli.algos import ceopo

    cfg = spec.config
    model = true_riverswim(cfg.states, cfg.gamma, spec.variant)
    result = ceopo.run(model, cfg.epsilon, cfg.alpha, cfg.horizon, cfg.record_times, spec.seq)
    return RunRecord(
        variant=spec.variant,
        run=spec.run,
        q_error=result.q_error,
        policy_diff=result.policy_diff,
        return_loss=result.return_loss,
        settle_time=result.settle_time,
        evaluations_per_step=result.evaluations / cfg.horizon,
        nongreedy_fraction=result.nongreedy_actions / cfg.horizon,
        max_bellman_residual=result.max_bellman_residual,
        solve_error_bound=result.error_bound,
        visits=result.visits,
    )


# ---------------------------------------------------------------------------------------------
# Statistics for the comparison


#: The interval method of every mean's CI in summary.json (the differences' are Welch's).
INTERVAL_METHOD = (
    "Student t interval of the mean over runs, intersected with the range the quantity can "
    "take: [0, S] for PolicyDiff, [0, inf) for the Q error, the return loss and settle times"
)


def support_of(metric: str, states: int) -> tuple[float, float]:
    """The range a metric can take: every one is non-negative, and PolicyDiff at most S."""
    return (0.0, float(states)) if metric == "policy_diff" else (0.0, math.inf)


def compare(
    name: str,
    a: np.ndarray,
    b: np.ndarray,
    names: tuple[str, str],
    primary: str = "welch",
    support: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Compare one quantity between two variants: CIs, Welch and Mann-Whitney, and a sentence.

    ``primary`` picks the test whose p-value decides "meaningful" at level ``ALPHA_TEST``.
    """
    p_welch, diff_ci = welch(a, b)
    rank_test = mann_whitney(a, b)
    p_mw = None if rank_test is None else rank_test[1]
    p = p_welch if primary == "welch" else p_mw
    meaningful = p is not None and p < ALPHA_TEST
    n_a, n_b = len(a), len(b)
    diff = float(np.mean(b) - np.mean(a)) if n_a and n_b else None
    a_arr, b_arr = np.asarray(a, float), np.asarray(b, float)
    same = bool(n_a and n_b and np.all(a_arr == a_arr[0]) and np.all(b_arr == a_arr[0]))
    statement = riverswim_difference(
        name,
        names,
        diff,
        diff_ci,
        p_welch,
        p_mw,
        primary=primary,
        meaningful=meaningful,
        identical=float(a_arr[0]) if same else None,
        n_runs=(n_a, n_b),
        level=ALPHA_TEST,
    )
    return {
        "metric": name,
        names[0]: mean_sd_ci(a, support=support),
        names[1]: mean_sd_ci(b, support=support),
        "difference": diff,
        "difference_ci95": diff_ci,
        "welch_p": p_welch,
        "mann_whitney_p": p_mw,
        "primary_test": "welch" if primary == "welch" else "mann-whitney",
        "meaningful": meaningful,
        "statement": statement,
    }


def settle_stats(settle: list[int | None], horizon: int) -> dict[str, Any]:
    """Settle times over runs; an unsettled run (None) is censored at T and ranked above all."""
    done = np.array([s for s in settle if s is not None], dtype=float)
    coded = np.array([horizon + 1 if s is None else s for s in settle], dtype=float)
    out = {"n_settled": int(done.size), "n_runs": len(settle), "per_run": list(settle)}
    in_range = mean_sd_ci(done, support=(0.0, math.inf))
    out.update({f"settled_{k}": v for k, v in in_range.items() if k != "n"})
    out["median"] = float(np.median(coded)) if coded.size and np.median(coded) <= horizon else None
    return out


# ---------------------------------------------------------------------------------------------
# The whole experiment


@dataclass(frozen=True)
class MetricPoint:
    """Row of metrics.csv: the three metrics of one run at one recorded time t."""

    variant: str
    run: int
    t: int
    q_error: float
    policy_diff: int
    return_loss: float


@dataclass(frozen=True)
class VariantResult:
    """All runs of one variant; its metric arrays are runs x recorded times."""

    name: str
    runs: tuple[RunRecord, ...]

    def metric(self, name: str) -> np.ndarray:
        return np.stack([getattr(r, name) for r in self.runs])

    @property
    def q_error(self) -> np.ndarray:
        return self.metric("q_error")

    @property
    def policy_diff(self) -> np.ndarray:
        return self.metric("policy_diff")

    @property
    def return_loss(self) -> np.ndarray:
        return self.metric("return_loss")

    def finals(self, name: str) -> np.ndarray:
        return np.array([getattr(r, name)[-1] for r in self.runs], dtype=float)

    @property
    def settle_times(self) -> list[int | None]:
        return [r.settle_time for r in self.runs]


@dataclass(frozen=True)
class RiverSwimResult:
    """Q* and pi* of the true model, every run by variant, and the comparison (two variants)."""

    config: RiverSwimConfig
    q_star: np.ndarray
    optimal_policy: tuple[str, ...]
    times: np.ndarray
    variants: dict[str, VariantResult]
    comparison: dict[str, Any] | None

    def metric_points(self) -> list[MetricPoint]:
        """Every recorded time of every run, variant by variant, run by run."""
        times = [int(t) for t in self.times]
        return [
            MetricPoint(name, r.run, t, float(q), int(d), float(loss))
            for name, vr in self.variants.items()
            for r in vr.runs
            for t, q, d, loss in zip(times, r.q_error, r.policy_diff, r.return_loss, strict=True)
        ]

    def tables(self) -> tuple[Table, ...]:
        return (Table("metrics.csv", MetricPoint, self.metric_points()),)

    def results(self) -> dict[str, Any]:
        """The ``results`` object of summary.json, as plain JSON values."""
        cfg = self.config
        variants: dict[str, Any] = {}
        for name, vr in self.variants.items():
            variants[name] = {
                "final": {m: float(vr.finals(m).mean()) for m in METRICS},
                "final_ci95": {
                    m: mean_sd_ci(vr.finals(m), support=support_of(m, cfg.states))["ci95"]
                    for m in METRICS
                },
                "runs_with_policy_diff_zero": int((vr.finals("policy_diff") == 0).sum()),
                "settle_time": settle_stats(vr.settle_times, cfg.horizon),
                "runs": [
                    {
                        "run": r.run,
                        "final": {m: float(getattr(r, m)[-1]) for m in METRICS},
                        "settle_time": r.settle_time,
                        "evaluations_per_step": r.evaluations_per_step,
                        "nongreedy_fraction": r.nongreedy_fraction,
                        "max_bellman_residual": r.max_bellman_residual,
                        "solve_error_bound": r.solve_error_bound,
                        "visits": r.visits,
                    }
                    for r in vr.runs
                ],
            }
        spec = cfg.record_spec
        residual = max(r.max_bellman_residual for vr in self.variants.values() for r in vr.runs)
        return to_json(
            {
                "states": cfg.states,
                "state_numbering": "1..S; state 1 is the left bank, state S (L) the right bank",
                "noisy_reward": {
                    "state": cfg.states,
                    "action": "right",
                    "distribution": "Unif[0, 2] in variant uniform-reward",
                },
                "q_star": self.q_star,
                "v_star": self.q_star.max(axis=1),
                "optimal_policy": list(self.optimal_policy),
                "recording": {
                    "spec": spec.text,
                    "log_points": spec.log,
                    "every": spec.every,
                    "n_times": int(self.times.size),
                    "times": self.times,
                },
                "solver": {
                    "method": "policy iteration warm-started from the previous step's policy, "
                    "exact policy evaluation by Gaussian elimination, at every step",
                    "improve_threshold": "1e-12 * (1 + max|Q|)",
                    "max_bellman_residual": residual,
                    "error_bound": residual / (1.0 - cfg.gamma),
                },
                "random_numbers": "PCG64 uniforms pre-drawn in chunks of 65536 steps x 4 "
                "(explore, random action, next state, reward) per run",
                "interval_method": INTERVAL_METHOD,
                "variants": variants,
                "comparison": self.comparison,
            }
        )


def compare_variants(
    config: RiverSwimConfig, variants: dict[str, VariantResult]
) -> dict[str, Any] | None:
    """The part (iii) comparison of the two variants (None unless both ran)."""
    names = tuple(v for v in VARIANTS if v in variants)
    if len(names) != 2:
        return None
    a, b = (variants[n] for n in names)
    horizon = config.horizon
    rows = [
        compare(f"final {m}", a.finals(m), b.finals(m), names, support=support_of(m, config.states))
        for m in METRICS
    ]

    def coded(vr: VariantResult) -> np.ndarray:
        return np.array([horizon + 1 if s is None else s for s in vr.settle_times], float)

    settle = compare("settle time", coded(a), coded(b), names, primary="mann-whitney")
    settle["note"] = RIVERSWIM_SETTLE_NOTE
    for name, vr in ((names[0], a), (names[1], b)):
        settle[name] = settle_stats(vr.settle_times, horizon)
    rows.append(settle)
    meaningful = [r["metric"] for r in rows if r["meaningful"]]
    return {
        "variants": list(names),
        "n_runs": config.runs,
        "level": ALPHA_TEST,
        "rows": rows,
        "statement": riverswim_overall(config.runs, meaningful, ALPHA_TEST),
    }


def run_riverswim(config: RiverSwimConfig, **sweep: Unpack[SweepSettings]) -> RiverSwimResult:
    """All runs of every variant; the same config (seed included) gives the same result.

    The runs go through ``orlcli.sweep.run_sweep``, on ``workers`` local processes or on
    the Dask scheduler at ``dask_address``. Its ``log`` (a trial log, see ``run_sweep``)
    gets every finished run, and the runs it already holds are not run again.
    """
    specs = run_specs(config)
    records = run_sweep(
        run_trial,
        specs,
        RunRecord,
        description=f"CE-OPO runs of {config.horizon} steps",
        unit="runs",
        **sweep,
    )
    model = true_riverswim(config.states, config.gamma, "standard")
    variants = {
        v: VariantResult(v, tuple(r for r in records if r.variant == v)) for v in config.variants
    }
    return RiverSwimResult(
        config=config,
        q_star=model.q_star,
        optimal_policy=tuple(ACTION_NAMES[a] for a in model.optimal_policy),
        times=config.record_times,
        variants=variants,
        comparison=compare_variants(config, variants),
    )
