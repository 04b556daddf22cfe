"""The shared exact solvers: value-iteration bound, exact policy evaluation, Q* against an LP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from orlcli.envs.riverswim import riverswim_model
from orlcli.errors import RunError
from orlcli.mdp.finite import (
    FiniteMDP,
    greedy,
    optimal_action_sets,
    policy_evaluation,
    policy_iteration,
    value_iteration,
)


def random_mdp(seed: int, S: int, A: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = rng.random((S, A, S)) ** 3  # skewed rows, some nearly zero entries
    P /= P.sum(axis=2, keepdims=True)
    R = rng.normal(size=(S, A))
    return P, R


def lp_q_star(P: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    """Q* by the primal LP: minimise sum_s V(s) s.t. V(s) >= R(s,a) + gamma P(.|s,a) V."""
    S, A, _ = P.shape
    rows = []
    rhs = []
    for s in range(S):
        for a in range(A):
            row = gamma * P[s, a].copy()
            row[s] -= 1.0
            rows.append(row)  # (gamma P - e_s) V <= -R
            rhs.append(-R[s, a])
    res = linprog(
        np.ones(S),
        A_ub=np.array(rows),
        b_ub=np.array(rhs),
        bounds=[(None, None)] * S,
        method="highs",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    assert res.status == 0, res.message
    return R + gamma * (P @ res.x)


CASES = [("riverswim", S, g) for S in (2, 4, 6, 10) for g in (0.5, 0.9, 0.98)] + [
    ("random", seed, g) for seed in range(6) for g in (0.3, 0.9, 0.99)
]


def model_of(kind: str, param: int) -> tuple[np.ndarray, np.ndarray]:
    if kind == "riverswim":
        return riverswim_model(param)
    return random_mdp(param, 3 + param, 2 + param % 3)


@pytest.mark.parametrize(("kind", "param", "gamma"), CASES)
def test_q_star_matches_linear_program(kind: str, param: int, gamma: float) -> None:
    P, R = model_of(kind, param)
    q_lp = lp_q_star(P, R, gamma)
    q_pi, pi, _ = policy_iteration(P, R, gamma)
    q_vi, _ = value_iteration(P, R, gamma, tol=1e-10)
    scale = 1.0 + np.abs(q_lp).max()
    assert np.max(np.abs(q_pi - q_lp)) <= 1e-7 * scale
    assert np.max(np.abs(q_vi - q_lp)) <= 1e-7 * scale
    assert np.max(np.abs(q_vi - q_pi)) <= 1e-10 + 1e-12 * scale
    # pi* is greedy for Q*, and the Bellman optimality equation holds
    assert np.all(q_pi[np.arange(len(pi)), pi] >= q_pi.max(axis=1) - 1e-9 * scale)
    np.testing.assert_allclose(q_pi, R + gamma * P @ q_pi.max(axis=1), atol=1e-10 * scale)


@pytest.mark.parametrize(("kind", "param", "gamma"), CASES[::3])
@pytest.mark.parametrize("tol", [1e-1, 1e-4, 1e-8])
def test_value_iteration_stops_within_its_stated_bound(
    kind: str, param: int, gamma: float, tol: float
) -> None:
    """The docstring's bound: the returned Q is within tol of Q* in every entry."""
    P, R = model_of(kind, param)
    q_star, _, _ = policy_iteration(P, R, gamma)
    q, sweeps = value_iteration(P, R, gamma, tol=tol)
    assert np.max(np.abs(q - q_star)) <= tol + 1e-11 * (1.0 + np.abs(q_star).max())
    # ... and the stopping rule is the gamma/(1-gamma) bound, not something looser: the sweep
    # count is at most what the contraction guarantees from Q_0 = 0.
    first_change = np.max(np.abs(R))  # ||T(0) - 0||
    if first_change > 0:
        needed = math.log(tol * (1 - gamma) / (gamma * first_change)) / math.log(gamma)
        assert sweeps <= max(1, math.ceil(needed)) + 1


def test_value_iteration_bound_holds_at_every_sweep() -> None:
    """By hand: gamma/(1-gamma) * ||Q_k - Q_{k-1}|| bounds ||Q_k - Q*|| after every sweep."""
    P, R = riverswim_model(5)
    gamma = 0.95
    q_star, _, _ = policy_iteration(P, R, gamma)
    q = np.zeros_like(R)
    for _ in range(400):
        q_next = R + gamma * P @ q.max(axis=1)
        bound = gamma / (1 - gamma) * np.max(np.abs(q_next - q))
        q = q_next
        assert np.max(np.abs(q - q_star)) <= bound + 1e-12


def test_value_iteration_warm_start_and_failure() -> None:
    P, R = riverswim_model(4)
    q_star, _, _ = policy_iteration(P, R, 0.98)
    q, sweeps = value_iteration(P, R, 0.98, tol=1e-9, q0=q_star)
    assert sweeps == 1
    assert np.max(np.abs(q - q_star)) <= 1e-9
    with pytest.raises(RunError, match="did not reach"):
        value_iteration(P, R, 0.98, tol=1e-12, max_sweeps=3)


def test_policy_iteration_failure_is_a_run_error() -> None:
    P, R = riverswim_model(6)
    with pytest.raises(RunError, match="did not converge in 1 iterations"):
        policy_iteration(P, R, 0.98, max_iterations=1)


@pytest.mark.parametrize(("kind", "param", "gamma"), CASES)
def test_policy_evaluation_matches_the_neumann_series(kind: str, param: int, gamma: float) -> None:
    """V^pi = sum_k gamma^k P_pi^k R_pi, summed directly until the terms are negligible."""
    P, R = model_of(kind, param)
    S, A, _ = P.shape
    rng = np.random.default_rng(param)
    for _ in range(3):
        pi = rng.integers(0, A, size=S)
        V, Q = policy_evaluation(P, R, gamma, pi)
        P_pi, R_pi = P[np.arange(S), pi], R[np.arange(S), pi]
        term, series = R_pi.copy(), np.zeros(S)
        k = 0
        while np.max(np.abs(term)) > 1e-15 * (1 + np.max(np.abs(series))):
            series += term
            term = gamma * (P_pi @ term)
            k += 1
            assert k < 100_000
        scale = 1.0 + np.abs(series).max()
        np.testing.assert_allclose(V, series, atol=1e-11 * scale)
        np.testing.assert_allclose(Q, R + gamma * P @ series, atol=1e-11 * scale)
        np.testing.assert_allclose(Q[np.arange(S), pi], V, atol=1e-11 * scale)


def test_riverswim_reference_solution() -> None:
    """The assignment: with S = 4 and gamma = 0.98, pi* is 'always right'."""
    P, R = riverswim_model(4)
    q_star, pi, _ = policy_iteration(P, R, 0.98)
    assert pi.tolist() == [1, 1, 1, 1]
    assert greedy(q_star).tolist() == [1, 1, 1, 1]
    assert all(actions == frozenset({1}) for actions in optimal_action_sets(q_star, 1e-9))


def test_greedy_ties_and_optimal_sets() -> None:
    Q = np.array([[1.0, 1.0], [0.0, 2.0], [3.0, 3.0 - 1e-12]])
    assert greedy(Q).tolist() == [0, 1, 0]
    sets = optimal_action_sets(Q, 1e-9)
    assert sets == [frozenset({0, 1}), frozenset({1}), frozenset({0, 1})]


def test_finite_mdp_validates() -> None:
    P, R = riverswim_model(3)
    mdp = FiniteMDP(P, R, 0.9)
    assert (mdp.n_states, mdp.n_actions) == (3, 2)
    with pytest.raises(ValueError, match="gamma"):
        FiniteMDP(P, R, 1.0)
    bad = P.copy()
    bad[1, 0, 0] += 0.1
    with pytest.raises(ValueError, match="state 1, action 0"):
        FiniteMDP(bad, R, 0.9)
