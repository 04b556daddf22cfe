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
  tolerance, and so do the optimal action sets computed from them". A near-tie (a gap
  of 1e-13 in one MDP and 0 in the other) therefore cannot flip it, as comparing two
  argmax policies could; and the verdict never holds while the sets it reports differ;
- V*_{M'}(s) = V*_M(s) - Phi(s) for every s, so with Phi = V*_M, V*_{M'} = 0.

Q* of both MDPs comes from policy iteration (exact linear solves) followed by a few
threshold-free improvement steps, so the errors measured are rounding, not solver
tolerance.

Tolerances (``tolerance`` is the relative tolerance, 1e-8 by default; eps is the float64
machine epsilon):

- M's optimal-action sets use ``tolerance * max(1, max|Q*_M|)``: they depend on M only,
  so however large Phi is, an action that is worse in M by more than that is not optimal
  (these sets are also the "optimal" mask of the learning comparison);
- the comparison of M and M' (action gaps, the value identity, V*_{M'} = 0 for
  Phi = V*_M) and M''s optimal-action sets add the rounding that a potential of size
  max|Phi| brings into M''s numbers: ``ROUNDING_FACTOR * eps * max|Phi| / (1 - gamma)``.
  Rounding is relative to the numbers, so this grows with Phi by machine precision, not
  by ``tolerance``. A potential whose allowance exceeds M's tolerance cannot be verified
  at the tolerance asked for (``verifiable_potential`` says so; ``orl shape`` refuses it):
  at Phi = 1e307 s the allowance was 4e295 and "holds" meant nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orlcli.mdp.finite import greedy, optimal_action_sets, policy_evaluation, policy_iteration

#: Default relative tolerance of the checks (times max(1, max|Q*_M|)).
DEFAULT_TOLERANCE = 1e-8
#: c in the rounding allowance c * eps * max|Phi| / (1 - gamma). Measured errors on random
#: MDPs (S up to 200, gamma up to 0.999, |Phi| up to 1e13) stayed below 1.3 * eps * max|Phi|
#: / (1 - gamma); 64 leaves a wide margin and is still far below any real gap.
ROUNDING_FACTOR = 64.0
#: Threshold-free improvement steps after policy iteration (it stops on a 1e-12 relative
#: threshold, which for a huge Phi is far larger than the rounding of the linear solves).
POLISH_STEPS = 20


def shaping_term(P: np.ndarray, gamma: float, phi: np.ndarray) -> np.ndarray:
    """F(s, a) = sum_{s'} P(s'|s, a) (gamma * Phi(s') - Phi(s)), an S x A array."""
    phi = np.asarray(phi, dtype=float)
    return gamma * (P @ phi) - phi[:, None]


def shaped_reward(P: np.ndarray, R: np.ndarray, gamma: float, phi: np.ndarray) -> np.ndarray:
    """R'(s, a) = R(s, a) + F(s, a): the reward of the potential-shaped MDP."""
    return R + shaping_term(P, gamma, phi)


def optimal_tolerance(q: np.ndarray, tolerance: float) -> float:
    """``tolerance * max(1, max|Q*_M|)``: the gap below which an action of M is optimal."""
    return tolerance * max(1.0, float(np.max(np.abs(q))))


@dataclass(frozen=True)
class ShapingCheck:
    """Q*, V* and optimal policies of M and M', and how well the identities hold."""

    q: np.ndarray  # Q*_M (S x A)
    q_shaped: np.ndarray  # Q*_{M'} (S x A)
    v: np.ndarray  # V*_M
    v_shaped: np.ndarray  # V*_{M'}
    optimal_policy: np.ndarray  # greedy w.r.t. Q*_M (ties to the lowest action)
    shaped_optimal_policy: np.ndarray  # the same for M'
    optimal_actions: list[frozenset[int]]  # per state, M's actions with gap <= optimal_tolerance
    shaped_optimal_actions: list[frozenset[int]]  # the actions of M' with gap <= tolerance
    action_gap_max_difference: float  # max_{s,a} |gap_M(s,a) - gap_{M'}(s,a)|
    value_identity_max_error: float  # max_s |V*_{M'}(s) - (V*_M(s) - Phi(s))|
    shaped_value_max_abs: float  # max_s |V*_{M'}(s)| (0 when Phi = V*_M)
    tolerance: float  # absolute tolerance of the M-vs-M' checks: optimal_tolerance + rounding
    optimal_tolerance: float  # absolute tolerance of M's optimal-action sets (Q*_M's scale only)
    rounding_allowance: float  # ROUNDING_FACTOR * eps * max|Phi| / (1 - gamma)

    @property
    def policy_invariant(self) -> bool:
        """The sets of optimal policies coincide: the action gaps agree within tolerance and
        M and M' have the same optimal actions in every state (never "holds" while the two
        sets shown differ)."""
        return (
            self.action_gap_max_difference <= self.tolerance
            and self.optimal_actions == self.shaped_optimal_actions
        )

    @property
    def value_identity_holds(self) -> bool:
        return self.value_identity_max_error <= self.tolerance


def action_gaps(Q: np.ndarray) -> np.ndarray:
    """max_b Q(s, b) - Q(s, a) >= 0; zero exactly at the optimal actions."""
    return Q.max(axis=1, keepdims=True) - Q


def solve_q(P: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    """Q* by policy iteration, then up to ``POLISH_STEPS`` improvements without a threshold.

    Policy iteration ignores improvements below ``1e-12 * (1 + max|Q|)``; with a large
    potential that is far above the rounding of the solves, so the polish makes the
    result exact up to rounding at any scale. A rounding-level tie may make the polish
    alternate between equally good policies; it stops after ``POLISH_STEPS``.
    """
    q, policy, _ = policy_iteration(P, R, gamma)
    states = np.arange(P.shape[0])
    for _ in range(POLISH_STEPS):
        best = greedy(q)
        improves = q[states, best] > q[states, policy]
        if not improves.any():
            break
        policy = np.where(improves, best, policy)
        _, q = policy_evaluation(P, R, gamma, policy)
    return q


def rounding_allowance(gamma: float, phi: np.ndarray) -> float:
    """ROUNDING_FACTOR * eps * max|Phi| / (1 - gamma): rounding that Phi brings into M'."""
    size = float(np.max(np.abs(phi))) if np.size(phi) else 0.0
    return ROUNDING_FACTOR * float(np.finfo(float).eps) * size / (1.0 - gamma)


def verifiable_potential(q: np.ndarray, gamma: float, phi: np.ndarray, tolerance: float) -> bool:
    """Can float64 verify the identities for ``phi`` at ``tolerance``? Only while the rounding
    Phi brings into M' stays within M's own tolerance (``q`` is Q*_M)."""
    return rounding_allowance(gamma, phi) <= optimal_tolerance(q, tolerance)


def largest_verifiable_potential(q: np.ndarray, gamma: float, tolerance: float) -> float:
    """The max|Phi| at which ``verifiable_potential`` stops holding."""
    eps = float(np.finfo(float).eps)
    return optimal_tolerance(q, tolerance) * (1.0 - gamma) / (ROUNDING_FACTOR * eps)


def tolerance_rule(tolerance: float) -> str:
    """The tolerance rule in words (summary.json, docs)."""
    return (
        f"optimal actions of M: gap <= {tolerance:g} * max(1, max|Q*_M|); checks of M "
        f"against M' and optimal actions of M': that + {ROUNDING_FACTOR:g} * eps * max|Phi| "
        "/ (1 - gamma), eps = 2.2e-16"
    )


def verify_shaping(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    phi: np.ndarray,
    tolerance: float = DEFAULT_TOLERANCE,
    q: np.ndarray | None = None,
) -> ShapingCheck:
    """Solve M and M' exactly and measure both identities.

    M's optimal sets use ``tolerance * max(1, max|Q*_M|)`` (M's own scale, never Phi's);
    the comparisons with M' add ``rounding_allowance(gamma, phi)`` (see the module
    docstring), so a large Phi cannot make a worse action "optimal" in M. ``q`` is Q*_M
    when the caller has solved M already (``solve_q``), so it is not solved twice.
    """
    phi = np.asarray(phi, dtype=float)
    R_shaped = shaped_reward(P, R, gamma, phi)
    if q is None:
        q = solve_q(P, R, gamma)
    q_shaped = solve_q(P, R_shaped, gamma)
    v = q.max(axis=1)
    v_shaped = q_shaped.max(axis=1)
    tol_m = optimal_tolerance(q, tolerance)
    allowance = rounding_allowance(gamma, phi)
    tol = tol_m + allowance
    return ShapingCheck(
        q=q,
        q_shaped=q_shaped,
        v=v,
        v_shaped=v_shaped,
        optimal_policy=greedy(q),
        shaped_optimal_policy=greedy(q_shaped),
        optimal_actions=optimal_action_sets(q, tol_m),
        shaped_optimal_actions=optimal_action_sets(q_shaped, tol),
        action_gap_max_difference=float(np.max(np.abs(action_gaps(q) - action_gaps(q_shaped)))),
        value_identity_max_error=float(np.max(np.abs(v_shaped - (v - phi)))),
        shaped_value_max_abs=float(np.max(np.abs(v_shaped))),
        tolerance=tol,
        optimal_tolerance=tol_m,
        rounding_allowance=allowance,
    )
