"""The finite-MDP record and the exact solvers shared by every tabular command.

A finite MDP is data: ``P[s, a, s']`` (S x A x S) and ``R[s, a]`` (S x A) with a
discount ``gamma`` in (0, 1). The true model and any estimated model go through
the same functions, so a learner's model is solved exactly as the truth is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orlcli.errors import ConfigError, RunError

#: Rows of P must sum to one within this (the `--mdp` file contract).
ROW_SUM_TOLERANCE = 1e-9


@dataclass(frozen=True)
class FiniteMDP:
    """Transition tensor ``P`` (S x A x S), mean rewards ``R`` (S x A), discount ``gamma``."""

    P: np.ndarray
    R: np.ndarray
    gamma: float

    def __post_init__(self) -> None:
        validate_model(self.P, self.R)
        if not 0.0 < self.gamma < 1.0:
            raise ConfigError("gamma", "a discount strictly between 0 and 1", self.gamma)

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]


def validate_model(P: np.ndarray, R: np.ndarray, field: str = "mdp") -> None:
    """Raise ``ConfigError`` naming the first state and action whose row is not a distribution."""
    if P.ndim != 3 or P.shape[0] != P.shape[2]:
        raise ConfigError(field, "P with shape S x A x S", f"shape {P.shape}")
    if R.shape != P.shape[:2]:
        raise ConfigError(field, f"R with shape {P.shape[:2]} to match P", f"shape {R.shape}")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(R))):
        raise ConfigError(field, "finite numbers in P and R", "a non-finite entry")
    for s in range(P.shape[0]):
        for a in range(P.shape[1]):
            row = P[s, a]
            if np.any(row < 0.0) or np.any(row > 1.0):
                raise ConfigError(
                    field, f"probabilities in [0, 1] in P[state {s}, action {a}]", row.tolist()
                )
            total = float(row.sum())
            if abs(total - 1.0) > ROW_SUM_TOLERANCE:
                raise ConfigError(
                    field,
                    f"P[state {s}, action {a}] summing to 1 within {ROW_SUM_TOLERANCE:g}",
                    f"sum {total!r}",
                )


def bellman_q(P: np.ndarray, R: np.ndarray, gamma: float, V: np.ndarray) -> np.ndarray:
    """Q(s, a) = R(s, a) + gamma * sum_s' P(s'|s, a) V(s')."""
    return R + gamma * (P @ V)


def value_iteration(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    tol: float = 1e-10,
    q0: np.ndarray | None = None,
    max_sweeps: int = 1_000_000,
) -> tuple[np.ndarray, int]:
    """Optimal Q by value iteration, stopped on a guaranteed sup-norm error bound.

    After sweep k, ``||Q_k - Q*||_inf <= gamma / (1 - gamma) * ||Q_k - Q_{k-1}||_inf``
    (the Bellman optimality operator is a gamma-contraction). Iteration stops as
    soon as that bound is at most ``tol``, so the returned Q is within ``tol`` of
    Q* in every entry. Returns ``(Q, sweeps)``; raises ``RunError`` if ``max_sweeps``
    sweeps do not reach ``tol``.
    """
    Q = np.zeros_like(R, dtype=float) if q0 is None else np.array(q0, dtype=float)
    factor = gamma / (1.0 - gamma)
    for sweep in range(1, max_sweeps + 1):
        Q_next = bellman_q(P, R, gamma, Q.max(axis=1))
        change = float(np.max(np.abs(Q_next - Q)))
        Q = Q_next
        if factor * change <= tol:
            return Q, sweep
    raise RunError(f"value iteration did not reach tolerance {tol} in {max_sweeps} sweeps")


def policy_evaluation(
    P: np.ndarray, R: np.ndarray, gamma: float, policy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact (V^pi, Q^pi) of a deterministic policy by one S x S linear solve."""
    states = np.arange(P.shape[0])
    # I - gamma * P_pi built in place in the gathered copy: the same roundings (and signs of
    # zero) as np.eye(S) - gamma * P_pi, without two more S x S temporaries (at S = 5000
    # they took 1.4 s next to a 2 s solve)
    system = P[states, policy]
    system *= gamma
    diagonal = 1.0 - system.diagonal()
    np.subtract(0.0, system, out=system)
    system[states, states] = diagonal
    V = np.linalg.solve(system, R[states, policy])
    return V, bellman_q(P, R, gamma, V)


def greedy(Q: np.ndarray) -> np.ndarray:
    """Greedy deterministic policy; ties go to the lowest action index."""
    return np.argmax(Q, axis=1)


def policy_iteration(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    policy0: np.ndarray | None = None,
    max_iterations: int = 10_000,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Optimal (Q*, pi*) by Howard's policy iteration, exact up to rounding.

    A policy changes only where another action improves Q by more than a few ulps,
    so ties cannot make it cycle. Returns ``(Q, policy, iterations)``; raises ``RunError``
    if it has not converged after ``max_iterations``.
    """
    policy = np.zeros(P.shape[0], dtype=np.int64) if policy0 is None else np.array(policy0)
    states = np.arange(P.shape[0])
    for iteration in range(1, max_iterations + 1):
        _, Q = policy_evaluation(P, R, gamma, policy)
        best = greedy(Q)
        improves = Q[states, best] > Q[states, policy] + 1e-12 * (1.0 + np.abs(Q).max())
        if not improves.any():
            return Q, policy, iteration
        policy = np.where(improves, best, policy)
    raise RunError(f"policy iteration did not converge in {max_iterations} iterations")


def optimal_action_sets(Q: np.ndarray, tol: float) -> list[frozenset[int]]:
    """Per state, the actions within ``tol`` of the best: the set of optimal actions."""
    best = Q.max(axis=1, keepdims=True)
    return [
        frozenset(np.flatnonzero(row >= b - tol).tolist()) for row, b in zip(Q, best, strict=True)
    ]
