"""The `orl riverswim` engine: CE-OPO on RiverSwim, several runs per variant, and the comparison.

``run_riverswim(config, seed)`` runs ``config.runs`` independent CE-OPO runs per
variant (in parallel over ``config.workers`` processes), and returns a
``RiverSwimResult``: the true Q* and pi*, the metrics of every run on the
recording grid, per-run finals and settle times, and, when both variants ran,
the part (iii) comparison with confidence intervals and tests.

Seeding: run ``i`` of variant ``v`` uses child ``i`` of stream ``VARIANTS.index(v)``
of the seed (``orlcli.seeding.child_sequences``). A variant's runs are therefore the
same whether it runs alone or beside the other, and whatever the number of workers.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orlcli.envs.riverswim import ACTION_NAMES, VARIANTS, noisy_pair, riverswim_model
from orlcli.errors import ConfigError
from orlcli.stats import mann_whitney, t_interval, welch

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
MAX_WORKERS = 256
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
    """Everything `orl riverswim` computes from (besides the seed). Validated on construction.

    Fields: ``states`` S in 2..1000; ``gamma`` in (0, 0.999999]; ``epsilon`` in [0, 1];
    ``alpha`` in [0, 1e9] (smoothing); ``horizon`` T in 1..1e9 steps per run; ``variants``,
    each of ``standard`` / ``uniform-reward`` at most once; ``runs`` in 1..10000 per
    variant; ``record`` the recording grid (see ``RecordSpec``); ``workers`` in 1..256
    processes (does not change any result). Runs x variants x recorded times is at most
    1e7 and runs x variants x states at most 2e6, so memory and output stay bounded.
    """

    states: int = 4  # S, the number of states
    gamma: float = 0.98  # discount
    epsilon: float = 0.15  # exploration rate of the epsilon-greedy behaviour
    alpha: float = 0.1  # smoothing pseudo-count of P^ and R^
    horizon: int = 1_000_000  # T, steps per run
    variants: tuple[str, ...] = ("standard",)  # which reward variants run
    runs: int = 10  # independent runs per variant
    record: str = "log:200"  # when metrics are recorded (RecordSpec syntax)
    workers: int = 1  # worker processes (no effect on results)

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
        _check_int("workers", self.workers, 1, MAX_WORKERS)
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
# One run (a module-level function of a picklable payload, for the process pool)


@dataclass(frozen=True)
class RunTask:
    config: RiverSwimConfig
    variant: str
    run: int
    seq: np.random.SeedSequence


@functools.lru_cache(maxsize=4)
def true_riverswim(states: int, gamma: float, variant: str):
    """The solved true model (``ceopo.TrueModel``), once per process and setting: at S = 1000
    solving it takes seconds, so every run in a worker shares it (nothing writes to it)."""
    from orlcli.algos import ceopo

    P, R = riverswim_model(states)
    return ceopo.true_model(P, R, gamma, noisy_pair(states, variant))


def run_task(task: RunTask) -> dict[str, Any]:
    """One CE-OPO run; returns plain arrays and numbers (cheap to pickle)."""
    from orlcli.algos import ceopo

    cfg = task.config
    model = true_riverswim(cfg.states, cfg.gamma, task.variant)
    result = ceopo.run(model, cfg.epsilon, cfg.alpha, cfg.horizon, cfg.record_times, task.seq)
    return {
        "variant": task.variant,
        "run": task.run,
        "q_error": result.q_error,
        "policy_diff": result.policy_diff,
        "return_loss": result.return_loss,
        "settle_time": result.settle_time,
        "evaluations_per_step": result.evaluations / cfg.horizon,
        "nongreedy_fraction": result.nongreedy_actions / cfg.horizon,
        "max_bellman_residual": result.max_bellman_residual,
        "solve_error_bound": result.error_bound,
        "visits": result.visits,
        "final_q": result.final_q,
    }


# ---------------------------------------------------------------------------------------------
# Statistics for the comparison


def mean_ci(values: np.ndarray, level: float = 0.95) -> dict[str, Any]:
    """Mean, sample standard deviation and a t-based confidence interval of the mean."""
    x = np.asarray(values, dtype=float)
    n = x.size
    mean = float(x.mean()) if n else math.nan
    if n < 2:
        return {"n": n, "mean": mean, "sd": None, "ci95": None}
    return {"n": n, "mean": mean, "sd": float(x.std(ddof=1)), "ci95": list(t_interval(x, level))}


def _mann_whitney(a: np.ndarray, b: np.ndarray) -> float | None:
    test = mann_whitney(a, b)
    return None if test is None else test[1]


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def compare(
    name: str, a: np.ndarray, b: np.ndarray, names: tuple[str, str], primary: str = "welch"
) -> dict[str, Any]:
    """Compare one quantity between two variants: CIs, Welch and Mann-Whitney, and a sentence.

    ``primary`` picks the test whose p-value decides "meaningful" at level ``ALPHA_TEST``.
    """
    p_welch, diff_ci = welch(a, b)
    p_mw = _mann_whitney(a, b)
    p = p_welch if primary == "welch" else p_mw
    meaningful = p is not None and p < ALPHA_TEST
    n_a, n_b = len(a), len(b)
    diff = float(np.mean(b) - np.mean(a)) if n_a and n_b else None
    ci_text = "" if diff_ci is None else f", 95% CI [{_fmt(diff_ci[0])}, {_fmt(diff_ci[1])}]"
    tests = f"Welch t-test p = {_fmt(p_welch)}; Mann-Whitney p = {_fmt(p_mw)}"
    head = f"{name}: {names[1]} - {names[0]} = {_fmt(diff)}{ci_text} ({tests})"
    a_arr, b_arr = np.asarray(a, float), np.asarray(b, float)
    if n_a and n_b and np.all(a_arr == a_arr[0]) and np.all(b_arr == a_arr[0]):
        verdict = f"identical in every run (all {_fmt(float(a_arr[0]))}), so there is no difference"
    elif p is None:
        verdict = "too few runs to test a difference"
    elif meaningful:
        other, other_name = (p_mw, "Mann-Whitney") if primary == "welch" else (p_welch, "Welch")
        verdict = (
            f"a statistically meaningful difference at the {ALPHA_TEST:g} level "
            f"with n = {n_a} and {n_b} runs"
        )
        if other is not None and other >= ALPHA_TEST:
            verdict += f", but borderline: the {other_name} test does not confirm it"
    else:
        verdict = (
            f"no meaningful difference detectable at the {ALPHA_TEST:g} level with n = {n_a} and "
            f"{n_b} runs; differences inside the CI cannot be ruled out"
        )
    return {
        "metric": name,
        names[0]: mean_ci(a),
        names[1]: mean_ci(b),
        "difference": diff,
        "difference_ci95": diff_ci,
        "welch_p": p_welch,
        "mann_whitney_p": p_mw,
        "primary_test": "welch" if primary == "welch" else "mann-whitney",
        "meaningful": meaningful,
        "statement": f"{head}: {verdict}.",
    }


def settle_stats(settle: list[int | None], horizon: int) -> dict[str, Any]:
    """Settle times over runs; an unsettled run (None) is censored at T and ranked above all."""
    done = np.array([s for s in settle if s is not None], dtype=float)
    coded = np.array([horizon + 1 if s is None else s for s in settle], dtype=float)
    out = {"n_settled": int(done.size), "n_runs": len(settle), "per_run": list(settle)}
    out.update({f"settled_{k}": v for k, v in mean_ci(done).items() if k != "n"})
    out["median"] = float(np.median(coded)) if coded.size and np.median(coded) <= horizon else None
    return out


# ---------------------------------------------------------------------------------------------
# The whole experiment


@dataclass
class VariantResult:
    """All runs of one variant: metric arrays are runs x recorded times."""

    name: str
    q_error: np.ndarray
    policy_diff: np.ndarray
    return_loss: np.ndarray
    runs: list[dict[str, Any]]

    def metric(self, name: str) -> np.ndarray:
        return getattr(self, name)

    def finals(self, name: str) -> np.ndarray:
        return self.metric(name)[:, -1].astype(float)

    @property
    def settle_times(self) -> list[int | None]:
        return [r["settle_time"] for r in self.runs]


@dataclass
class RiverSwimResult:
    config: RiverSwimConfig
    seed: int
    q_star: np.ndarray
    optimal_policy: list[str]
    times: np.ndarray
    variants: dict[str, VariantResult]
    comparison: dict[str, Any] | None = field(default=None)

    def metrics_rows(self):
        """Rows of metrics.csv: variant, run, t, q_error, policy_diff, return_loss."""
        for name, vr in self.variants.items():
            for i in range(vr.q_error.shape[0]):
                for j, t in enumerate(self.times):
                    yield (
                        name,
                        i,
                        int(t),
                        float(vr.q_error[i, j]),
                        int(vr.policy_diff[i, j]),
                        float(vr.return_loss[i, j]),
                    )

    def results(self) -> dict[str, Any]:
        """The ``results`` object of summary.json, as plain JSON values."""
        from orlcli.output.summary import jsonable

        cfg = self.config
        variants: dict[str, Any] = {}
        for name, vr in self.variants.items():
            variants[name] = {
                "final": {m: float(vr.finals(m).mean()) for m in METRICS},
                "final_ci95": {m: mean_ci(vr.finals(m))["ci95"] for m in METRICS},
                "runs_with_policy_diff_zero": int((vr.finals("policy_diff") == 0).sum()),
                "settle_time": settle_stats(vr.settle_times, cfg.horizon),
                "runs": [
                    {
                        "run": r["run"],
                        "final": {m: float(vr.metric(m)[k, -1]) for m in METRICS},
                        "settle_time": r["settle_time"],
                        "evaluations_per_step": r["evaluations_per_step"],
                        "nongreedy_fraction": r["nongreedy_fraction"],
                        "max_bellman_residual": r["max_bellman_residual"],
                        "solve_error_bound": r["solve_error_bound"],
                        "visits": r["visits"],
                    }
                    for k, r in enumerate(vr.runs)
                ],
            }
        spec = cfg.record_spec
        residual = max(r["max_bellman_residual"] for vr in self.variants.values() for r in vr.runs)
        return jsonable(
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
                "optimal_policy": self.optimal_policy,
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
                "variants": variants,
                "comparison": self.comparison,
            }
        )


def _comparison(result: RiverSwimResult) -> dict[str, Any] | None:
    names = tuple(v for v in VARIANTS if v in result.variants)
    if len(names) != 2:
        return None
    a, b = (result.variants[n] for n in names)
    horizon = result.config.horizon
    rows = [compare(f"final {m}", a.finals(m), b.finals(m), names) for m in METRICS]
    code = lambda vr: np.array([horizon + 1 if s is None else s for s in vr.settle_times], float)  # noqa: E731
    settle = compare("settle time", code(a), code(b), names, primary="mann-whitney")
    settle["note"] = (
        "settle time = first t after which the greedy policy stays optimal up to T; "
        "an unsettled run counts as T + 1 (ranked last), so the Mann-Whitney test "
        "decides"
    )
    for name, vr in ((names[0], a), (names[1], b)):
        settle[name] = settle_stats(vr.settle_times, horizon)
    rows.append(settle)
    meaningful = [r["metric"] for r in rows if r["meaningful"]]
    n = result.config.runs
    if n < 2:
        overall = "With 1 run per variant no test is possible; use --runs 2 or more."
    elif meaningful:
        overall = (
            f"With {n} runs per variant, meaningful differences (p < {ALPHA_TEST:g}) in: "
            + ", ".join(meaningful)
            + "."
        )
    else:
        overall = (
            f"With {n} runs per variant, no difference is meaningful at the {ALPHA_TEST:g} level."
        )
    return {
        "variants": list(names),
        "n_runs": n,
        "level": ALPHA_TEST,
        "rows": rows,
        "statement": overall,
    }


def run_riverswim(
    config: RiverSwimConfig,
    seed: int,
    on_run: Callable[[int, dict[str, Any]], Any] | None = None,
) -> RiverSwimResult:
    """All runs of every variant, in parallel over ``config.workers`` processes."""
    from orlcli.parallel import run_tasks
    from orlcli.seeding import child_sequences

    tasks = [
        RunTask(config, v, i, seq)
        for v in config.variants
        for i, seq in enumerate(child_sequences(seed, config.runs, VARIANTS.index(v)))
    ]
    outs = run_tasks(run_task, tasks, workers=config.workers, on_result=on_run)
    model = true_riverswim(config.states, config.gamma, "standard")
    variants = {}
    for v in config.variants:
        mine = [o for o in outs if o["variant"] == v]
        variants[v] = VariantResult(
            name=v,
            q_error=np.stack([o["q_error"] for o in mine]),
            policy_diff=np.stack([o["policy_diff"] for o in mine]),
            return_loss=np.stack([o["return_loss"] for o in mine]),
            runs=mine,
        )
    result = RiverSwimResult(
        config=config,
        seed=seed,
        q_star=model.q_star,
        optimal_policy=[ACTION_NAMES[a] for a in model.optimal_policy],
        times=config.record_times,
        variants=variants,
    )
    result.comparison = _comparison(result)
    return result
