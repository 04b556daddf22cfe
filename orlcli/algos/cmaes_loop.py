"""The ask/tell trial loop of direct policy search, behind two small interfaces.

An ``Optimizer`` proposes a population (``ask``), learns from its fitness and the
evaluator's records (``tell``; a policy-gradient method reads its likelihood
gradients from the records) and may ask to stop (``stop``); ``CMAES`` wraps pycma.
An ``Evaluator`` scores a whole population in one call, however it likes (a
compiled batch kernel, say); the optimizer never sees the environment or the
policy. ``run_search`` joins them and applies the trial protocol:

- the trial stops at the first candidate the evaluator marks ``solved``, in
  candidate order within a generation; the evaluations counted are those up to
  and including it;
- otherwise at ``budget`` evaluations (the last generation is cut to fit the
  budget and is not told to the optimizer), or when the optimizer stops.

Fitness is minimised, pycma's convention; only its ranking matters to CMA-ES.
Other searches (random search, eNAC, other environments) plug in by providing
another ``Optimizer`` or ``Evaluator``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Evaluation:
    """Scores of a population, one entry per candidate in candidate order."""

    fitness: np.ndarray  # (k,) values to minimise
    solved: np.ndarray  # (k,) bool: this candidate solves the task
    records: Sequence[Any]  # (k,) per-candidate details for the caller (opaque to the loop)


class Evaluator(Protocol):
    """Scores ``candidates`` (k, n); ``first_evaluation`` counts the evaluations before them."""

    def evaluate(self, candidates: np.ndarray, first_evaluation: int) -> Evaluation: ...


class Optimizer(Protocol):
    """An ask/tell search distribution."""

    def ask(self) -> np.ndarray: ...

    def tell(
        self, candidates: np.ndarray, fitness: np.ndarray, records: Sequence[Any] = ()
    ) -> None: ...

    def stop(self) -> dict[str, Any]: ...

    @property
    def step_size(self) -> float: ...

    @property
    def name(self) -> str: ...


def default_popsize(n: int) -> int:
    """pycma's default population size, 4 + floor(3 ln n)."""
    return 4 + int(math.floor(3 * math.log(n)))


class CMAES:
    """pycma's ``CMAEvolutionStrategy`` on its own generator, with every output file switched off.

    pycma samples with its ``randn`` option, numpy's global ``np.random.randn`` by
    default, and its ``seed`` option then reseeds numpy's global generator. Here
    ``randn`` draws from a private ``Generator`` built from ``seed`` (an int or a
    ``SeedSequence``) and ``seed`` is NaN, which pycma reads as "do not seed": the
    global random state is never read or written, and two instances never share
    draws, however their calls interleave.
    """

    name = "pycma"

    def __init__(
        self,
        x0: np.ndarray,
        sigma0: float,
        seed: int | np.random.SeedSequence,
        popsize: int | None = None,
        ftarget: float | None = None,
        options: dict[str, Any] | None = None,
    ) -> None:
        import cma

        seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        rng = np.random.Generator(np.random.PCG64(seq))

        def randn(*shape: int) -> np.ndarray:
            # pycma calls randn(lam, N) for a population and randn(N) for one vector.
            return rng.standard_normal(shape)

        opts: dict[str, Any] = {
            "seed": math.nan,
            "randn": randn,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        if popsize is not None:
            opts["popsize"] = int(popsize)
        if ftarget is not None:
            opts["ftarget"] = float(ftarget)
        opts.update(options or {})
        self.es = cma.CMAEvolutionStrategy(np.asarray(x0, dtype=np.float64), float(sigma0), opts)

    @property
    def popsize(self) -> int:
        return int(self.es.popsize)

    @property
    def step_size(self) -> float:
        return float(self.es.sigma)

    def ask(self) -> np.ndarray:
        return np.asarray(self.es.ask(), dtype=np.float64)

    def tell(
        self, candidates: np.ndarray, fitness: np.ndarray, records: Sequence[Any] = ()
    ) -> None:
        self.es.tell(list(candidates), [float(f) for f in fitness])

    def stop(self) -> dict[str, Any]:
        return dict(self.es.stop())


@dataclass(frozen=True)
class Generation:
    """One generation as the loop saw it."""

    index: int  # 1-based generation number
    evaluations: int  # cumulative evaluations after this generation
    best_fitness: float  # lowest fitness among the candidates evaluated in it
    best_so_far: float  # lowest fitness so far in the trial
    step_size: float  # the optimizer's sigma when the population was drawn


@dataclass(frozen=True)
class SearchResult:
    """A finished trial: pycma-style named record."""

    solved: bool
    evaluations: int
    generations: int
    stop_reason: str  # "solved", "budget" or "<optimizer name>:<its stop criteria>"
    x_best: np.ndarray  # the solution if solved, else the best candidate seen (first on ties)
    f_best: float
    record_best: Any  # the evaluator's record of x_best's evaluation
    history: tuple[Generation, ...]
    records: tuple[Any, ...]  # every evaluation's record, in evaluation order


def run_search(
    optimizer: Optimizer,
    evaluator: Evaluator,
    budget: int,
    on_generation: Callable[[Generation], None] | None = None,
) -> SearchResult:
    """Ask, evaluate, tell until solved, out of budget, or the optimizer stops."""
    if budget < 1:
        raise ValueError("budget must be at least 1")
    evaluations = 0
    history: list[Generation] = []
    records: list[Any] = []
    x_best: np.ndarray | None = None
    f_best = math.inf
    record_best: Any = None
    stop_reason = ""
    solved = False
    while True:
        sigma = optimizer.step_size
        population = optimizer.ask()
        remaining = budget - evaluations
        full = len(population) <= remaining
        batch = population if full else population[:remaining]
        result = evaluator.evaluate(batch, evaluations)
        fitness = np.asarray(result.fitness, dtype=np.float64)
        hits = np.flatnonzero(np.asarray(result.solved, dtype=bool))
        used = int(hits[0]) + 1 if hits.size else len(batch)
        for i in range(used):
            if fitness[i] < f_best:  # strict: the first of equal candidates is kept
                f_best, x_best, record_best = float(fitness[i]), batch[i].copy(), result.records[i]
        records.extend(result.records[:used])
        evaluations += used
        generation = Generation(
            index=len(history) + 1,
            evaluations=evaluations,
            best_fitness=float(fitness[:used].min()),
            best_so_far=f_best,
            step_size=sigma,
        )
        history.append(generation)
        if on_generation is not None:
            on_generation(generation)
        if hits.size:
            solved = True
            i = int(hits[0])
            x_best, f_best, record_best = batch[i].copy(), float(fitness[i]), result.records[i]
            stop_reason = "solved"
            break
        if not full or evaluations >= budget:
            stop_reason = "budget"
            break
        optimizer.tell(population, fitness, result.records)
        stop = optimizer.stop()
        if stop:
            stop_reason = f"{optimizer.name}:" + ",".join(sorted(str(k) for k in stop))
            break
    assert x_best is not None
    return SearchResult(
        solved=solved,
        evaluations=evaluations,
        generations=len(history),
        stop_reason=stop_reason,
        x_best=x_best,
        f_best=f_best,
        record_best=record_best,
        history=tuple(history),
        records=tuple(records),
    )


class BoxedCMAES(CMAES):
    """CMA-ES whose candidates all lie in the box [-bound, bound]^n.

    A candidate outside the box is discarded and redrawn (pycma's documented
    resampling: ``ask(1)``), so it is never evaluated and costs no episode. The
    search distribution can drift out of the box, so redrawing is bounded: after
    ``max_redraws`` redraws of one candidate that all land outside, the last is clipped into
    the box instead (a *fallback*, counted). ``honour_stop=False`` ignores pycma's
    termination criteria, so a trial runs until solved or out of budget.
    ``flat_sigma_increase`` multiplies sigma by exp(0.2 + c_sigma/d_sigma) after a
    *flat* generation, one whose best fitness equals its ceil(0.7 lambda)-th best (the
    rule of Hansen's reference implementation ``purecmaes.m``; pycma 4 has none). Flat
    generations are counted in ``flat_generations`` either way.
    """

    def __init__(
        self,
        x0: np.ndarray,
        sigma0: float,
        seed: int | np.random.SeedSequence,
        bound: float,
        max_redraws: int,
        popsize: int | None = None,
        honour_stop: bool = True,
        flat_sigma_increase: bool = False,
        options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(x0, sigma0, seed, popsize=popsize, options=options)
        self.flat_sigma_increase = flat_sigma_increase
        self.flat_generations = 0  # generations whose best equals their ceil(0.7 lambda)-th best
        self.bound = float(bound)
        self.max_redraws = int(max_redraws)
        self.honour_stop = honour_stop
        self.redraws = 0  # candidates discarded for lying outside the box
        self.fallbacks = 0  # candidates clipped after max_redraws redraws all outside

    def _inside(self, x: np.ndarray) -> bool:
        return bool(np.all(np.abs(x) <= self.bound))

    def ask(self) -> np.ndarray:
        population = np.asarray(self.es.ask(), dtype=np.float64)
        for i in range(len(population)):
            x = population[i]
            draws = 0
            while not self._inside(x):
                if draws == self.max_redraws:
                    x = np.clip(x, -self.bound, self.bound)
                    self.fallbacks += 1
                    break
                x = np.asarray(self.es.ask(1)[0], dtype=np.float64)
                draws += 1
            self.redraws += draws
            population[i] = x
        return population

    def tell(
        self, candidates: np.ndarray, fitness: np.ndarray, records: Sequence[Any] = ()
    ) -> None:
        super().tell(candidates, fitness, records)
        ranked = np.sort(np.asarray(fitness, dtype=np.float64))
        if ranked[0] == ranked[math.ceil(0.7 * len(ranked)) - 1]:
            self.flat_generations += 1
            if self.flat_sigma_increase:
                # Hansen's reference code (purecmaes.m, "escape flat fitness"): when the best
                # and the 70th-percentile candidates tie, selection is random and cumulative
                # step-size adaptation cannot grow sigma, so it is enlarged by hand.
                adapt = self.es.adapt_sigma
                self.es.sigma *= math.exp(0.2 + adapt.cs / adapt.damps)

    def stop(self) -> dict[str, Any]:
        return super().stop() if self.honour_stop else {}
