"""Potential-based reward shaping on plain arrays, and the numerical check of its two claims.

For a finite MDP M = (P, R, gamma) and a potential Phi (one value per state), the
shaped MDP M' = (P, R', gamma) has

    R'(s, a) = R(s, a) + sum_{s'} P(s'|s, a) (gamma * Phi(s') - Phi(s))
             = R(s, a) + gamma * (P Phi)(s, a) - Phi(s)            (Ng, Harada & Russell 1999).

Claims checked by ``verify_shaping`` (both follow from Q*_{M'}(s, a) = Q*_M(s, a) - Phi(s),
which satisfies M''s Bellman optimality equation when Q*_M satisfies M's):

- the sets of optimal policies of M and M' coincide. Compared through the action
  gaps max_b Q(s, b) - Q(s, a): an action is optimal exactly when its gap is 0, and
  the gaps of M and M' are equal, so the verdict is "the gaps agree within the
  tolerance". A near-tie (a gap of 1e-13 in one MDP and 0 in the other) therefore
  cannot flip it, as comparing two argmax policies could;
- V*_{M'}(s) = V*_M(s) - Phi(s) for every s, so with Phi = V*_M, V*_{M'} = 0.

Q* of both MDPs comes from policy iteration (exact linear solves), so the errors
measured are rounding, not solver tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orlcli.mdp.finite import greedy, optimal_action_sets, policy_iteration

#: Default relative tolerance of the checks (times max(1, ||V*_M||, ||Phi||)).
DEFAULT_TOLERANCE = 1e-8


def shaping_term(P: np.ndarray, gamma: float, phi: np.ndarray) -> np.ndarray:
    """F(s, a) = sum_{s'} P(s'|s, a) (gamma * Phi(s') - Phi(s)), an S x A array."""
    phi = np.asarray(phi, dtype=float)
    return gamma * (P @ phi) - phi[:, None]


def shaped_reward(P: np.ndarray, R: np.ndarray, gamma: float, phi: np.ndarray) -> np.ndarray:
    """R'(s, a) = R(s, a) + F(s, a): the reward of the potential-shaped MDP."""
    return R + shaping_term(P, gamma, phi)


@dataclass(frozen=True)
class ShapingCheck:
    """Q*, V* and optimal policies of M and M', and how well the identities hold."""

    q: np.ndarray  # Q*_M (S x A)
    q_shaped: np.ndarray  # Q*_{M'} (S x A)
    v: np.ndarray  # V*_M
    v_shaped: np.ndarray  # V*_{M'}
    optimal_policy: np.ndarray  # greedy w.r.t. Q*_M (ties to the lowest action)
    shaped_optimal_policy: np.ndarray  # the same for M'
    optimal_actions: list[frozenset[int]]  # per state, M's actions with gap <= tolerance
    shaped_optimal_actions: list[frozenset[int]]  # the same for M'
    action_gap_max_difference: float  # max_{s,a} |gap_M(s,a) - gap_{M'}(s,a)|
    value_identity_max_error: float  # max_s |V*_{M'}(s) - (V*_M(s) - Phi(s))|
    shaped_value_max_abs: float  # max_s |V*_{M'}(s)| (0 when Phi = V*_M)
    tolerance: float  # the absolute tolerance every check used

    @property
    def policy_invariant(self) -> bool:
        """The sets of optimal policies coincide: the action gaps agree within tolerance."""
        return self.action_gap_max_difference <= self.tolerance

    @property
    def value_identity_holds(self) -> bool:
        return self.value_identity_max_error <= self.tolerance


def action_gaps(Q: np.ndarray) -> np.ndarray:
    """max_b Q(s, b) - Q(s, a) >= 0; zero exactly at the optimal actions."""
    return Q.max(axis=1, keepdims=True) - Q


def verify_shaping(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    phi: np.ndarray,
    tolerance: float = DEFAULT_TOLERANCE,
) -> ShapingCheck:
    """Solve M and M' exactly and measure both identities.

    The absolute tolerance is ``tolerance * max(1, ||V*_M||_inf, ||Phi||_inf)``, so it
    follows the size of the numbers compared (rounding is relative).
    """
    phi = np.asarray(phi, dtype=float)
    R_shaped = shaped_reward(P, R, gamma, phi)
    q, _, _ = policy_iteration(P, R, gamma)
    q_shaped, _, _ = policy_iteration(P, R_shaped, gamma)
    v = q.max(axis=1)
    v_shaped = q_shaped.max(axis=1)
    scale = max(1.0, float(np.max(np.abs(v))), float(np.max(np.abs(phi))))
    tol = tolerance * scale
    return ShapingCheck(
        q=q,
        q_shaped=q_shaped,
        v=v,
        v_shaped=v_shaped,
        optimal_policy=greedy(q),
        shaped_optimal_policy=greedy(q_shaped),
        optimal_actions=optimal_action_sets(q, tol),
        shaped_optimal_actions=optimal_action_sets(q_shaped, tol),
        action_gap_max_difference=float(np.max(np.abs(action_gaps(q) - action_gaps(q_shaped)))),
        value_identity_max_error=float(np.max(np.abs(v_shaped - (v - phi)))),
        shaped_value_max_abs=float(np.max(np.abs(v_shaped))),
        tolerance=tol,
    )


def optimal_value(P: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    """V*_M by policy iteration (the hindsight potential Phi = V*_M)."""
    q, _, _ = policy_iteration(P, R, gamma)
    return q.max(axis=1)
