"""The shaping transform against hand computations, and its invariance claims as properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orlcli.envs.riverswim import riverswim_model
from orlcli.mdp.finite import policy_evaluation
from orlcli.mdp.shaping import (
    action_gaps,
    largest_verifiable_potential,
    shaped_reward,
    shaping_term,
    solve_q,
    verifiable_potential,
    verify_shaping,
)


def optimal_value(P: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    return solve_q(P, R, gamma).max(axis=1)


def test_two_state_table_by_hand() -> None:
    # state 0: action 0 stays (reward 1), action 1 goes to state 1 w.p. 0.5 (reward 0)
    # state 1: both actions go to state 0 (rewards 2 and 3)
    P = np.zeros((2, 2, 2))
    P[0, 0] = [1.0, 0.0]
    P[0, 1] = [0.5, 0.5]
    P[1, 0] = [1.0, 0.0]
    P[1, 1] = [1.0, 0.0]
    R = np.array([[1.0, 0.0], [2.0, 3.0]])
    gamma, phi = 0.5, np.array([2.0, 4.0])
    # R'(s,a) = R(s,a) + gamma * E[Phi(s')] - Phi(s), worked out by hand:
    # (0,0): 1 + 0.5*2 - 2 = 0;      (0,1): 0 + 0.5*(0.5*2 + 0.5*4) - 2 = -0.5
    # (1,0): 2 + 0.5*2 - 4 = -1;     (1,1): 3 + 0.5*2 - 4 = 0
    expected = np.array([[0.0, -0.5], [-1.0, 0.0]])
    np.testing.assert_allclose(shaped_reward(P, R, gamma, phi), expected, atol=1e-15)
    np.testing.assert_allclose(shaping_term(P, gamma, phi), expected - R, atol=1e-15)


def test_riverswim_six_states_phi_half_s_by_hand() -> None:
    P, R = riverswim_model(6)
    gamma = 0.98
    phi = np.arange(1, 7) / 2  # s/2 with s = 1..6
    got = shaped_reward(P, R, gamma, phi)
    # left from s >= 2 goes to s-1: R' = 0.98 (s-1)/2 - s/2 = -(0.02 s + 0.98)/2
    for s in range(2, 7):
        assert got[s - 1, 0] == pytest.approx(-(0.02 * s + 0.98) / 2, abs=1e-12)
    # interior right: E[s'] = s + 0.35, so R' = (0.98 (s + 0.35) - s)/2
    for s in range(2, 6):
        assert got[s - 1, 1] == pytest.approx((0.98 * (s + 0.35) - s) / 2, abs=1e-12)
    assert got[0, 0] == pytest.approx(0.05 + 0.98 * 0.5 - 0.5)  # 0.04
    assert got[0, 1] == pytest.approx(0.98 * (0.6 * 0.5 + 0.4 * 1.0) - 0.5)  # 0.186
    assert got[5, 1] == pytest.approx(1.0 + 0.98 * (0.6 * 3.0 + 0.4 * 2.5) - 3.0)  # 0.744


def test_riverswim_verification_and_vstar() -> None:
    P, R = riverswim_model(6)
    check = verify_shaping(P, R, 0.98, np.arange(1, 7) / 2)
    assert check.policy_invariant
    assert check.value_identity_holds
    assert check.optimal_policy.tolist() == [1] * 6 == check.shaped_optimal_policy.tolist()
    assert check.value_identity_max_error < 1e-12
    vstar = optimal_value(P, R, 0.98)
    # V* of "always right" by an independent linear solve
    v_right, _ = policy_evaluation(P, R, 0.98, np.ones(6, dtype=int))
    np.testing.assert_allclose(vstar, v_right, atol=1e-12)
    hindsight = verify_shaping(P, R, 0.98, vstar)
    assert hindsight.shaped_value_max_abs < 1e-12
    # with Phi = V*, every shaped reward of an optimal action has mean zero future: R' <= 0
    assert np.all(shaped_reward(P, R, 0.98, vstar) <= 1e-12)


@pytest.mark.parametrize("c", [1.0, -3.0, 0.5])
def test_index_base_shift_is_constant(c: float) -> None:
    # numbering 0..S-1 instead of 1..S lowers every s by 1; for Phi = c*s this changes
    # R' by gamma*(-c) - (-c) = (1 - gamma) c, the same in every entry
    P, R = riverswim_model(6)
    gamma = 0.98
    base1 = shaped_reward(P, R, gamma, c * np.arange(1, 7))
    base0 = shaped_reward(P, R, gamma, c * np.arange(0, 6))
    np.testing.assert_allclose(base0 - base1, (1 - gamma) * c, atol=1e-12)


def test_near_tie_does_not_flip_the_verdict() -> None:
    # two identical actions: the optimal set is both; rounding could make argmax differ
    P = np.zeros((2, 2, 2))
    P[:, :, 0] = 0.3
    P[:, :, 1] = 0.7
    R = np.array([[1.0, 1.0], [0.0, 0.0]])
    check = verify_shaping(P, R, 0.9, np.array([0.1, 1e6 / 3]))
    assert check.policy_invariant
    assert check.optimal_actions == check.shaped_optimal_actions == [frozenset({0, 1})] * 2


def test_action_gaps() -> None:
    gaps = action_gaps(np.array([[1.0, 3.0], [2.0, 2.0]]))
    np.testing.assert_array_equal(gaps, [[2.0, 0.0], [0.0, 0.0]])


@st.composite
def mdps(draw):
    S = draw(st.integers(1, 6))
    A = draw(st.integers(1, 4))
    weights = draw(
        st.lists(st.floats(0.0, 1.0) | st.just(0.0), min_size=S * A * S, max_size=S * A * S)
    )
    P = np.array(weights).reshape(S, A, S) + 1e-3 * (np.arange(S) == 0)  # no empty row
    P = P / P.sum(axis=2, keepdims=True)
    R = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=S * A, max_size=S * A)))
    phi = np.array(draw(st.lists(st.floats(-10.0, 10.0), min_size=S, max_size=S)))
    gamma = draw(st.floats(0.05, 0.95))
    return P, R.reshape(S, A), phi, gamma


@settings(max_examples=150, deadline=None)
@given(mdps())
def test_property_policies_coincide_and_value_identity(case) -> None:
    P, R, phi, gamma = case
    check = verify_shaping(P, R, gamma, phi)
    assert check.policy_invariant
    assert check.value_identity_max_error <= 1e-8
    # an optimal policy of M is optimal in M' (its shaped Q attains the max)
    states = np.arange(P.shape[0])
    shaped_best = check.q_shaped.max(axis=1)
    assert np.all(check.q_shaped[states, check.optimal_policy] >= shaped_best - 1e-8)
    # and Q*_M' = Q*_M - Phi entry by entry
    np.testing.assert_allclose(check.q_shaped, check.q - phi[:, None], atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(mdps())
def test_property_hindsight_potential_zeroes_the_value(case) -> None:
    P, R, _, gamma = case
    vstar = optimal_value(P, R, gamma)
    assert verify_shaping(P, R, gamma, vstar).shaped_value_max_abs <= 1e-8


def test_large_potential_does_not_widen_the_optimal_sets_of_m() -> None:
    # Phi = 1e7 s on 6-state RiverSwim: right beats left at state 1 by about 0.36, but the
    # old tolerance 1e-8 * max|Phi| = 0.6 made both actions "optimal" there
    P, R = riverswim_model(6)
    gamma = 0.98
    phi = 1e7 * np.arange(1, 7)
    check = verify_shaping(P, R, gamma, phi)
    gaps = action_gaps(check.q)
    assert 0.3 < gaps[0, 0] < 0.4  # left at state 1 is worse by about 0.36
    assert check.optimal_actions == [frozenset({1})] * 6
    assert check.shaped_optimal_actions == [frozenset({1})] * 6
    assert check.optimal_tolerance == pytest.approx(1e-8 * np.max(np.abs(check.q)))
    eps = np.finfo(float).eps
    assert check.rounding_allowance == pytest.approx(64 * eps * 6e7 / (1 - gamma))
    assert check.tolerance == pytest.approx(check.optimal_tolerance + check.rounding_allowance)
    assert check.tolerance < 1e-4 < gaps[0, 0]
    assert check.policy_invariant
    assert check.value_identity_holds


def test_optimal_sets_of_m_do_not_depend_on_phi() -> None:
    P, R = riverswim_model(6)
    small = verify_shaping(P, R, 0.98, np.zeros(6))
    for scale in (1.0, 1e4, 1e8, 1e11):
        check = verify_shaping(P, R, 0.98, scale * np.arange(1, 7))
        assert check.optimal_actions == small.optimal_actions
        assert check.optimal_tolerance == small.optimal_tolerance
        assert check.value_identity_holds
        # at 1e11 the rounding allowance (0.43) exceeds the gap of left at state 1 (0.36):
        # float64 cannot tell the actions apart in M', and the verdict says so
        assert check.policy_invariant == (scale < 1e11)


def test_tolerance_rule_names_both_parts() -> None:
    from orlcli.mdp.shaping import tolerance_rule

    rule = tolerance_rule(1e-8)
    assert "1e-08 * max(1, max|Q*_M|)" in rule
    assert "64 * eps * max|Phi| / (1 - gamma)" in rule


@st.composite
def mdps_large_phi(draw):
    P, R, phi, gamma = draw(mdps())
    exponent = draw(st.integers(3, 12))
    return P, R, phi * 10.0**exponent, min(gamma, 0.95)


@pytest.mark.slow
@settings(max_examples=80, deadline=None)
@given(mdps_large_phi())
def test_property_large_potentials_verify_with_the_rounding_allowance(case) -> None:
    # rounding grows with |Phi|; the allowance c * eps * max|Phi| / (1 - gamma) must cover
    # it, while M's own optimal sets keep M's tolerance. The relative tolerance 1e-3 lets
    # most of these potentials be verifiable; the others are what orl shape refuses
    P, R, phi, gamma = case
    check = verify_shaping(P, R, gamma, phi, tolerance=1e-3)
    assert check.value_identity_holds
    reference = verify_shaping(P, R, gamma, np.zeros_like(phi), tolerance=1e-3)
    assert check.optimal_actions == reference.optimal_actions
    if verifiable_potential(check.q, gamma, phi, 1e-3):
        assert check.policy_invariant


@st.composite
def mdps_any_phi(draw):
    """Random MDPs with potentials from 1 to 1e300 in size, verifiable or not."""
    P, R, phi, gamma = draw(mdps())
    return P, R, phi * 10.0 ** draw(st.integers(0, 300)), gamma


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(mdps_any_phi())
def test_property_invariance_never_holds_while_the_optimal_sets_differ(case) -> None:
    # Phi = 1e307 s once "verified" invariance with a tolerance of 4e295 while pi*_M' was
    # all left and pi*_M all right: the verdict must never hold while the optimal action
    # sets it reports differ, nor while a greedy policy of one MDP is not optimal in the other
    P, R, phi, gamma = case
    check = verify_shaping(P, R, gamma, phi)
    if check.policy_invariant:
        assert check.optimal_actions == check.shaped_optimal_actions
        pairs = zip(check.optimal_policy, check.shaped_optimal_policy, strict=True)
        for s, (a, b) in enumerate(pairs):
            assert a in check.shaped_optimal_actions[s]
            assert b in check.optimal_actions[s]


def test_phi_1e307_on_riverswim_is_not_verifiable_and_does_not_hold() -> None:
    P, R = riverswim_model(6)
    phi = 1e307 * np.arange(1, 7)
    check = verify_shaping(P, R, 0.98, phi)
    assert check.optimal_policy.tolist() != check.shaped_optimal_policy.tolist()
    assert not check.policy_invariant
    assert not verifiable_potential(check.q, 0.98, phi, 1e-8)


def test_the_verifiable_potentials_end_at_the_stated_size() -> None:
    # allowance 64 eps max|Phi| / (1 - gamma) against M's tolerance 1e-8 max(1, max|Q*_M|)
    P, R = riverswim_model(6)
    q = solve_q(P, R, 0.98)
    limit = largest_verifiable_potential(q, 0.98, 1e-8)
    assert limit == pytest.approx(1e-8 * np.max(np.abs(q)) * 0.02 / (64 * np.finfo(float).eps))
    assert verifiable_potential(q, 0.98, np.array([0.99 * limit]), 1e-8)
    assert not verifiable_potential(q, 0.98, np.array([1.01 * limit]), 1e-8)
    assert verifiable_potential(q, 0.98, np.array([1.01 * limit]), 1e-7)
