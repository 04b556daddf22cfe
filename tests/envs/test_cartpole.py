"""The compiled CartPole kernel against gymnasium's CartPole-v1, step for step and bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from orltest import gymnasium_episode

from orlcli.envs import cartpole
from orlcli.policies.mlp import MLPPolicy, n_params

# Weights of two networks that balance from many starts (found by `orl neuroevo`, seed 1), so
# the comparison also covers long and truncated (500-step) episodes.
GOOD = {
    False: [
        -0.002743027783884324,
        -0.019348953958205958,
        -0.013126290871230802,
        -0.017885777602470874,
        0.013752646199067861,
        0.007870711952340069,
        -0.014255912679746671,
        -0.0044692687664111795,
        0.017780672093793783,
        0.02678118767300887,
        -0.003959012562232322,
        0.017708058263420052,
        -0.008051915901724112,
        0.011744727880933807,
        0.00792839440110011,
        0.003427812066770789,
        -0.013769066218105953,
        0.018224066313102864,
        -0.0008522379360888285,
        0.004694592839655031,
        -0.023298451065069576,
        -0.017293271639631597,
        -0.002378182202853704,
        -0.02897246023055792,
        -0.004668048464230867,
    ],
}


def test_reset_states_are_gymnasiums() -> None:
    env = gym.make("CartPole-v1")
    seeds = [0, 1, 2, 12345, 2**32 - 1, 987654321]
    starts = cartpole.reset_states(seeds)
    for seed, start in zip(seeds, starts, strict=True):
        obs, _ = env.reset(seed=seed)
        assert np.array_equal(env.unwrapped.state, start)
        assert np.array_equal(obs, start.astype(np.float32))


def _cases():
    rng = np.random.default_rng(2024)
    cases = []
    for i in range(160):
        bias = bool(i % 2)
        scale = [0.01, 0.3, 1.0, 5.0][i % 4]
        cases.append((rng.normal(0, scale, n_params(bias)), bias, int(rng.integers(0, 2**32))))
    for _ in range(6):
        cases.append((np.array(GOOD[False]), False, int(rng.integers(0, 2**32))))
    return cases


def test_trajectories_equal_gymnasium_step_for_step() -> None:
    long_episodes = truncated_episodes = 0
    for params, bias, seed in _cases():
        states, actions = cartpole.trace_mlp(params, bias, cartpole.reset_states([seed])[0])
        replay = gymnasium_episode(params, bias, seed)
        truncated = replay.truncated
        assert replay.rewards == [1.0] * replay.steps
        assert np.array_equal(actions, replay.actions), (seed, bias)
        assert np.array_equal(states, replay.states), (seed, bias)  # float64 state, bit for bit
        assert np.array_equal(states.astype(np.float32), replay.observations)
        assert len(actions) <= cartpole.MAX_STEPS
        assert truncated == (len(actions) == cartpole.MAX_STEPS)
        long_episodes += len(actions) >= 100
        truncated_episodes += truncated
    # the cases include long and truncated episodes, not only early falls
    assert long_episodes >= 5 and truncated_episodes >= 3


def test_batched_rollout_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(7)
    for bias in (True, False):
        params = rng.normal(0, 0.5, (40, n_params(bias)))
        params[:3] = np.array(GOOD[False]) if not bias else params[:3]
        starts = cartpole.reset_states(rng.integers(0, 2**32, 40).tolist())
        batch = cartpole.rollout_mlp(params, bias, starts)
        single = [
            cartpole.rollout_mlp(params[i : i + 1], bias, starts[i : i + 1])[0] for i in range(40)
        ]
        traced = [len(cartpole.trace_mlp(params[i], bias, starts[i])[1]) for i in range(40)]
        assert batch.tolist() == single == traced
        assert batch.min() >= 1 and batch.max() <= 500


def test_batched_forward_equals_torch_module() -> None:
    rng = np.random.default_rng(8)
    for bias in (True, False):
        params = rng.normal(0, 1.0, (64, n_params(bias)))
        obs = rng.normal(0, 0.2, (64, 4)).astype(np.float32)
        batched = np.array(
            [cartpole.mlp_output(p, bias, o) for p, o in zip(params, obs, strict=True)]
        )
        with torch.no_grad():
            expected = [
                MLPPolicy.from_vector(p, bias)(torch.as_tensor(o)).item()
                for p, o in zip(params, obs, strict=True)
            ]
        np.testing.assert_allclose(batched, expected, rtol=1e-12, atol=1e-15)
        assert ((batched > 0) == (np.array(expected) > 0)).all()


def test_max_steps_truncates() -> None:
    start = cartpole.reset_states([3])
    lengths = cartpole.rollout_mlp(np.array([GOOD[False]]), False, start, max_steps=37)
    assert lengths.tolist() == [37]


@pytest.mark.parametrize(
    ("params", "bias", "starts"),
    [
        (np.zeros((2, 25)), False, np.zeros((3, 4))),  # rows differ
        (np.zeros(25), False, np.zeros((3, 4))),  # not (N, P)
        (np.zeros((3, 25)), True, np.zeros((3, 4))),  # 25 weights but bias=True needs 31
        (np.zeros((3, 31)), False, np.zeros((3, 4))),  # 31 weights but bias=False needs 25
        (np.zeros((3, 24)), False, np.zeros((3, 4))),
        (np.zeros((3, 25)), False, np.zeros((3, 3))),
    ],
)
def test_rollout_shape_errors(params, bias, starts) -> None:
    # numba has no bounds checks: a short vector would read past its row, so the wrapper refuses
    with pytest.raises(ValueError):
        cartpole.rollout_mlp(params, bias, starts)


@pytest.mark.parametrize(
    ("params", "bias", "start"),
    [
        (np.zeros(25), True, np.zeros(4)),
        (np.zeros(31), False, np.zeros(4)),
        (np.zeros((2, 25)), False, np.zeros(4)),
        (np.zeros(25), False, np.zeros(3)),
        (np.zeros(25), False, np.zeros((1, 4))),
    ],
)
def test_trace_shape_errors(params, bias, start) -> None:
    with pytest.raises(ValueError):
        cartpole.trace_mlp(params, bias, start)


def test_negative_max_steps_is_refused() -> None:
    with pytest.raises(ValueError):
        cartpole.trace_mlp(np.zeros(25), False, np.zeros(4), max_steps=-1)
    with pytest.raises(ValueError):
        cartpole.rollout_mlp(np.zeros((1, 25)), False, np.zeros((1, 4)), max_steps=-1)


def test_rollout_policy_is_rollout_mlp_on_the_repeated_vector() -> None:
    rng = np.random.default_rng(9)
    starts = cartpole.reset_states(rng.integers(0, 2**32, 30).tolist())
    for vector, bias in ((np.array(GOOD[False]), False), (rng.normal(0, 0.5, 31), True)):
        one = cartpole.rollout_policy(vector, bias, starts)
        many = cartpole.rollout_mlp(np.tile(vector, (30, 1)), bias, starts)
        assert one.tolist() == many.tolist()
    with pytest.raises(ValueError):
        cartpole.rollout_policy(np.zeros(25), True, starts)
    with pytest.raises(ValueError):
        cartpole.rollout_policy(np.zeros((1, 25)), False, starts)
