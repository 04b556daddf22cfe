"""Tabular Q-learning: determinism, numba == Python, shaping == Q0 = Phi, convergence, counters."""

from __future__ import annotations

import numpy as np
import pytest

from orlcli.algos.qlearning import LearnerSpec, q_learning
from orlcli.envs.riverswim import riverswim_model
from orlcli.mdp.finite import policy_iteration

GAMMA = 0.9


def _setup(S: int = 4):
    P, R = riverswim_model(S)
    qstar, _, _ = policy_iteration(P, R, GAMMA)
    optimal = np.isclose(qstar, qstar.max(axis=1, keepdims=True), atol=1e-10)
    return P, R, qstar, optimal


def _run(learners, steps=5000, seed=3, use_numba=True, epsilon=0.3, **kwargs):
    P, R, qstar, optimal = _setup()
    checkpoints = np.unique(np.minimum([1, 10, 100, 1000, steps], steps))
    rng = np.random.default_rng(seed)
    return q_learning(
        P,
        R,
        GAMMA,
        learners,
        steps,
        checkpoints,
        rng,
        qstar,
        optimal,
        epsilon=epsilon,
        use_numba=use_numba,
        **kwargs,
    )


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.v_error, b.v_error)
    np.testing.assert_array_equal(a.q_error, b.q_error)
    np.testing.assert_array_equal(a.policy_diff, b.policy_diff)
    np.testing.assert_array_equal(a.q_final, b.q_final)
    assert (a.first_optimal_step, a.settled_step) == (b.first_optimal_step, b.settled_step)


def test_deterministic_under_a_seed_and_seed_matters() -> None:
    phi = np.arange(4) / 2
    one = _run([LearnerSpec(np.zeros(4)), LearnerSpec(phi)])
    two = _run([LearnerSpec(np.zeros(4)), LearnerSpec(phi)])
    for a, b in zip(one, two, strict=True):
        _same(a, b)
    other = _run([LearnerSpec(np.zeros(4))], seed=4)
    assert not np.array_equal(other[0].q_final, one[0].q_final)


def test_learners_do_not_interfere() -> None:
    # each learner gets the same stream whether it runs alone or with others
    phi = np.arange(4) / 2
    together = _run([LearnerSpec(np.zeros(4)), LearnerSpec(phi)])
    alone = _run([LearnerSpec(phi)])
    _same(together[1], alone[0])


def test_numba_and_python_loops_agree() -> None:
    pytest.importorskip("numba")
    phi = np.arange(4) / 2
    fast = _run([LearnerSpec(phi)], steps=3000)
    slow = _run([LearnerSpec(phi)], steps=3000, use_numba=False)
    np.testing.assert_allclose(fast[0].q_final, slow[0].q_final, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fast[0].policy_diff, slow[0].policy_diff)


def test_shaped_learner_equals_unshaped_learner_started_at_phi() -> None:
    # Wiewiora (2003): with the same experience, Q-learning on r + gamma Phi(s') - Phi(s)
    # from Q' = 0 is Q-learning on r from Q(s, a) = Phi(s), with Q = Q' + Phi
    phi = np.array([0.3, -1.0, 2.5, 0.7])
    shaped = _run([LearnerSpec(phi)], steps=4000)[0]
    started = _run([LearnerSpec(np.zeros(4), q0=np.repeat(phi[:, None], 2, axis=1))], steps=4000)[0]
    np.testing.assert_allclose(shaped.q_final, started.q_final, atol=1e-9)
    np.testing.assert_array_equal(shaped.policy_diff, started.policy_diff)


@pytest.mark.slow
def test_converges_under_uniform_exploration() -> None:
    P, R, qstar, optimal = _setup()
    steps = 200_000
    out = q_learning(
        P,
        R,
        GAMMA,
        [LearnerSpec(np.zeros(4))],
        steps,
        np.array([steps]),
        np.random.default_rng(0),
        qstar,
        optimal,
        epsilon=1.0,
        omega=0.6,
    )
    assert out[0].q_error[-1] < 0.1
    assert out[0].v_error[-1] <= out[0].q_error[-1]
    assert out[0].policy_diff[-1] == 0
    assert out[0].settled_step is not None
    assert out[0].settled_step <= steps
    np.testing.assert_allclose(out[0].q_final, qstar, atol=0.1)


def test_metrics_are_measured_against_the_truth() -> None:
    # one checkpoint at t = 1: exactly one entry updated, with alpha = 1, from Q = 0
    _P, _R, qstar, optimal = _setup()
    out = _run([LearnerSpec(np.zeros(4))], steps=1)[0]
    q1 = out.q_final
    assert np.count_nonzero(q1) <= 1
    assert out.q_error[-1] == pytest.approx(np.max(np.abs(qstar - q1)))
    assert out.v_error[-1] == pytest.approx(np.max(np.abs(qstar.max(axis=1) - q1.max(axis=1))))
    greedy = np.argmax(q1, axis=1)
    assert out.policy_diff[-1] == int(np.sum(~optimal[np.arange(4), greedy]))


def test_settle_counters_on_a_one_action_mdp() -> None:
    # one action: every policy is optimal from the start
    P = np.ones((3, 1, 3)) / 3
    R = np.array([[1.0], [0.0], [0.5]])
    qstar, _, _ = policy_iteration(P, R, GAMMA)
    out = q_learning(
        P,
        R,
        GAMMA,
        [LearnerSpec(np.zeros(3))],
        100,
        np.array([50, 100]),
        np.random.default_rng(1),
        qstar,
        np.ones((3, 1), bool),
    )
    assert out[0].first_optimal_step == 0
    assert out[0].settled_step == 0
    np.testing.assert_array_equal(out[0].policy_diff, [0, 0])


def test_never_settles_when_wrong_at_the_end() -> None:
    # mark no action optimal anywhere: the greedy policy is always wrong
    P, R, qstar, _ = _setup()
    out = q_learning(
        P,
        R,
        GAMMA,
        [LearnerSpec(np.zeros(4))],
        500,
        np.array([500]),
        np.random.default_rng(1),
        qstar,
        np.zeros((4, 2), bool),
    )
    assert out[0].first_optimal_step is None
    assert out[0].settled_step is None
    assert out[0].policy_diff[-1] == 4


def test_chunking_does_not_change_results(monkeypatch) -> None:
    import orlcli.algos.qlearning as ql

    phi = np.arange(4) / 2
    whole = _run([LearnerSpec(phi)], steps=3000)[0]
    monkeypatch.setattr(ql, "CHUNK_STEPS", 7)  # draws 3 uniforms per step in any chunking
    chunked = _run([LearnerSpec(phi)], steps=3000)[0]
    _same(whole, chunked)


def test_checkpoints_must_increase_within_the_run() -> None:
    P, R, qstar, optimal = _setup()
    for bad in ([1, 10], [3, 3], [0, 2]):
        with pytest.raises(ValueError, match="strictly increasing"):
            q_learning(
                P,
                R,
                GAMMA,
                [LearnerSpec(np.zeros(4))],
                5,
                np.array(bad),
                np.random.default_rng(0),
                qstar,
                optimal,
            )


def test_falls_back_to_python_without_numba(monkeypatch) -> None:
    import sys

    import orlcli.algos.qlearning as ql

    monkeypatch.setitem(sys.modules, "numba", None)  # import numba now raises ImportError
    assert ql.compile_kernel() is ql.run_chunk
    assert ql.kernel(use_numba=False) is ql.run_chunk


class _HighUniforms:
    """A stand-in Generator whose uniforms sit just below 1 (the top of every CDF)."""

    def random(self, shape):
        return np.full(shape, 1.0 - 1e-12)


@pytest.mark.parametrize("use_numba", [True, False])
def test_zero_probability_state_is_never_sampled_when_a_row_sums_below_one(use_numba) -> None:
    # rows of states 0 and 1 sum to 1 - 1e-9 (valid within 1e-9) and never lead to state 2;
    # a uniform above 1 - 1e-9 must still pick a positive-probability state, not state 2
    P = np.zeros((3, 1, 3))
    P[0, 0] = P[1, 0] = [0.5, 0.5 - 1e-9, 0.0]
    P[2, 0] = [1.0, 0.0, 0.0]
    R = np.array([[0.0], [0.0], [5.0]])
    qstar, _, _ = policy_iteration(P, R, GAMMA)
    runs = q_learning(
        P,
        R,
        GAMMA,
        [LearnerSpec(np.zeros(3))],
        50,
        np.array([50]),
        _HighUniforms(),
        qstar,
        np.ones((3, 1), dtype=bool),
        use_numba=use_numba,
    )
    assert runs[0].q_final[2, 0] == 0.0  # state 2 was never visited (its reward is 5)
    assert runs[0].q_final[1, 0] == 0.0
    assert runs[0].q_final[0, 0] == 0.0


def test_sampling_cdf_is_pinned_at_the_last_positive_entry() -> None:
    from orlcli.algos.primitives import sampling_cdf

    P = np.array([[[0.3, 0.7 - 1e-9, 0.0], [1.0 - 1e-9, 0.0, 0.0], [0.2, 0.3, 0.5]]])
    cum = sampling_cdf(P)
    np.testing.assert_array_equal(cum[0, 0], [0.3, 1.0, 1.0])
    np.testing.assert_array_equal(cum[0, 1], [1.0, 1.0, 1.0])
    assert cum[0, 2, -1] == 1.0
    assert cum[0, 2, 0] == 0.2
