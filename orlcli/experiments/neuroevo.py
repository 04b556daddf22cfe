"""CMA-ES neuroevolution on CartPole-v1 (assignment part 1.2): trials, tests, comparison.

Protocol (the assignment's notebook, "CartPole neuroevolution"):

- one fitness evaluation is one episode from a fresh random start; fitness is the
  episode length, maximised (pycma minimises -length; 500 steps counts as -1000,
  ftarget -999.9);
- the initial mean is N(0, 0.01^2) per weight, sigma0 = 0.01, pycma's default
  population size; a trial stops at the first 500-step episode (the solution), or
  at ``budget`` evaluations, or on pycma's own stop criteria ("not solved");
- each trial's policy (the solution, or the best candidate of an unsolved trial)
  is then tested from ``test_episodes`` fresh random starts, held out from training.

Seeds. Trial ``t`` of an architecture gets ``seed = int_seed(child t of stream A)``
with stream A = 1 (bias) or 2 (no bias), so with-bias trials are the same with or
without ``--compare``. From the trial seed: the initial mean, pycma's private generator, the
training reset seeds (even numbers) and the held-out reset seeds (odd numbers), so
training and test starts are disjoint by construction. Every episode's reset seed is
recorded, so any episode can be replayed with ``env.reset(seed=...)``.
Re-testing a saved policy (``retest_policy``, ``--evaluate FILE``) uses stream 3 of the
run seed.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Unpack

import numpy as np

from orlcli.algos.cmaes import CMAES, default_popsize
from orlcli.algos.search import Evaluation, SearchResult, run_search
from orlcli.envs import cartpole
from orlcli.errors import ConfigError, check_range
from orlcli.experiments.verdicts import neuroevo_reading
from orlcli.policies.layout import n_params, policy_document
from orlcli.progress import SILENT, Progress
from orlcli.records import Table, fields_of, to_json
from orlcli.seeding import child_sequences, generator, int_seed
from orlcli.stats import Interval, mann_whitney, mean_ci, median_ci, skewed_mean_ci
from orlcli.sweep import SweepSettings, run_sweep

#: Fitness pycma sees for a 500-step episode (the notebook's convention).
SOLVED_FITNESS = -1000.0
#: pycma's ftarget: any fitness at or below it is a solution.
FTARGET = -999.9
#: Largest accepted ``sigma0``: far beyond any useful step for these weights, and small
#: enough that pycma's internal arithmetic stays finite.
MAX_SIGMA0 = 1e3
#: Seed streams of the run seed.
STREAM_BIAS, STREAM_NOBIAS, STREAM_RETEST = 1, 2, 3


class StartMode(enum.StrEnum):
    """Start states of training episodes."""

    RANDOM = "random"  # a fresh random start per evaluation (the notebook)
    FIXED = "fixed"  # one reset seed for every evaluation of a trial (deterministic setting)


def architecture_name(bias: bool) -> str:
    return "bias" if bias else "nobias"


def _check_episodes(episodes: int) -> None:
    check_range("test_episodes", episodes, 1, 1_000_000, "an integer from 1 to 1e6")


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
    test_episodes: int = 100  # held-out random-start episodes per trial's policy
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
        check_range("budget", self.budget, 1, 100_000_000, "an integer from 1 to 1e8")
        check_range("trials", self.trials, 1, 100_000, "an integer from 1 to 100000")
        _check_episodes(self.test_episodes)
        if not (math.isfinite(self.init_std) and self.init_std >= 0):
            raise ConfigError("init_std", "a finite number >= 0", self.init_std)
        check_range("seed", self.seed, 0, 2**32 - 1, "an integer from 0 to 2^32-1")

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
    return cartpole.MAX_STEPS if f <= FTARGET else round(-f)


def draw_reset_seeds(rng: np.random.Generator, n: int, parity: int) -> list[int]:
    """``n`` reset seeds in 0..2^32-1 of the given parity (0 training, 1 held out)."""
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


def balance_steps(
    vector: np.ndarray, bias: bool, seeds: Sequence[int], mirrored: bool = False
) -> np.ndarray:
    """Episode lengths of one policy from the start states of ``seeds`` (one batched call).

    ``mirrored`` starts from -s instead of each start s (cart, pole and velocities
    reflected): a bias-free network is odd, so it must last exactly as long there.
    """
    starts = cartpole.reset_states(seeds)
    if mirrored:
        np.negative(starts, out=starts)
    # one network from every start: copying the vector per episode would cost memory
    # proportional to --test-episodes
    return cartpole.rollout_policy(np.asarray(vector, dtype=np.float64), bias, starts)


# ----------------------------------------------------------------------------- trials


@dataclass(frozen=True)
class EpisodeStats:
    """Episode lengths of one policy from random starts, summarised."""

    episodes: int
    mean: float
    std: float  # sample standard deviation (0 for one episode)
    median: float
    min: int
    max: int
    frac_500: float  # fraction of episodes that reached 500 steps


def episode_stats(steps: Sequence[int]) -> EpisodeStats:
    a = np.asarray(steps, dtype=np.float64)
    return EpisodeStats(
        episodes=int(a.size),
        mean=float(a.mean()),
        std=float(a.std(ddof=1)) if a.size > 1 else 0.0,
        median=float(np.median(a)),
        min=int(a.min()),
        max=int(a.max()),
        frac_500=float(np.mean(a >= cartpole.MAX_STEPS)),
    )


@dataclass(frozen=True)
class TrialRow:
    """Row of trials.csv: one trial, its policy and its held-out test."""

    architecture: str
    bias: bool
    trial: int
    seed: int
    solved: bool
    evaluations: int
    generations: int
    popsize: int
    stop_reason: str
    best_steps: int
    solved_on_reset_seed: int | None
    test_episodes: int
    test_mean_steps: float
    test_std_steps: float
    test_median_steps: float
    test_min_steps: int
    test_max_steps: int
    test_frac_500: float
    test_mirror_agreement: float
    policy_file: str


@dataclass(frozen=True)
class GenerationRow:
    """Row of generations.csv: one CMA-ES generation of a trial."""

    architecture: str
    trial: int
    generation: int
    evaluations: int  # cumulative
    best_steps: int  # best episode in this generation
    best_steps_so_far: int
    sigma: float  # the step size the generation was sampled with


@dataclass(frozen=True)
class TrainingEpisodeRow:
    """Row of train_episodes.csv: one fitness evaluation (episode) of a trial."""

    architecture: str
    trial: int
    evaluation: int
    generation: int
    candidate: int  # 1-based position in its generation
    reset_seed: int
    steps: int


@dataclass(frozen=True)
class HeldOutEpisodeRow:
    """Row of test_episodes.csv: one held-out episode, and its mirrored twin from -s."""

    architecture: str
    trial: int
    episode: int
    reset_seed: int
    steps: int
    mirror_steps: int


@dataclass(frozen=True)
class TrialId:
    """Which trial: the first fields of its spec and of its result."""

    bias: bool
    trial: int  # 1-based
    seed: int  # the trial's seed, from which the whole trial is reproducible

    @property
    def architecture(self) -> str:
        return architecture_name(self.bias)

    @property
    def key(self) -> str:
        return f"{self.architecture}-{self.trial}"


@dataclass(frozen=True)
class TrialResult(TrialId):
    """One trial: training, its policy and the held-out test (the trial log's record)."""

    solved: bool
    evaluations: int
    generations: int
    stop_reason: str
    popsize: int
    best_steps: int  # steps of the solution or of the best candidate
    vector: tuple[float, ...]  # the policy's parameters (order of orlcli.policies.layout)
    solved_on_reset_seed: int | None
    history: tuple[tuple[int, int, int, int, float], ...]  # (gen, evals, best, best so far, sigma)
    train_episodes: tuple[tuple[int, int], ...]  # (reset_seed, steps) in evaluation order
    test_episodes: tuple[tuple[int, int], ...]  # held out: (reset_seed, steps)
    test_mirror_steps: tuple[int, ...]  # steps from the mirrored start -s of each held-out s

    @property
    def policy_file(self) -> str:
        return f"policies/{self.key}.json"

    @property
    def held_out(self) -> EpisodeStats:
        return episode_stats([s for _, s in self.test_episodes])

    @property
    def mirror_agreement(self) -> float:
        """Fraction of held-out starts s where the episode from -s lasts exactly as long."""
        pairs = zip(self.test_episodes, self.test_mirror_steps, strict=True)
        return float(np.mean([m == s for (_, s), m in pairs]))

    def trial_row(self) -> TrialRow:
        h = self.held_out
        return TrialRow(
            self.architecture,
            self.bias,
            self.trial,
            self.seed,
            self.solved,
            self.evaluations,
            self.generations,
            self.popsize,
            self.stop_reason,
            self.best_steps,
            self.solved_on_reset_seed,
            h.episodes,
            h.mean,
            h.std,
            h.median,
            h.min,
            h.max,
            h.frac_500,
            self.mirror_agreement,
            self.policy_file,
        )

    def generation_rows(self) -> list[GenerationRow]:
        return [GenerationRow(self.architecture, self.trial, *h) for h in self.history]

    def training_episode_rows(self) -> list[TrainingEpisodeRow]:
        rows = []
        generation, previous = 0, 0
        bounds = [h[1] for h in self.history]  # cumulative evaluations after each generation
        for i, (seed, steps) in enumerate(self.train_episodes, start=1):
            while i > bounds[generation]:
                previous = bounds[generation]
                generation += 1
            rows.append(
                TrainingEpisodeRow(
                    self.architecture, self.trial, i, generation + 1, i - previous, seed, steps
                )
            )
        return rows

    def held_out_episode_rows(self) -> list[HeldOutEpisodeRow]:
        pairs = zip(self.test_episodes, self.test_mirror_steps, strict=True)
        return [
            HeldOutEpisodeRow(self.architecture, self.trial, i, seed, steps, mirror)
            for i, ((seed, steps), mirror) in enumerate(pairs, start=1)
        ]


@dataclass(frozen=True)
class TrialSpec(TrialId):
    """A picklable task: everything a worker needs to run one trial."""

    start: StartMode
    sigma0: float
    popsize: int | None
    budget: int
    held_out_episodes: int  # the config's test_episodes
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


def run_trial(spec: TrialSpec) -> TrialResult:
    """Train one network with CMA-ES and test it (module-level, so worker processes can run it).

    Torch-free (the kernel, pycma and the layout only), so a worker starts quickly.
    """
    mean_seq, cma_seq, train_seq, held_out_seq = np.random.SeedSequence(spec.seed).spawn(4)
    n = n_params(spec.bias)
    x0 = generator(mean_seq).normal(0.0, spec.init_std, size=n)
    popsize = spec.popsize if spec.popsize is not None else default_popsize(n)
    optimizer = CMAES(x0, spec.sigma0, cma_seq, popsize=popsize, ftarget=FTARGET)
    evaluator = CartPoleMLPEvaluator(
        spec.bias, generator(train_seq), fixed=spec.start is StartMode.FIXED
    )
    search: SearchResult = run_search(optimizer, evaluator, spec.budget)
    held_out_seeds = draw_reset_seeds(generator(held_out_seq), spec.held_out_episodes, 1)
    steps = balance_steps(search.x_best, spec.bias, held_out_seeds)
    mirror_steps = balance_steps(search.x_best, spec.bias, held_out_seeds, mirrored=True)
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
        **fields_of(spec, TrialId),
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
        test_episodes=tuple((s, int(n)) for s, n in zip(held_out_seeds, steps, strict=True)),
        test_mirror_steps=tuple(int(m) for m in mirror_steps),
    )


# ----------------------------------------------------------------------------- statistics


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
    test_mean_steps: Interval  # mean over solved trials of each solution's held-out mean
    test_median_steps: Interval  # median of the same per-solution means
    test_frac_500: float | None  # pooled fraction of solutions' held-out episodes reaching 500
    mirror_agreement: float | None  # mean over solutions: P(same length from s and from -s)
    note: str  # what the statistics are over; says so when no trial solved (they are null)


def summarise_architecture(bias: bool, trials: Sequence[TrialResult]) -> ArchitectureSummary:
    solved = [t for t in trials if t.solved]
    reasons: dict[str, int] = {}
    for t in trials:
        reasons[t.stop_reason] = reasons.get(t.stop_reason, 0) + 1
    evals = [t.evaluations for t in solved]
    means = [t.held_out.mean for t in solved]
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
        test_mean_steps=mean_ci(means, support=(0.0, float(cartpole.MAX_STEPS))),
        test_median_steps=median_ci(means),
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


def rank_test(
    quantity: str, bias: Sequence[float], nobias: Sequence[float], note: str
) -> MannWhitney:
    """The Mann-Whitney test of ``quantity``; all null (and said so) when a sample is empty."""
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
    tested = mann_whitney(bias, nobias)
    assert tested is not None  # both samples have values
    u_statistic, p_value = tested

    def med(v: Sequence[float]) -> float:
        return float(np.median(np.asarray(v, dtype=np.float64)))

    return MannWhitney(
        quantity, len(bias), len(nobias), med(bias), med(nobias), u_statistic, p_value, note
    )


@dataclass(frozen=True)
class Comparison:
    evaluations: MannWhitney
    test_steps: MannWhitney
    reading: str


def compare(bias_trials: Sequence[TrialResult], nobias_trials: Sequence[TrialResult]) -> Comparison:
    """Mann-Whitney U for evaluations-to-solve and held-out length, and a plain reading."""

    def to_solve(ts: Sequence[TrialResult]) -> list[float]:
        return [float(t.evaluations) if t.solved else math.inf for t in ts]

    evals = rank_test(
        "evaluations to solve",
        to_solve(bias_trials),
        to_solve(nobias_trials),
        "all trials; an unsolved trial ranks as the slowest (infinite evaluations)",
    )
    lengths = rank_test(
        "mean test steps",
        [t.held_out.mean for t in bias_trials if t.solved],
        [t.held_out.mean for t in nobias_trials if t.solved],
        "one value per solution (its mean over the test episodes)",
    )
    return Comparison(evals, lengths, neuroevo_reading(evals, lengths))


# ----------------------------------------------------------------------------- a run


@dataclass(frozen=True)
class NeuroevoResult:
    config: NeuroevoConfig
    trials: tuple[TrialResult, ...]  # architecture-major, trial order
    by_architecture: tuple[ArchitectureSummary, ...]
    comparison: Comparison | None

    def tables(self) -> tuple[Table, ...]:
        trials = self.trials
        return (
            Table("trials.csv", TrialRow, [t.trial_row() for t in trials]),
            Table(
                "generations.csv", GenerationRow, [r for t in trials for r in t.generation_rows()]
            ),
            Table(
                "train_episodes.csv",
                TrainingEpisodeRow,
                [r for t in trials for r in t.training_episode_rows()],
            ),
            Table(
                "test_episodes.csv",
                HeldOutEpisodeRow,
                [r for t in trials for r in t.held_out_episode_rows()],
            ),
        )

    def documents(self) -> list[tuple[str, dict]]:
        """Each trial's policy file (``orlcli.policies.layout`` schema)."""
        return [
            (t.policy_file, policy_document(np.asarray(t.vector), t.bias, t.solved_on_reset_seed))
            for t in self.trials
        ]

    def results(self) -> dict[str, Any]:
        """summary.json ``results``, the same in every run with the same seed and options.

        A resumed run gives the same results as an uninterrupted one, so how many trials
        came from the log is not part of them; each trial's time is the run's timing
        (summary.json ``timing.tasks``), not a result.
        """
        return {
            "trials": [
                {
                    "bias": t.bias,
                    "trial": t.trial,
                    "seed": t.seed,
                    "solved": t.solved,
                    "evaluations": t.evaluations,
                    "generations": t.generations,
                    "test_mean_steps": t.held_out.mean,
                    "policy_file": t.policy_file,
                    "stop_reason": t.stop_reason,
                }
                for t in self.trials
            ],
            "by_architecture": {s.architecture: to_json(s) for s in self.by_architecture},
            "comparison": None if self.comparison is None else to_json(self.comparison),
        }


def run_neuroevo(config: NeuroevoConfig, **sweep: Unpack[SweepSettings]) -> NeuroevoResult:
    """Every trial (those finished in the log are reused), then the summaries and comparison.

    ``sweep``'s log is a trial log (``orlcli.output.trial_log.TrialLog``) keyed like
    ``bias-3``; results do not depend on its ``workers`` or ``dask_address``.
    """
    from orlcli.progress import SILENT, note_compiling

    note_compiling(sweep.get("progress", SILENT), "CartPole", cartpole.kernels_ready())
    # Compile (or load from cache) the kernel here, so workers load it instead of compiling it.
    cartpole.rollout_mlp(np.zeros((1, 25)), False, np.zeros((1, 4)), 1)
    cartpole.rollout_policy(np.zeros(25), False, np.zeros((1, 4)), 1)
    trials = tuple(
        run_sweep(run_trial, trial_specs(config), TrialResult, description="trials", **sweep)
    )
    summaries = tuple(
        summarise_architecture(b, [t for t in trials if t.bias == b]) for b in config.architectures
    )
    comparison = None
    if config.compare:
        comparison = compare([t for t in trials if t.bias], [t for t in trials if not t.bias])
    return NeuroevoResult(config, trials, summaries, comparison)


# ----------------------------------------------------------------------------- saved policies


@dataclass(frozen=True)
class RetestConfig:
    """Options of ``orl neuroevo --evaluate FILE``."""

    file: str = ""  # the policy file re-tested
    test_episodes: int = 100  # random-start episodes
    seed: int = 0  # run seed; the starts come from its stream 3

    def __post_init__(self) -> None:
        _check_episodes(self.test_episodes)


@dataclass(frozen=True)
class RetestEpisodeRow:
    """Row of test_episodes.csv of ``--evaluate``: one episode of the saved policy."""

    episode: int
    reset_seed: int
    steps: int


@dataclass(frozen=True)
class PolicyRetest:
    """A saved policy re-tested from random starts (``--evaluate FILE``)."""

    file: str
    bias: bool
    solved_on_reset_seed: int | None
    replay_steps: int | None  # steps from solved_on_reset_seed (500 if it still solves)
    episodes: tuple[tuple[int, int], ...]  # (reset_seed, steps)
    stats: EpisodeStats = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stats", episode_stats([s for _, s in self.episodes]))

    def tables(self) -> tuple[Table, ...]:
        rows = [RetestEpisodeRow(i, s, n) for i, (s, n) in enumerate(self.episodes, start=1)]
        return (Table("test_episodes.csv", RetestEpisodeRow, rows),)

    def results(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "bias": self.bias,
            "solved_on_reset_seed": self.solved_on_reset_seed,
            "replay_steps": self.replay_steps,
            "test": to_json(self.stats),
        }


def retest_policy(
    config: RetestConfig,
    vector: np.ndarray,
    bias: bool,
    solved_on_reset_seed: int | None,
    *,
    progress: Progress = SILENT,
) -> PolicyRetest:
    """Run a saved policy from ``config.test_episodes`` random starts (stream 3 of the seed).

    ``vector``, ``bias`` and ``solved_on_reset_seed`` are what
    ``orlcli.inputs.read_policy_file`` gives for ``config.file``.
    """
    progress.start("episodes", config.test_episodes)
    (seq,) = child_sequences(config.seed, 1, STREAM_RETEST)
    seeds = draw_reset_seeds(generator(seq), config.test_episodes, 1)
    steps = balance_steps(vector, bias, seeds)
    replay = None
    if solved_on_reset_seed is not None:
        replay = int(balance_steps(vector, bias, [solved_on_reset_seed])[0])
    progress.advance(config.test_episodes)
    return PolicyRetest(
        config.file,
        bias,
        solved_on_reset_seed,
        replay,
        tuple((s, int(n)) for s, n in zip(seeds, steps, strict=True)),
    )
