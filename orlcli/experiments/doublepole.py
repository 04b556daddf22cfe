"""Double-pole balancing with CMA-ES, random weight guessing and eNAC (the paper's Table 1, Fig. 1).

Protocol (Heidrich-Meisner & Igel 2008; docs/doublepole.md "What runs"):

- a *setting* is one optimizer with one value of its swept parameter: CMA-ES with
  an initial step size ``sigma0``, random search with a box ``theta_max``, or eNAC
  with a step size ``alpha`` and an initial ``nac_sigma``;
- a setting runs ``trials`` independent trials; a trial has a budget of ``budget``
  episodes and succeeds at its first 1000-step episode;
- CMA-ES: theta0 = 0, lambda = 6, mu = 3, pycma's algorithm and defaults but
  without the active covariance update (``cma_active``, off as in the paper's
  Shark 2.3); a candidate outside [-50, 50]^6 is redrawn and costs no episode
  (bounded redrawing with a counted clipping fallback). Two engines run it
  (``cma_engine``): "batch" (``orlcli.algos.batch_cmaes``) runs ``CMA_CHUNK``
  trials of a setting in lockstep as one task, "pycma" runs pycma itself one trial
  per task (``BoxedCMAES``), and alone has the active update and pycma's own
  termination criteria (``cma_stop``). These are ignored by default, so every trial
  has the whole budget, as in the paper: honoured, ``tolfun`` ends every trial at
  sigma0 <= 0.01 after one generation (all six candidates balance the same 5
  steps), where the paper solves 151 and 172 of 500; ``flat_escape`` adds the
  flat-fitness step-size increase of Hansen's reference code (docs/paper.md);
- random search draws theta uniformly from [-theta_max, theta_max]^6;
- eNAC (``orlcli.algos.enac``) starts at theta = 0, or uniformly in the ball of
  radius ``start_radius`` around the paper's theta* (Fig. 1d); each update runs
  the deterministic policy once (its fitness) and ``nac_episodes`` stochastic
  episodes, and every one of them is an episode of the budget. A trial runs in one
  compiled call (``orlcli.algos.enac_kernel``), bit for bit the ask/tell loop of
  ``EpisodicNAC`` over ``LinearPolicyEvaluator``.

Seeds. The trials of a setting come from stream (optimizer, crc32 of the setting's
label) of the run seed, so a setting's trials are the same whichever other settings
run beside it. Each trial's seed spawns the optimizer's generator, the eNAC
exploration noise and the eNAC start.
"""

from __future__ import annotations

import enum
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Unpack

import numpy as np

from orlcli.algos.batch_cmaes import BatchCMAES, run_lockstep
from orlcli.algos.cmaes import BoxedCMAES
from orlcli.algos.enac_kernel import run_enac_trial
from orlcli.algos.random_search import RandomSearch
from orlcli.algos.search import Evaluation, run_search
from orlcli.envs import doublepole
from orlcli.errors import ConfigError, check_range
from orlcli.experiments.published import (
    CMA_POPSIZE,
    LEVEL,
    PAPER_ALPHA,
    PAPER_BUDGET,
    PAPER_NAC_SIGMA,
    PAPER_SIGMA0,
    PAPER_THETA_MAX,
    PAPER_TRIALS,
    paper_successes,
)
from orlcli.progress import SILENT, Progress, note_compiling
from orlcli.records import Table, fields_of, to_json
from orlcli.seeding import generator, int_seed
from orlcli.stats import two_proportions, wilson_interval
from orlcli.sweep import SweepSettings, run_sweep


class OptimizerName(enum.StrEnum):
    CMA = "cma"
    RANDOM = "random"
    NAC = "nac"


#: The parameter each optimizer sweeps (eNAC also sweeps nac_sigma); a StrEnum key is its
#: name, so the plain name (a CSV's "optimizer" column) looks it up too.
PARAMETER: dict[str, str] = {
    OptimizerName.CMA: "sigma0",
    OptimizerName.RANDOM: "theta_max",
    OptimizerName.NAC: "alpha",
}
#: Seed streams of the run seed, per optimizer.
STREAM = {OptimizerName.CMA: 1, OptimizerName.RANDOM: 2, OptimizerName.NAC: 3}
#: The CMA-ES engines: pycma's algorithm batched over trials, or pycma itself.
CMA_ENGINES = ("batch", "pycma")
#: Trials of a CMA-ES setting per task of the batched engine: the more in one lockstep, the
#: fuller the kernel's vector lanes and the less Python per candidate; a setting of 500 is
#: 2 tasks, so two workers share it and an interrupted run resumes within it.
CMA_CHUNK = 250
#: Random-search candidates scored per kernel call (does not change the search).
RANDOM_BATCH = 100


@dataclass(frozen=True)
class Setting:
    """One optimizer with one value of its swept parameter."""

    optimizer: str
    value: float
    nac_sigma: float | None = None  # eNAC only

    @property
    def parameter(self) -> str:
        return PARAMETER[OptimizerName(self.optimizer)]

    @property
    def label(self) -> str:
        text = f"{self.optimizer} {self.parameter}={self.value:g}"
        if self.nac_sigma is not None:
            text += f" nac_sigma={self.nac_sigma:g}"
        return text


@dataclass(frozen=True)
class SettingColumns:
    """The columns that name a setting: the first ones of table1.csv and of curves.csv."""

    optimizer: str
    parameter: str
    value: float
    nac_sigma: float | None


def _positive_list(name: str, values: Sequence[float], most: float) -> tuple[float, ...]:
    accepts = f"a non-empty comma-separated list of numbers > 0 and at most {most:g}"
    if len(values) == 0:
        raise ConfigError(name, accepts, "an empty list")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(name, accepts, v)
        if not (math.isfinite(v) and 0 < v <= most):
            raise ConfigError(name, accepts, v)
        out.append(float(v))
    # A setting's label (and so its seed stream and resume key) prints the value with
    # :g, so two values equal to 6 significant digits would share trials; refuse them.
    if len({f"{v:g}" for v in out}) != len(out):
        raise ConfigError(
            name,
            accepts + ", each value once (to 6 significant digits)",
            ",".join(f"{v:g}" for v in out),
        )
    return tuple(out)


@dataclass(frozen=True)
class DoublePoleConfig:
    """Options of ``orl doublepole``."""

    optimizers: tuple[str, ...] = ("cma", "random")  # which rows of Table 1 to run
    sigma0: tuple[float, ...] = PAPER_SIGMA0  # CMA-ES initial step sizes
    theta_max: tuple[float, ...] = PAPER_THETA_MAX  # random-search box half-widths
    alpha: tuple[float, ...] = PAPER_ALPHA  # eNAC step sizes
    nac_sigma: tuple[float, ...] = PAPER_NAC_SIGMA  # eNAC initial exploration sigma
    nac_episodes: int = 8  # stochastic episodes per eNAC update (at least n + 1 = 8)
    start_radius: float | None = None  # eNAC starts in this ball around theta* (None: at 0)
    trials: int = PAPER_TRIALS  # independent trials per setting
    budget: int = PAPER_BUDGET  # episodes per trial
    max_redraws: int = 1000  # CMA-ES redraws of one outside candidate before clipping it
    cma_stop: bool = False  # end a CMA-ES trial on pycma's own termination criteria
    flat_escape: bool = False  # CMA-ES: enlarge sigma after a flat generation (purecmaes.m)
    cma_engine: str | None = None  # "batch" or "pycma"; None: pycma if cma_active or cma_stop
    cma_active: bool = False  # CMA-ES with pycma's active covariance update (pycma only)
    seed: int = 0  # run seed; every draw derives from it

    RESOLVED = ("settings_count",)

    def __post_init__(self) -> None:
        names = []
        for name in self.optimizers:
            try:
                names.append(OptimizerName(str(name)).value)
            except ValueError:
                raise ConfigError(
                    "optimizer", "cma, random or nac (comma-separated)", name
                ) from None
        if not names:
            raise ConfigError("optimizer", "cma, random or nac (comma-separated)", "an empty list")
        if len(set(names)) != len(names):
            raise ConfigError("optimizer", "each of cma, random, nac at most once", ",".join(names))
        object.__setattr__(self, "optimizers", tuple(names))
        object.__setattr__(self, "sigma0", _positive_list("sigma0", self.sigma0, 1e3))
        object.__setattr__(self, "theta_max", _positive_list("theta_max", self.theta_max, 1e6))
        object.__setattr__(self, "alpha", _positive_list("alpha", self.alpha, 1e3))
        object.__setattr__(self, "nac_sigma", _positive_list("nac_sigma", self.nac_sigma, 1e6))
        check_range(
            "nac_episodes", self.nac_episodes, 8, 10_000, "an integer from 8 (n + 1) to 10000"
        )
        if self.start_radius is not None and not (
            math.isfinite(self.start_radius) and 0 <= self.start_radius <= 100
        ):
            raise ConfigError("start_radius", "a number from 0 to 100", self.start_radius)
        check_range("trials", self.trials, 1, 100_000, "an integer from 1 to 100000")
        check_range("budget", self.budget, 1, 10_000_000, "an integer from 1 to 1e7")
        check_range("max_redraws", self.max_redraws, 0, 1_000_000, "an integer from 0 to 1e6")
        check_range("seed", self.seed, 0, 2**32 - 1, "an integer from 0 to 2^32-1")
        engine = self.cma_engine
        if engine is None:
            engine = "pycma" if self.cma_active or self.cma_stop else "batch"
        if engine not in CMA_ENGINES:
            raise ConfigError("cma_engine", "batch or pycma", engine)
        object.__setattr__(self, "cma_engine", engine)
        needs_pycma = {"cma_active": "active update", "cma_stop": "pycma termination criteria"}
        for name, what in needs_pycma.items():
            if engine == "batch" and getattr(self, name):
                raise ConfigError(
                    name, f"only --cma-engine pycma (the batched engine has no {what})"
                )

    @property
    def settings(self) -> tuple[Setting, ...]:
        out: list[Setting] = []
        for name in self.optimizers:
            if name == OptimizerName.CMA:
                out += [Setting(name, v) for v in self.sigma0]
            elif name == OptimizerName.RANDOM:
                out += [Setting(name, v) for v in self.theta_max]
            else:
                out += [Setting(name, a, s) for a in self.alpha for s in self.nac_sigma]
        return tuple(out)

    @property
    def settings_count(self) -> int:
        return len(self.settings)


# ----------------------------------------------------------------------------- evaluation


class LinearPolicyEvaluator:
    """One double-pole episode per candidate, the population in one compiled call.

    A candidate is theta (6 columns), or (theta, sigma) (7 columns) for eNAC: sigma
    = 0 is the deterministic policy, sigma > 0 the Gaussian one, whose exploration
    noise comes from ``noise_rng``. Fitness is -steps (pycma minimises); records are
    ``(steps, grad_sum)`` with grad_sum None for deterministic episodes. ``run_search``
    over ``EpisodicNAC`` with this evaluator is the reference that the compiled
    ``run_nac_trial`` equals.
    """

    def __init__(self, noise_rng: np.random.Generator | None = None) -> None:
        self.noise_rng = noise_rng

    def evaluate(self, candidates: np.ndarray) -> Evaluation:
        candidates = np.asarray(candidates, dtype=np.float64)
        k = len(candidates)
        steps = np.empty(k, dtype=np.int64)
        grads: list[np.ndarray | None] = [None] * k
        thetas = candidates[:, : doublepole.N_STATE]
        sigmas = (
            candidates[:, doublepole.N_STATE]
            if candidates.shape[1] > doublepole.N_STATE
            else np.zeros(k)
        )
        deterministic = np.flatnonzero(sigmas == 0)
        if deterministic.size:
            steps[deterministic] = doublepole.rollout_linear(thetas[deterministic])
        stochastic = np.flatnonzero(sigmas != 0)
        if stochastic.size:
            assert self.noise_rng is not None, "stochastic candidates need a noise generator"
            noise = self.noise_rng.standard_normal((stochastic.size, doublepole.MAX_STEPS))
            n, g = doublepole.stochastic_rollouts(thetas[stochastic], sigmas[stochastic], noise)
            steps[stochastic] = n
            for row, i in enumerate(stochastic):
                grads[i] = g[row]
        return Evaluation(
            fitness=-steps.astype(np.float64),
            solved=steps >= doublepole.MAX_STEPS,
            records=[(int(s), g) for s, g in zip(steps, grads, strict=True)],
        )


# ----------------------------------------------------------------------------- trials


@dataclass(frozen=True)
class TrialSpec:
    """A picklable task: everything a worker needs to run one trial."""

    setting: Setting
    trial: int  # 1-based
    seed: int
    budget: int
    max_redraws: int
    cma_stop: bool
    flat_escape: bool
    cma_engine: str
    cma_active: bool
    nac_episodes: int
    start_radius: float | None

    @property
    def key(self) -> str:
        """The trial's resume-log key, the same as its ``TrialResult.key``."""
        return trial_key(self.setting, self.trial)

    def result(self, **outcome: Any) -> TrialResult:
        """This trial's ``TrialResult``: its setting and seed, and the run's ``outcome``."""
        return TrialResult(
            optimizer=OptimizerName(self.setting.optimizer).value,
            value=self.setting.value,
            nac_sigma=self.setting.nac_sigma,
            trial=self.trial,
            seed=self.seed,
            **outcome,
        )

    def cma_options(self) -> dict[str, Any]:
        """What both CMA-ES engines take from the trial: the paper's box and population."""
        return {
            "bound": doublepole.BOX,
            "max_redraws": self.max_redraws,
            "popsize": CMA_POPSIZE,
            "flat_sigma_increase": self.flat_escape,
        }


def trial_key(setting: Setting, trial: int) -> str:
    """The resume-log key of trial ``trial`` of ``setting``."""
    return f"{setting.label} #{trial}"


@dataclass(frozen=True)
class TrialOutcome:
    """What trials.csv and the trial log both hold of a trial: its setting, seed and outcome."""

    optimizer: str
    value: float
    nac_sigma: float | None
    trial: int
    seed: int
    solved: bool
    episodes: int  # episodes used: up to and including the solving one, or the budget
    best_steps: int
    stop_reason: str
    redraws: int  # CMA-ES candidates discarded outside the box (cost no episode)
    fallbacks: int  # CMA-ES candidates clipped into the box after max_redraws
    flat_generations: int  # CMA-ES generations with best fitness = ceil(0.7 lambda)-th best
    skipped_updates: int  # eNAC updates skipped because the regression was not finite


@dataclass(frozen=True)
class TrialResult(TrialOutcome):
    """One trial, as the trial log holds it (``orlcli.records.to_json`` / ``from_json``)."""

    theta_best: tuple[float, ...]  # the solution, or the best policy seen (first on ties)
    curve: tuple[tuple[int, int], ...]  # (episode, best steps so far) where the best rose

    @property
    def setting(self) -> Setting:
        return Setting(self.optimizer, self.value, self.nac_sigma)

    @property
    def key(self) -> str:
        return trial_key(self.setting, self.trial)

    def row(self) -> TrialRow:
        return TrialRow(*fields_of(self, TrialOutcome).values(), *self.theta_best)


@dataclass(frozen=True)
class TrialRow(TrialOutcome):
    """Row of trials.csv: a trial without its curve, theta_best spread out."""

    theta_1: float
    theta_2: float
    theta_3: float
    theta_4: float
    theta_5: float
    theta_6: float


def setting_stream(setting: Setting) -> tuple[int, int]:
    """The seed path of a setting's trials (stable whatever else runs beside it)."""
    return STREAM[OptimizerName(setting.optimizer)], zlib.crc32(setting.label.encode())


def trial_specs(config: DoublePoleConfig) -> list[TrialSpec]:
    """Every trial of the run, setting-major, with its seed."""
    specs = []
    for setting in config.settings:
        root = np.random.SeedSequence(config.seed, spawn_key=setting_stream(setting))
        for t, seq in enumerate(root.spawn(config.trials), start=1):
            specs.append(
                TrialSpec(
                    setting,
                    t,
                    int_seed(seq),
                    config.budget,
                    config.max_redraws,
                    config.cma_stop,
                    config.flat_escape,
                    str(config.cma_engine),
                    config.cma_active,
                    config.nac_episodes,
                    config.start_radius,
                )
            )
    return specs


def uniform_in_ball(rng: np.random.Generator, center: np.ndarray, radius: float) -> np.ndarray:
    """A point uniform in the ball of ``radius`` around ``center``."""
    direction = rng.standard_normal(center.size)
    direction /= np.linalg.norm(direction)
    return center + radius * rng.uniform() ** (1.0 / center.size) * direction


def best_so_far_curve(steps: Sequence[int]) -> tuple[tuple[int, int], ...]:
    """The (episode, best so far) points where the best episode length rose."""
    points = []
    best = 0
    for episode, s in enumerate(steps, start=1):
        if s > best:
            best = int(s)
            points.append((episode, best))
    return tuple(points)


def run_trial(spec: TrialSpec) -> TrialResult:
    """One trial of one setting (module-level, so worker processes can run it)."""
    name = OptimizerName(spec.setting.optimizer)
    if name is OptimizerName.CMA and spec.cma_engine == "batch":
        return run_batch(TrialBatch((spec,))).trials[0]
    if name is OptimizerName.NAC:
        return run_nac_trial(spec)
    opt_seq = np.random.SeedSequence(spec.seed).spawn(3)[0]
    evaluator = LinearPolicyEvaluator()
    optimizer: Any
    if name is OptimizerName.CMA:
        optimizer = BoxedCMAES(
            np.zeros(doublepole.N_STATE),
            spec.setting.value,
            opt_seq,
            honour_stop=spec.cma_stop,
            active=spec.cma_active,
            **spec.cma_options(),
        )
    else:
        optimizer = RandomSearch(
            doublepole.N_STATE, spec.setting.value, generator(opt_seq), RANDOM_BATCH
        )
    search = run_search(optimizer, evaluator, spec.budget)
    steps = [r[0] for r in search.records]
    return spec.result(
        solved=search.solved,
        episodes=search.evaluations,
        best_steps=int(search.record_best[0]),
        theta_best=tuple(float(v) for v in search.x_best[: doublepole.N_STATE]),
        stop_reason=search.stop_reason,
        redraws=int(getattr(optimizer, "redraws", 0)),
        fallbacks=int(getattr(optimizer, "fallbacks", 0)),
        flat_generations=int(getattr(optimizer, "flat_generations", 0)),
        skipped_updates=int(getattr(optimizer, "skipped_updates", 0)),
        curve=best_so_far_curve(steps),
    )


def run_nac_trial(spec: TrialSpec, *, vectorised: bool = True) -> TrialResult:
    """One eNAC trial in one compiled call (``orlcli.algos.enac_kernel.run_enac_trial``).

    The trial is bit for bit the one ``run_search`` gives over ``EpisodicNAC`` and
    ``LinearPolicyEvaluator`` with the same start and noise generator, with each
    update's episodes run together (``vectorised``) or one at a time.
    """
    _opt_seq, noise_seq, start_seq = np.random.SeedSequence(spec.seed).spawn(3)
    theta0 = np.zeros(doublepole.N_STATE)
    if spec.start_radius is not None:
        center = np.array(doublepole.THETA_STAR)
        theta0 = uniform_in_ball(generator(start_seq), center, spec.start_radius)
    assert spec.setting.nac_sigma is not None
    trial = run_enac_trial(
        theta0,
        spec.setting.nac_sigma,
        spec.setting.value,
        spec.nac_episodes,
        spec.budget,
        generator(noise_seq),
        vectorised=vectorised,
    )
    return spec.result(
        solved=trial.solved,
        episodes=trial.episodes,
        best_steps=trial.best_steps,
        theta_best=trial.theta_best,
        stop_reason=trial.stop_reason,
        redraws=0,
        fallbacks=0,
        flat_generations=0,
        skipped_updates=trial.skipped_updates,
        curve=trial.curve,
    )


@dataclass(frozen=True)
class TrialBatch:
    """A picklable task: consecutive trials of one CMA-ES setting, for the batched engine."""

    trials: tuple[TrialSpec, ...]

    @property
    def key(self) -> str:
        """The resume-log key of the batch: ``<setting label> #<first>-<last>``."""
        first, last = self.trials[0], self.trials[-1]
        return f"{first.setting.label} #{first.trial}-{last.trial}"


@dataclass(frozen=True)
class BatchResult:
    """The trials of a ``TrialBatch``, as the trial log holds them under the batch's key."""

    trials: tuple[TrialResult, ...]


def run_batch(batch: TrialBatch) -> BatchResult:
    """The batch's CMA-ES trials in lockstep, each from its own seed as ``run_trial`` seeds it.

    Each trial draws from the generator ``BoxedCMAES`` would build from its seed, and
    no trial's arithmetic depends on the others', so a trial's result is the same in
    any batch.
    """
    first = batch.trials[0]
    generators = [generator(np.random.SeedSequence(t.seed).spawn(3)[0]) for t in batch.trials]
    optimizer = BatchCMAES(
        np.zeros(doublepole.N_STATE), first.setting.value, generators, **first.cma_options()
    )

    def evaluate(thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = doublepole.rollout_linear(thetas)
        return -steps.astype(np.float64), steps >= doublepole.MAX_STEPS

    done = run_lockstep(optimizer, evaluate, first.budget)
    return BatchResult(
        tuple(
            spec.result(
                solved=t.solved,
                episodes=t.evaluations,
                best_steps=int(-t.f_best),
                theta_best=tuple(float(v) for v in t.x_best),
                stop_reason="solved" if t.solved else "budget",
                redraws=t.redraws,
                fallbacks=t.fallbacks,
                flat_generations=t.flat_generations,
                skipped_updates=0,
                curve=tuple((e, int(-f)) for e, f in t.improvements),
            )
            for spec, t in zip(batch.trials, done, strict=True)
        )
    )


def task_specs(config: DoublePoleConfig) -> list[TrialSpec | TrialBatch]:
    """The sweep's tasks: one per trial, except batches of ``CMA_CHUNK`` for the batched engine."""
    tasks: list[TrialSpec | TrialBatch] = []
    for spec in trial_specs(config):
        batched = spec.setting.optimizer == OptimizerName.CMA and spec.cma_engine == "batch"
        last = tasks[-1] if tasks else None
        if not batched:
            tasks.append(spec)
        elif (
            isinstance(last, TrialBatch)
            and last.trials[0].setting == spec.setting
            and len(last.trials) < CMA_CHUNK
        ):
            tasks[-1] = TrialBatch((*last.trials, spec))
        else:
            tasks.append(TrialBatch((spec,)))
    return tasks


def run_task(task: TrialSpec | TrialBatch) -> TrialResult | BatchResult:
    """One task of the sweep (module-level, so worker processes can run it)."""
    return run_batch(task) if isinstance(task, TrialBatch) else run_trial(task)


# ----------------------------------------------------------------------------- summaries


def episode_grid(budget: int, points: int = 200) -> np.ndarray:
    """Episodes at which Fig. 1's curves are sampled: log-spaced from 1 to the budget."""
    return np.unique(np.round(np.geomspace(1, budget, points)).astype(np.int64))


def curve_values(curve: Sequence[tuple[int, int]], grid: np.ndarray) -> np.ndarray:
    """Best steps so far at each grid episode (0 before the first episode)."""
    if not curve:
        return np.zeros(grid.size)
    episodes = np.array([e for e, _ in curve])
    bests = np.array([b for _, b in curve], dtype=np.float64)
    index = np.searchsorted(episodes, grid, side="right") - 1
    return np.where(index >= 0, bests[np.maximum(index, 0)], 0.0)


@dataclass(frozen=True)
class SettingSummary(SettingColumns):
    """One row of Table 1."""

    label: str
    trials: int
    successes: int
    success_rate: float
    ci_low: float  # Wilson 95%
    ci_high: float
    paper_successes: int | None  # out of 500; None where the paper gives no count
    paper_rate: float | None
    paper_p_value: float | None  # Fisher's exact test, ours against the paper's count
    episodes_median_solved: float | None  # median episodes to success over solved trials
    best_steps_median: float
    redraws: int
    fallbacks: int
    skipped_updates: int


@dataclass(frozen=True)
class Comparison:
    """CMA-ES against another optimizer on one pair of settings (the paper's chi-square tests)."""

    cma_value: float
    other: str
    other_value: float
    other_nac_sigma: float | None
    cma_successes: int
    other_successes: int
    trials_cma: int
    trials_other: int
    chi2: float | None
    chi2_p_value: float | None
    fisher_p_value: float
    better: str  # "cma", the other optimizer's name, or "neither" (p >= 0.05)


def summarise_setting(
    setting: Setting, trials: Sequence[TrialResult], start_radius: float | None = None
) -> SettingSummary:
    """One row of Table 1; ``start_radius`` is the eNAC start ball of the run (None: theta = 0)."""
    n = len(trials)
    successes = sum(t.solved for t in trials)
    low, high = wilson_interval(successes, n)
    paper = paper_successes(setting.optimizer, setting.value, setting.nac_sigma)
    if setting.optimizer == OptimizerName.NAC and start_radius is not None:
        paper = None  # the paper's eNAC counts start at theta = 0; Fig. 1d's start has none
    paper_p = None
    if paper is not None:
        paper_p = two_proportions(successes, n, paper, PAPER_TRIALS)[2]
    solved_episodes = [t.episodes for t in trials if t.solved]
    return SettingSummary(
        **fields_of(setting, SettingColumns),
        label=setting.label,
        trials=n,
        successes=successes,
        success_rate=successes / n,
        ci_low=low,
        ci_high=high,
        paper_successes=paper,
        paper_rate=None if paper is None else paper / PAPER_TRIALS,
        paper_p_value=paper_p,
        episodes_median_solved=float(np.median(solved_episodes)) if solved_episodes else None,
        best_steps_median=float(np.median([t.best_steps for t in trials])),
        redraws=sum(t.redraws for t in trials),
        fallbacks=sum(t.fallbacks for t in trials),
        skipped_updates=sum(t.skipped_updates for t in trials),
    )


def compare_with_cma(rows: Sequence[SettingSummary]) -> tuple[Comparison, ...]:
    """Every CMA-ES setting against every setting of the other optimizers."""
    out = []
    for cma in (r for r in rows if r.optimizer == OptimizerName.CMA):
        for other in (r for r in rows if r.optimizer != OptimizerName.CMA):
            chi2, chi2_p, fisher_p = two_proportions(
                cma.successes, cma.trials, other.successes, other.trials
            )
            p = chi2_p if chi2_p is not None else fisher_p
            better = "neither"
            if p < LEVEL and cma.success_rate != other.success_rate:
                better = "cma" if cma.success_rate > other.success_rate else other.optimizer
            out.append(
                Comparison(
                    cma.value,
                    other.optimizer,
                    other.value,
                    other.nac_sigma,
                    cma.successes,
                    other.successes,
                    cma.trials,
                    other.trials,
                    chi2,
                    chi2_p,
                    fisher_p,
                    better,
                )
            )
    return tuple(out)


@dataclass(frozen=True)
class CurveSummary:
    """Fig. 1 for one setting: quartiles over trials of the best steps so far, per episode."""

    setting: Setting
    episodes: tuple[int, ...]
    median: tuple[float, ...]
    q25: tuple[float, ...]
    q75: tuple[float, ...]

    def points(self) -> list[CurvePoint]:
        columns = fields_of(self.setting, SettingColumns)
        return [
            CurvePoint(**columns, episode=e, median=m, q25=low, q75=high)
            for e, m, low, high in zip(self.episodes, self.median, self.q25, self.q75, strict=True)
        ]


@dataclass(frozen=True)
class CurvePoint(SettingColumns):
    """Row of curves.csv: one setting's quartiles of the best steps so far at one episode."""

    episode: int
    median: float
    q25: float
    q75: float


def summarise_curves(setting: Setting, trials: Sequence[TrialResult], budget: int) -> CurveSummary:
    grid = episode_grid(budget)
    values = np.array([curve_values(t.curve, grid) for t in trials])
    q25, median, q75 = np.percentile(values, [25, 50, 75], axis=0)
    return CurveSummary(
        setting,
        tuple(int(e) for e in grid),
        tuple(float(v) for v in median),
        tuple(float(v) for v in q25),
        tuple(float(v) for v in q75),
    )


@dataclass(frozen=True)
class DoublePoleResult:
    config: DoublePoleConfig
    trials: tuple[TrialResult, ...]  # setting-major, trial order
    settings: tuple[SettingSummary, ...]
    comparisons: tuple[Comparison, ...]
    curves: tuple[CurveSummary, ...]

    def tables(self) -> tuple[Table, ...]:
        """table1.csv, comparisons.csv (when CMA-ES ran beside another), trials.csv, curves.csv."""
        comparisons = (Table("comparisons.csv", Comparison, self.comparisons),)
        return (
            Table("table1.csv", SettingSummary, self.settings),
            *(comparisons if self.comparisons else ()),
            Table("trials.csv", TrialRow, [t.row() for t in self.trials]),
            Table("curves.csv", CurvePoint, [p for c in self.curves for p in c.points()]),
        )

    def results(self) -> dict[str, Any]:
        """summary.json ``results``, the same in every run with the same seed and options."""
        trials = self.trials
        return {
            "settings": [to_json(s) for s in self.settings],
            "comparisons": [to_json(c) for c in self.comparisons],
            "totals": {
                "trials": len(trials),
                "successes": sum(t.solved for t in trials),
                "episodes": sum(t.episodes for t in trials),
                "redraws": sum(t.redraws for t in trials),
                "fallbacks": sum(t.fallbacks for t in trials),
                "flat_generations": sum(t.flat_generations for t in trials),
                "skipped_updates": sum(t.skipped_updates for t in trials),
            },
        }


def warm_up(progress: Progress = SILENT) -> None:
    """Compile (or load from cache) the kernels once, before workers start."""
    note_compiling(progress, "double-pole", doublepole.kernels_ready())
    doublepole.rollout_linear(np.zeros((1, doublepole.N_STATE)), 1)
    noise = generator(np.random.SeedSequence(0))
    run_enac_trial(np.zeros(doublepole.N_STATE), 1.0, 0.01, doublepole.N_STATE + 2, 1, noise)


def _task_label(tasks: Sequence[Any]) -> str:
    """The progress label of a sweep with CMA-ES batches: the real batch sizes."""
    sizes = sorted({len(t.trials) for t in tasks if isinstance(t, TrialBatch)})
    each = f"{sizes[0]}" if len(sizes) == 1 else f"{sizes[0]} to {sizes[-1]}"
    return f"tasks (CMA-ES: {each} trials in lockstep per task)"


def run_doublepole(config: DoublePoleConfig, **sweep: Unpack[SweepSettings]) -> DoublePoleResult:
    """Every trial (those finished in the log are reused, not rerun), then Table 1 and Fig. 1."""
    warm_up(sweep.get("progress", SILENT))
    tasks = task_specs(config)
    batched = any(isinstance(t, TrialBatch) for t in tasks)
    done = run_sweep(
        run_task,
        tasks,
        TrialResult | BatchResult,  # from_json tries each
        description=_task_label(tasks) if batched else "trials",
        unit="tasks" if batched else "trials",
        **sweep,
    )
    trials = tuple(t for r in done for t in (r.trials if isinstance(r, BatchResult) else (r,)))
    by_setting: dict[Setting, list[TrialResult]] = {s: [] for s in config.settings}
    for t in trials:
        by_setting[t.setting].append(t)
    rows = []
    curves = []
    for setting in config.settings:
        mine = by_setting[setting]
        rows.append(summarise_setting(setting, mine, config.start_radius))
        curves.append(summarise_curves(setting, mine, config.budget))
    return DoublePoleResult(config, trials, tuple(rows), compare_with_cma(rows), tuple(curves))
