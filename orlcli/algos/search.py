"""The ask/tell trial loop of direct policy search, behind two small interfaces.

An ``Optimizer`` proposes a population (``ask``), learns from its fitness and the
evaluator's records (``tell``; a policy-gradient method reads its likelihood
gradients from the records) and may ask to stop (``stop``). An ``Evaluator``
scores a whole population in one call, however it likes (a compiled batch
kernel, say); the optimizer never sees the environment or the policy.
``run_search`` joins them and applies the trial protocol:

- the trial stops at the first candidate the evaluator marks ``solved``, in
  candidate order within a generation; the evaluations counted are those up to
  and including it;
- otherwise at ``budget`` evaluations (the last generation is cut to fit the
  budget and is not told to the optimizer), or when the optimizer stops.

Fitness is minimised, pycma's convention; only its ranking matters to CMA-ES.
The optimizers are ``orlcli.algos.cmaes`` (pycma), ``random_search`` and ``enac``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
    """Scores ``candidates`` (k, n), one episode (or evaluation) each."""

    def evaluate(self, candidates: np.ndarray) -> Evaluation: ...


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
        result = evaluator.evaluate(batch)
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
