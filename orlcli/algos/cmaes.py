"""pycma behind the ask/tell ``Optimizer`` interface of ``orlcli.algos.search``.

``CMAES`` runs pycma on a private generator with its files switched off;
``BoxedCMAES`` keeps candidates inside a box by redrawing (the double-pole protocol).
``orlcli.algos.batch_cmaes`` is the same algorithm without the active update, for many
trials at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def default_popsize(n: int) -> int:
    """pycma's default population size, 4 + floor(3 ln n)."""
    return 4 + math.floor(3 * math.log(n))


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
        active: bool = True,
        options: dict[str, Any] | None = None,
    ) -> None:
        options = {**(options or {}), "CMA_active": bool(active)}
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
