"""Random weight guessing: candidates drawn uniformly from [-theta_max, theta_max]^n.

The baseline of Heidrich-Meisner & Igel (2008), section 2.2: every candidate is
new, and the best one so far is kept (``run_search`` keeps it). It does not
adapt, so drawing ``batch`` candidates per ``ask`` is the same search as drawing
them one at a time; batching only lets the evaluator score many in one call.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


class RandomSearch:
    """The ask/tell ``Optimizer`` of random weight guessing on its own generator."""

    name = "random"

    def __init__(self, n: int, theta_max: float, rng: np.random.Generator, batch: int = 100):
        if not theta_max > 0:
            raise ValueError("theta_max must be > 0")
        self.n = int(n)
        self.theta_max = float(theta_max)
        self.rng = rng
        self.batch = int(batch)

    @property
    def step_size(self) -> float:
        return self.theta_max

    def ask(self) -> np.ndarray:
        return self.rng.uniform(-self.theta_max, self.theta_max, size=(self.batch, self.n))

    def tell(
        self, candidates: np.ndarray, fitness: np.ndarray, records: Sequence[Any] = ()
    ) -> None:
        """Nothing to learn: the best candidate is kept by the trial loop."""

    def stop(self) -> dict[str, Any]:
        return {}
