"""CMA-ES neuroevolution on CartPole-v1 (assignment part 1.2): trials, tests, comparison.

Protocol (the notebook's, SPEC.md "CartPole neuroevolution"):

- one fitness evaluation is one episode from a fresh random start; fitness is the
  episode length, maximised (pycma minimises -length; 500 steps counts as -1000,
  ftarget -999.9);
- the initial mean is N(0, 0.01^2) per weight, sigma0 = 0.01, pycma's default
  population size; a trial stops at the first 500-step episode (the solution), or
  at ``budget`` evaluations, or on pycma's own stop criteria ("not solved");
- each trial's policy (the solution, or the best candidate of an unsolved trial)
  is then tested from ``test_episodes`` fresh random starts.

Seeds. Trial ``t`` of an architecture gets ``seed = int_seed(child t of stream A)``
with stream A = 1 (bias) or 2 (no bias), so with-bias trials are the same with or
without ``--compare``. From the trial seed: the initial mean, pycma's private generator, the
training reset seeds (even numbers) and the test reset seeds (odd numbers), so
training and test starts are disjoint by construction. Every episode's reset seed is
recorded, so any episode can be replayed with ``env.reset(seed=...)``.
Evaluating a saved policy (``evaluate_policy``) uses stream 3 of the run seed.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from orlcli.algos.cmaes import CMAES, default_popsize
from orlcli.algos.search import Evaluation, SearchResult, run_search
from orlcli.envs import cartpole
from orlcli.errors import ConfigError
from orlcli.policies.layout import n_params
from orlcli.seeding import child_sequences, generator, int_seed
from orlcli.stats import bootstrap_mean_interval, median_interval, t_interval
from orlcli.stats import mann_whitney as mann_whitney_u

#: Fitness pycma sees for a 500-step episode (the notebook's convention).
SOLVED_FITNESS = -1000.0
#: pycma's ftarget: any fitness at or below it is a solution.
FTARGET = -999.9
#: Largest accepted ``sigma0``: far beyond any useful step for these weights, and small
#: enough that pycma's internal arithmetic stays finite.
MAX_SIGMA0 = 1e3
#: Seed streams of the run seed.
STREAM_BIAS, STREAM_NOBIAS, STREAM_EVALUATE = 1, 2, 3


class StartMode(enum.StrEnum):
    """Start states of training episodes."""

    RANDOM = "random"  # a fresh random start per evaluation (the notebook)
    FIXED = "fixed"  # one reset seed for every evaluation of a trial (deterministic setting)


def architecture_name(bias: bool) -> str:
    return "bias" if bias else "nobias"


@dataclass(frozen=True)
class NeuroevoConfig:
    """Options of ``orl neuroevo``."""

    bias: bool = True  # architecture when not comparing: biases on hidden+output (31) or none (25)
    compare: bool = False  # run both architectures and compare them
    start: StartMode = StartMode.RANDOM  # random: fresh start per evaluation; fixed: one start
    sigma0: float = 0.01  # CMA-ES initial step size, in (0, 1e3]
    popsize: int | None = None  # CMA-ES population size; None = pycma's 4 + floor(3 ln n)
    budget: int = 20000  # evaluations (episodes) per trial before giving up
    trials: int = 10  # independent trials per architecture
    test_episodes: int = 100  # random-start test episodes per trial's policy
    init_std: float = 0.01  # initial mean drawn from N(0, init_std^2) per weight
    seed: int = 0  # run seed; every draw derives from it

    def __post_init__(self) -> None:
        if not isinstance(self.start, StartMode):
            try:
                object.__setattr__(self, "start", StartMode(str(self.start)))
            except ValueError:
                raise ConfigError("start", "random or fixed", self.start) from None
        if (
            isinstance(self.sigma0, bool)
            or not isinstance(self.sigma0, (int, float))
            or not 0 < self.sigma0 <= MAX_SIGMA0
        ):
            raise ConfigError("sigma0", "a number > 0 and at most 1e3", self.sigma0)
        if self.popsize is not None and not 2 <= self.popsize <= 10_000:
            raise ConfigError("popsize", "an integer from 2 to 10000", self.popsize)
        if not 1 <= self.budget <= 100_000_000:
            raise ConfigError("budget", "an integer from 1 to 1e8", self.budget)
        if not 1 <= self.trials <= 100_000:
            raise ConfigError("trials", "an integer from 1 to 100000", self.trials)
        if not 1 <= self.test_episodes <= 1_000_000:
            raise ConfigError("test_episodes", "an integer from 1 to 1e6", self.test_episodes)
        if not (math.isfinite(self.init_std) and self.init_std >= 0):
            raise ConfigError("init_std", "a finite number >= 0", self.init_std)
        if not 0 <= self.seed <= 2**32 - 1:
            raise ConfigError("seed", "an integer from 0 to 2^32-1", self.seed)

    @property
    def architectures(self) -> tuple[bool, ...]:
        """Bias settings run: (True, False) with --compare, else (bias,)."""
        return (True, False) if self.compare else (self.bias,)


# ----------------------------------------------------------------------------- evaluation


def fitness_of_steps(steps: np.ndarray) -> np.ndarray:
    """pycma's fitness: -length, and -1000 for a 500-step episode."""
    steps = np.asarray(steps)
    return np.where(steps >= cartpole.MAX_STEPS, SOLVED_FITNESS, -steps.astype(np.float64))


def steps_of_fitness(f: float) -> int:
    return cartpole.MAX_STEPS if f <= FTARGET else int(round(-f))


def draw_reset_seeds(rng: np.random.Generator, n: int, parity: int) -> list[int]:
    """``n`` reset seeds in 0..2^32-1 of the given parity (0 training, 1 test)."""
    return [int(2 * s + parity) for s in rng.integers(0, 2**31, size=n)]


class CartPoleMLPEvaluator:
    """One CartPole-v1 episode per candidate network, the population in one compiled call.

    ``records`` are ``(reset_seed, steps)`` per candidate.
    """

    def __init__(self, bias: bool, reset_rng: np.random.Generator, fixed: bool) -> None:
        self.bias = bias
        self.rng = reset_rng
        self.fixed_seed = draw_reset_seeds(reset_rng, 1, 0)[0] if fixed else None

    def evaluate(self, candidates: np.ndarray) -> Evaluation:
        k = len(candidates)
        if self.fixed_seed is None:
            seeds = draw_reset_seeds(self.rng, k, 0)
        else:
            seeds = [self.fixed_seed] * k
        steps = cartpole.rollout_mlp(candidates, self.bias, cartpole.reset_states(seeds))
        return Evaluation(
            fitness=fitness_of_steps(steps),
            solved=steps >= cartpole.MAX_STEPS,
            records=[(s, int(n)) for s, n in zip(seeds, steps, strict=True)],
        )


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class TestStats:
    """Test episodes of one policy from random starts."""

    episodes: int
    mean: float
    std: float  # sample standard deviation (0 for one episode)
    median: float
    min: int
    max: int
    frac_500: float  # fraction of episodes that reached 500 steps


def test_stats(steps: Sequence[int]) -> TestStats:
    a = np.asarray(steps, dtype=np.float64)
    return TestStats(
        episodes=int(a.size),
        mean=float(a.mean()),
        std=float(a.std(ddof=1)) if a.size > 1 else 0.0,
        median=float(np.median(a)),
        min=int(a.min()),
        max=int(a.max()),
        frac_500=float(np.mean(a >= cartpole.MAX_STEPS)),
    )


@dataclass(frozen=True)
class TrialResult:
    """One trial: training, its policy and the test; JSON round-trips via to_json/from_json."""

    bias: bool
    trial: int  # 1-based
    seed: int  # the trial's seed, from which the whole trial is reproducible
    solved: bool
    evaluations: int
    generations: int
    stop_reason: str
    popsize: int
    best_steps: int  # steps of the solution or of the best candidate
    vector: tuple[float, ...]  # the policy's parameters (order of orlcli.policies.mlp)
    solved_on_reset_seed: int | None
    history: tuple[tuple[int, int, int, int, float], ...]  # (gen, evals, best, best so far, sigma)
    train_episodes: tuple[tuple[int, int], ...]  # (reset_seed, steps) in evaluation order
    test_episodes: tuple[tuple[int, int], ...]  # (reset_seed, steps)
    test_mirror_steps: tuple[int, ...]  # steps from the mirrored start -s of each test start s
    wall_s: float  # timing only: differs between runs

    @property
    def architecture(self) -> str:
        return architecture_name(self.bias)

    @property
    def key(self) -> str:
        return f"{self.architecture}-{self.trial}"

    @property
    def policy_file(self) -> str:
        return f"policies/{self.key}.json"

    @property
    def test(self) -> TestStats:
        return test_stats([s for _, s in self.test_episodes])

    @property
    def mirror_agreement(self) -> float:
        """Fraction of test starts s where the episode from -s lasts exactly as long."""
        pairs = zip(self.test_episodes, self.test_mirror_steps, strict=True)
        return float(np.mean([m == s for (_, s), m in pairs]))

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> TrialResult:
        return cls(
            bias=bool(d["bias"]),
            trial=int(d["trial"]),
            seed=int(d["seed"]),
            solved=bool(d["solved"]),
            evaluations=int(d["evaluations"]),
            generations=int(d["generations"]),
            stop_reason=str(d["stop_reason"]),
            popsize=int(d["popsize"]),
            best_steps=int(d["best_steps"]),
            vector=tuple(float(v) for v in d["vector"]),
            solved_on_reset_seed=None
            if d["solved_on_reset_seed"] is None
            else int(d["solved_on_reset_seed"]),
            history=tuple(
                (int(g), int(e), int(b), int(bs), float(s)) for g, e, b, bs, s in d["history"]
            ),
            train_episodes=tuple((int(a), int(b)) for a, b in d["train_episodes"]),
            test_episodes=tuple((int(a), int(b)) for a, b in d["test_episodes"]),
            test_mirror_steps=tuple(int(m) for m in d["test_mirror_steps"]),
            wall_s=float(d["wall_s"]),
        )


@dataclass(frozen=True)
class TrialSpec:
    """A picklable task: everything a worker needs to run one trial."""

    bias: bool
    trial: int
    seed: int
    start: StartMode
    sigma0: float
    popsize: int | None
    budget: int
    test_episodes: int
    init_std: float


def trial_specs(config: NeuroevoConfig) -> list[TrialSpec]:
    """Every trial of the run, architecture-major, with its seed."""
    specs = []
    for bias in config.architectures:
        stream = STREAM_BIAS if bias else STREAM_NOBIAS
        for t, seq in enumerate(child_sequences(config.seed, config.trials, stream), start=1):
            specs.append(
                TrialSpec(
                    bias,
                    t,
                    int_seed(seq),
                    config.start,
                    config.sigma0,
                    config.popsize,
                    config.budget,
                    config.test_episodes,
                    config.init_std,
                )
            )
    return specs


def test_policy(
    vector: np.ndarray, bias: bool, seeds: Sequence[int], mirrored: bool = False
) -> np.ndarray:
    """Episode lengths of one policy from the start states of ``seeds`` (one batched call).

    ``mirrored`` starts from -s instead of each start s (cart, pole and velocities
    reflected): a bias-free network is odd, so it must last exactly as long there.
    """
    starts = cartpole.reset_states(seeds)
    if mirrored:
        np.negative(starts, out=starts)
    # one network from every start: the vector is not copied per episode
    return cartpole.rollout_policy(np.asarray(vector, dtype=np.float64), bias, starts)


def run_trial(spec: TrialSpec) -> TrialResult:
    """Train one network with CMA-ES and test it (module-level, so worker processes can run it).

    Torch-free (the kernel, pycma and the layout only), so a worker starts quickly.
    """
    started = time.perf_counter()
    mean_seq, cma_seq, train_seq, test_seq = np.random.SeedSequence(spec.seed).spawn(4)
    n = n_params(spec.bias)
    x0 = generator(mean_seq).normal(0.0, spec.init_std, size=n)
    popsize = spec.popsize if spec.popsize is not None else default_popsize(n)
    optimizer = CMAES(x0, spec.sigma0, cma_seq, popsize=popsize, ftarget=FTARGET)
    evaluator = CartPoleMLPEvaluator(
        spec.bias, generator(train_seq), fixed=spec.start is StartMode.FIXED
    )
    search: SearchResult = run_search(optimizer, evaluator, spec.budget)
    test_seeds = draw_reset_seeds(generator(test_seq), spec.test_episodes, 1)
    test_steps = test_policy(search.x_best, spec.bias, test_seeds)
    mirror_steps = test_policy(search.x_best, spec.bias, test_seeds, mirrored=True)
    history = tuple(
        (
            g.index,
            g.evaluations,
            steps_of_fitness(g.best_fitness),
            steps_of_fitness(g.best_so_far),
            g.step_size,
        )
        for g in search.history
    )
    return TrialResult(
        bias=spec.bias,
        trial=spec.trial,
        seed=spec.seed,
        solved=search.solved,
        evaluations=search.evaluations,
        generations=search.generations,
        stop_reason=search.stop_reason,
        popsize=popsize,
        best_steps=int(search.record_best[1]),
        vector=tuple(float(v) for v in search.x_best),
        solved_on_reset_seed=int(search.record_best[0]) if search.solved else None,
        history=history,
        train_episodes=tuple(search.records),
        test_episodes=tuple((s, int(n)) for s, n in zip(test_seeds, test_steps, strict=True)),
        test_mirror_steps=tuple(int(m) for m in mirror_steps),
        wall_s=time.perf_counter() - started,
    )


# ----------------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class Interval:
    """A point estimate and a 95% confidence interval (None when undefined)."""

    estimate: float | None
    low: float | None
    high: float | None
    method: str
    n: int = 0  # values the estimate is over (0: none, so every number above is null)


def mean_ci(
    values: Sequence[float], level: float = 0.95, support: tuple[float, float] | None = None
) -> Interval:
    """Mean with a Student-t interval over independent trials, kept inside ``support``."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return Interval(None, None, None, "t", 0)
    bounds = t_interval(a, level, support)
    return Interval(float(a.mean()), *(bounds or (None, None)), "t", int(a.size))


def skewed_mean_ci(values: Sequence[float], level: float = 0.95) -> Interval:
    """Mean with a BCa bootstrap interval (evaluations-to-solve are skewed and positive)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return Interval(None, None, None, "BCa bootstrap", 0)
    bounds = bootstrap_mean_interval(a, level)
    return Interval(float(a.mean()), *(bounds or (None, None)), "BCa bootstrap", int(a.size))


def median_ci(values: Sequence[float], level: float = 0.95) -> Interval:
    """Median with the distribution-free order-statistic interval (``orlcli.stats``)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return Interval(None, None, None, "order statistics", 0)
    bounds = median_interval(a, level)
    return Interval(float(np.median(a)), *(bounds or (None, None)), "order statistics", int(a.size))


@dataclass(frozen=True)
class ArchitectureSummary:
    """Per architecture: how fast it solves and how well its solutions generalise."""

    architecture: str
    bias: bool
    parameters: int
    trials: int
    solved: int
    stop_reasons: dict[str, int]
    evaluations_mean: Interval  # over solved trials
    evaluations_median: Interval  # over solved trials
    test_mean_steps: Interval  # mean over solved trials of each solution's mean test length
    test_median_steps: Interval  # median of the same per-solution means
    test_frac_500: float | None  # pooled fraction of solutions' test episodes that reached 500
    mirror_agreement: float | None  # mean over solutions: P(same length from s and from -s)
    note: str  # what the statistics are over; says so when no trial solved (they are null)


def summarise_architecture(bias: bool, trials: Sequence[TrialResult]) -> ArchitectureSummary:
    solved = [t for t in trials if t.solved]
    reasons: dict[str, int] = {}
    for t in trials:
        reasons[t.stop_reason] = reasons.get(t.stop_reason, 0) + 1
    evals = [t.evaluations for t in solved]
    tests = [t.test.mean for t in solved]
    pooled = [s for t in solved for _, s in t.test_episodes]
    note = f"evaluations and test statistics are over the {len(solved)} solved trials"
    if not solved:
        note += "; no trial solved, so they are null (not missing data)"
    return ArchitectureSummary(
        architecture=architecture_name(bias),
        bias=bias,
        parameters=n_params(bias),
        trials=len(trials),
        solved=len(solved),
        stop_reasons=dict(sorted(reasons.items())),
        evaluations_mean=skewed_mean_ci(evals),
        evaluations_median=median_ci(evals),
        test_mean_steps=mean_ci(tests, support=(0.0, float(cartpole.MAX_STEPS))),
        test_median_steps=median_ci(tests),
        test_frac_500=float(np.mean(np.asarray(pooled) >= cartpole.MAX_STEPS)) if pooled else None,
        mirror_agreement=float(np.mean([t.mirror_agreement for t in solved])) if solved else None,
        note=note,
    )


@dataclass(frozen=True)
class MannWhitney:
    """Two-sided Mann-Whitney U test of bias vs no bias on one quantity."""

    quantity: str
    n_bias: int
    n_nobias: int
    median_bias: float | None
    median_nobias: float | None
    u_bias: float | None  # U statistic of the with-bias sample
    p_value: float | None
    note: str


def mann_whitney(quantity: str, bias: Sequence[float], nobias: Sequence[float], note: str):
    if len(bias) == 0 or len(nobias) == 0:
        return MannWhitney(
            quantity,
            len(bias),
            len(nobias),
            None,
            None,
            None,
            None,
            note + "; not tested: an architecture has no values",
        )
    u_statistic, p_value = mann_whitney_u(bias, nobias)

    def med(v: Sequence[float]) -> float:
        return float(np.median(np.asarray(v, dtype=np.float64)))

    return MannWhitney(
        quantity,
        len(bias),
        len(nobias),
        med(bias),
        med(nobias),
        u_statistic,
        p_value,
        note,
    )


@dataclass(frozen=True)
class Comparison:
    evaluations: MannWhitney
    test_steps: MannWhitney
    reading: str


def compare(bias_trials: Sequence[TrialResult], nobias_trials: Sequence[TrialResult]) -> Comparison:
    """Mann-Whitney U for evaluations-to-solve and test length, and a plain reading."""

    def to_solve(ts: Sequence[TrialResult]) -> list[float]:
        return [float(t.evaluations) if t.solved else math.inf for t in ts]

    evals = mann_whitney(
        "evaluations to solve",
        to_solve(bias_trials),
        to_solve(nobias_trials),
        "all trials; an unsolved trial ranks as the slowest (infinite evaluations)",
    )
    tests = mann_whitney(
        "mean test steps",
        [t.test.mean for t in bias_trials if t.solved],
        [t.test.mean for t in nobias_trials if t.solved],
        "one value per solution (its mean over the test episodes)",
    )
    return Comparison(evals, tests, _reading(evals, tests))


def _fmt(x: float | None) -> str:
    if x is None:
        return "n/a"
    if math.isinf(x):
        return "unsolved"
    return f"{x:.4g}"


def _verdict(test: MannWhitney, what: str, lower_is_better: bool) -> str:
    if test.p_value is None:
        return f"{what}: not testable ({test.note.split('; ')[-1]})."
    better = None
    if test.median_bias != test.median_nobias:
        bias_better = (test.median_bias < test.median_nobias) == lower_is_better
        better = "with bias" if bias_better else "without bias"
    medians = f"median {_fmt(test.median_bias)} with bias vs {_fmt(test.median_nobias)} without"
    stat = f"Mann-Whitney U = {test.u_bias:g}, p = {test.p_value:.3g}"
    if test.p_value < 0.05 and better is not None:
        return f"{what}: {medians} ({stat}); the network {better} is better, significant at 5%."
    return f"{what}: {medians} ({stat}); no significant difference at the 5% level."


def _reading(evals: MannWhitney, tests: MannWhitney) -> str:
    return " ".join(
        [
            _verdict(evals, "Evaluations to solve (unsolved trials rank last)", True),
            _verdict(tests, "Balance length from random starts", lower_is_better=False),
            f"Sample: {evals.n_bias} and {evals.n_nobias} trials; a p-value is for this seed's "
            "trials, and small samples detect only large differences.",
        ]
    )


@dataclass(frozen=True)
class NeuroevoResult:
    config: NeuroevoConfig
    trials: tuple[TrialResult, ...]  # architecture-major, trial order
    by_architecture: tuple[ArchitectureSummary, ...]
    comparison: Comparison | None
    resumed_trials: int  # trials taken from the log instead of being run


def run_neuroevo(
    config: NeuroevoConfig,
    workers: int = 1,
    done: Mapping[str, TrialResult] | None = None,
    on_trial: Callable[[TrialResult], None] | None = None,
) -> NeuroevoResult:
    """Run every trial not in ``done`` (keyed ``bias-3``), in parallel, then summarise.

    ``on_trial`` sees each newly finished trial as it finishes (to log it).
    """
    from orlcli.parallel import run_tasks

    done = dict(done or {})
    specs = trial_specs(config)
    todo = [s for s in specs if f"{architecture_name(s.bias)}-{s.trial}" not in done]
    # Compile (or load from cache) the kernel once here, before workers start.
    cartpole.rollout_mlp(np.zeros((1, 25)), False, np.zeros((1, 4)), 1)
    cartpole.rollout_policy(np.zeros(25), False, np.zeros((1, 4)), 1)
    callback = None if on_trial is None else (lambda _i, r: on_trial(r))
    fresh = run_tasks(run_trial, todo, workers, on_result=callback)
    by_key = {**done, **{r.key: r for r in fresh}}
    trials = tuple(by_key[f"{architecture_name(s.bias)}-{s.trial}"] for s in specs)
    summaries = tuple(
        summarise_architecture(b, [t for t in trials if t.bias == b]) for b in config.architectures
    )
    comparison = None
    if config.compare:
        comparison = compare([t for t in trials if t.bias], [t for t in trials if not t.bias])
    return NeuroevoResult(config, trials, summaries, comparison, len(specs) - len(todo))


def results_dict(result: NeuroevoResult) -> dict[str, Any]:
    """summary.json ``results``; only ``wall_s`` differs between identical runs.

    A resumed run gives the same results as an uninterrupted one, so how many trials
    came from the log is not part of them.
    """
    from orlcli.output.summary import jsonable

    return {
        "trials": [
            {
                "bias": t.bias,
                "trial": t.trial,
                "seed": t.seed,
                "solved": t.solved,
                "evaluations": t.evaluations,
                "generations": t.generations,
                "wall_s": round(t.wall_s, 3),
                "test_mean_steps": t.test.mean,
                "policy_file": t.policy_file,
                "stop_reason": t.stop_reason,
            }
            for t in result.trials
        ],
        "by_architecture": {s.architecture: jsonable(s) for s in result.by_architecture},
        "comparison": None if result.comparison is None else jsonable(result.comparison),
    }


# ----------------------------------------------------------------------------- saved policies


@dataclass(frozen=True)
class PolicyEvaluation:
    """``--evaluate``: a saved policy re-tested from random starts."""

    file: str
    bias: bool
    solved_on_reset_seed: int | None
    replay_steps: int | None  # steps from solved_on_reset_seed (500 if it still solves)
    test_episodes: tuple[tuple[int, int], ...]
    stats: TestStats = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stats", test_stats([s for _, s in self.test_episodes]))


def evaluate_policy(
    file: str,
    vector: np.ndarray,
    bias: bool,
    solved_on_reset_seed: int | None,
    episodes: int,
    seed: int,
) -> PolicyEvaluation:
    """Test a saved policy from ``episodes`` random starts (stream 3 of ``seed``)."""
    if not 1 <= episodes <= 1_000_000:
        raise ConfigError("test_episodes", "an integer from 1 to 1e6", episodes)
    (seq,) = child_sequences(seed, 1, STREAM_EVALUATE)
    seeds = draw_reset_seeds(generator(seq), episodes, 1)
    steps = test_policy(vector, bias, seeds)
    replay = None
    if solved_on_reset_seed is not None:
        replay = int(test_policy(vector, bias, [solved_on_reset_seed])[0])
    return PolicyEvaluation(
        file,
        bias,
        solved_on_reset_seed,
        replay,
        tuple((s, int(n)) for s, n in zip(seeds, steps, strict=True)),
    )


@dataclass(frozen=True)
class EvaluateConfig:
    """Options of ``orl neuroevo --evaluate FILE``."""

    file: str = ""  # the policy file re-tested
    test_episodes: int = 100  # random-start test episodes
    seed: int = 0  # run seed; test starts come from its stream 3

    def __post_init__(self) -> None:
        if not 1 <= self.test_episodes <= 1_000_000:
            raise ConfigError("test_episodes", "an integer from 1 to 1e6", self.test_episodes)
