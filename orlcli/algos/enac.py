"""The episodic natural actor-critic (Peters & Schaal 2008) as an ask/tell optimizer.

Heidrich-Meisner & Igel (2008), Algorithm 1. The policy is Gaussian,
a ~ N(s_n . theta, sigma), with sigma adapted as one more parameter, so the
parameters are w = (theta, sigma). For a fixed start state and gamma = 1, the
return of an episode is linear in its summed log-likelihood gradient,

    R(e) = (sum_t grad_w log pi(a_t | s_t)) . v + V(s_0),

where v is the natural gradient. ``natural_gradient`` solves this regression
over E >= len(w) + 1 episodes (least squares, which is the paper's
(Phi^T Phi)^-1 Phi^T R when Phi has full column rank, and the minimum-norm
solution when it has not); the update is w <- w + alpha * v. The least squares are
``orlcli.algos.linalg.lstsq`` (``np.linalg.lstsq``'s solution, computed the same way
on every CPU), as in the compiled trial of ``orlcli.algos.enac_kernel``.

As an ``Optimizer`` (``orlcli.algos.search``) one ``ask`` is one update's
episodes: row 0 is the current deterministic policy (theta, sigma = 0), which is
how the learned policy's fitness is measured, and rows 1..E are the stochastic
policy (theta, sigma). ``tell`` reads each stochastic episode's length (its
return: reward 1 per step) and gradient sum from the evaluator's records.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from orlcli.algos.linalg import default_rcond, lstsq


def natural_gradient(grad_sums: np.ndarray, returns: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares of ``returns`` (E,) on ``[grad_sums, 1]`` (E, P+1): (v, baseline V(s_0))."""
    g = np.asarray(grad_sums, dtype=np.float64)
    r = np.asarray(returns, dtype=np.float64)
    if g.ndim != 2 or r.shape != (g.shape[0],):
        raise ValueError("grad_sums must be (E, P) and returns (E,)")
    if g.shape[0] < g.shape[1] + 1:
        raise ValueError(f"the regression needs at least {g.shape[1] + 1} episodes")
    design = np.hstack([g, np.ones((g.shape[0], 1))])
    w = lstsq(design, r, default_rcond(*design.shape))
    return w[:-1], float(w[-1])


class EpisodicNAC:
    """eNAC over (theta, sigma): ``ask`` gives 1 + ``episodes`` policies, ``tell`` updates.

    ``sigma`` is kept at or above ``sigma_floor`` (an update can make it negative).
    An update whose regression inputs or result are not finite is skipped and
    counted in ``skipped_updates``; the parameters stay as they were.
    """

    name = "enac"

    def __init__(
        self,
        theta0: np.ndarray,
        sigma0: float,
        alpha: float,
        episodes: int,
        sigma_floor: float = 1e-6,
    ) -> None:
        self.theta = np.array(theta0, dtype=np.float64)
        if not (math.isfinite(sigma0) and sigma0 > 0):
            raise ValueError("sigma0 must be a finite number > 0")
        if episodes < self.theta.size + 2:
            raise ValueError(f"episodes must be at least {self.theta.size + 2} (n + 1 with sigma)")
        self.sigma = float(sigma0)
        self.alpha = float(alpha)
        self.episodes = int(episodes)
        self.sigma_floor = float(sigma_floor)
        self.updates = 0
        self.skipped_updates = 0

    @property
    def step_size(self) -> float:
        return self.sigma

    def ask(self) -> np.ndarray:
        rows = np.empty((1 + self.episodes, self.theta.size + 1))
        rows[:, :-1] = self.theta
        rows[0, -1] = 0.0
        rows[1:, -1] = self.sigma
        return rows

    def tell(
        self, candidates: np.ndarray, fitness: np.ndarray, records: Sequence[Any] = ()
    ) -> None:
        """One natural-gradient step from the stochastic episodes' records (steps, grad_sum)."""
        stochastic = list(records)[1:]
        returns = np.array([float(r[0]) for r in stochastic])
        grads = np.array([r[1] for r in stochastic], dtype=np.float64)
        if not (np.all(np.isfinite(returns)) and np.all(np.isfinite(grads))):
            self.skipped_updates += 1
            return
        v, _ = natural_gradient(grads, returns)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflowing step is skipped below
            theta = self.theta + self.alpha * v[:-1]
            sigma = float(self.sigma + self.alpha * v[-1])
        if not (np.all(np.isfinite(theta)) and math.isfinite(sigma)):
            self.skipped_updates += 1
            return
        self.theta = theta
        self.sigma = max(sigma, self.sigma_floor)
        self.updates += 1

    def stop(self) -> dict[str, Any]:
        return {}
