"""The RiverSwim model (arrays) and its Gymnasium environment ``orl/RiverSwim-v0``.

Registration and Gymnasium's checker are tests/envs/test_registration.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from orlcli.algos import ceopo
from orlcli.envs import RIVERSWIM_ID
from orlcli.envs.riverswim import LEFT, RIGHT, noisy_pair, riverswim_model
from orlcli.envs.riverswim_env import RiverSwimEnv


@pytest.mark.parametrize("S", [2, 3, 4, 6, 20])
def test_model_is_the_course_definition(S: int) -> None:
    P, R = riverswim_model(S)
    assert P.shape == (S, 2, S) and R.shape == (S, 2)
    np.testing.assert_allclose(P.sum(axis=2), 1.0)
    for s in range(S):
        assert P[s, LEFT, max(s - 1, 0)] == 1.0
    assert (P[0, RIGHT, 0], P[0, RIGHT, 1]) == (0.6, 0.4)
    for s in range(1, S - 1):
        assert (P[s, RIGHT, s - 1], P[s, RIGHT, s], P[s, RIGHT, s + 1]) == (0.05, 0.55, 0.4)
    assert (P[S - 1, RIGHT, S - 1], P[S - 1, RIGHT, S - 2]) == (0.6, 0.4)
    expected_R = np.zeros((S, 2))
    expected_R[0, LEFT], expected_R[S - 1, RIGHT] = 0.05, 1.0
    np.testing.assert_array_equal(R, expected_R)


def test_model_rejects_too_few_states() -> None:
    with pytest.raises(ValueError, match="states") as caught:
        riverswim_model(1)
    assert type(caught.value) is ValueError  # a library error, not the CLI's ConfigError


def test_noisy_pair_is_state_L_right() -> None:
    assert noisy_pair(4, "standard") is None
    assert noisy_pair(4, "uniform-reward") == (3, RIGHT)
    with pytest.raises(ValueError, match="variant") as caught:
        noisy_pair(4, "nope")
    assert type(caught.value) is ValueError


def test_made_by_id() -> None:
    env = gymnasium.make(RIVERSWIM_ID, n_states=5, variant="uniform-reward")
    assert isinstance(env.unwrapped, RiverSwimEnv)
    assert (env.unwrapped.n_states, env.unwrapped.variant) == (5, "uniform-reward")
    assert env.observation_space == gymnasium.spaces.Discrete(5)
    assert env.action_space == gymnasium.spaces.Discrete(2)
    assert env.reset(seed=3) == (0, {})
    assert env.spec.max_episode_steps is None  # no episodes: a time limit is the caller's
    env.close()


def rollout(env: RiverSwimEnv, seed: int, steps: int) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(0, 2, size=steps)
    trace = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(int(a))
        assert not term and not trunc
        trace.append((obs, r))
    return trace


def test_seeded_rollouts_are_identical() -> None:
    env = RiverSwimEnv(4, "uniform-reward")
    assert rollout(env, 7, 500) == rollout(env, 7, 500)
    assert rollout(env, 7, 500) != rollout(env, 8, 500)


@pytest.mark.slow
def test_transition_frequencies_match_the_model() -> None:
    """From each (s, a), next-state frequencies match P within 5 standard errors."""
    env = RiverSwimEnv(4)
    env.reset(seed=11)
    n = 4000
    for s in range(4):
        for a in (LEFT, RIGHT):
            counts = np.zeros(4)
            for _ in range(n):
                env.state = s
                nxt, *_ = env.step(a)
                counts[nxt] += 1
            p = env.P[s, a]
            se = np.sqrt(p * (1 - p) / n)
            assert np.all(np.abs(counts / n - p) <= 5 * se + 1e-12), (s, a, counts / n, p)


@pytest.mark.slow
def test_uniform_reward_varies_with_mean_one_and_q_star_unchanged() -> None:
    """The variant changes only the reward signal: Unif[0, 2] at (L, right), mean 1."""
    env = RiverSwimEnv(4, "uniform-reward")
    env.reset(seed=5)
    rewards = []
    for _ in range(20_000):
        env.state = 3
        rewards.append(env.step(RIGHT)[1])
    rewards = np.array(rewards)
    assert rewards.min() >= 0.0 and rewards.max() <= 2.0
    assert rewards.std() > 0.5  # Unif[0, 2] has sd 1/sqrt(3) ~ 0.577
    assert abs(rewards.mean() - 1.0) <= 5 * np.sqrt(1 / 3 / rewards.size)
    assert len(np.unique(rewards)) == rewards.size
    # the standard variant pays exactly 1 there, and every other pair pays its mean
    std_env = RiverSwimEnv(4)
    std_env.reset(seed=5)
    std_env.state = 3
    assert std_env.step(RIGHT)[1] == 1.0
    env.state = 0
    assert env.step(LEFT)[1] == 0.05
    # the mean model, hence Q* and pi*, is the same for both variants
    P, R = riverswim_model(4)
    standard = ceopo.true_model(P, R, 0.98, noisy_pair(4, "standard"))
    uniform = ceopo.true_model(P, R, 0.98, noisy_pair(4, "uniform-reward"))
    np.testing.assert_array_equal(standard.q_star, uniform.q_star)
    assert uniform.optimal_policy.tolist() == [1, 1, 1, 1]


def test_render_ansi_and_bad_arguments() -> None:
    env = RiverSwimEnv(3, render_mode="ansi")
    env.reset(seed=0)
    assert env.render().startswith("left bank [*][ ][ ] right bank")
    for bad, needle in (({"variant": "bumpy"}, "variant"), ({"render_mode": "human"}, "render")):
        with pytest.raises(ValueError, match=needle) as caught:
            RiverSwimEnv(3, **bad)
        assert type(caught.value) is ValueError
    with pytest.raises(ValueError, match="states") as caught:
        RiverSwimEnv(1)
    assert type(caught.value) is ValueError
    with pytest.raises(ValueError, match="action"):
        env.step(2)


@pytest.mark.parametrize(
    "action",
    [
        0.9,
        1.5,
        "1",
        1.0,
        0.0,
        np.float64(1.0),
        np.array([1]),
        np.array([[0]]),
        np.True_,
        None,
        2,
        -1,
        np.int64(2),
        2**70,
        np.uint64(1),
        np.array(1.0),
        [1],
        "x" * 1000,
    ],
    ids=repr,
)
def test_invalid_actions_are_refused_like_discrete_contains(action) -> None:
    """No silent int(): 0.9 is not left, 1.5 and '1' are not right; nothing is drawn."""
    env = RiverSwimEnv(4)
    env.reset(seed=3)
    assert not env.action_space.contains(action)
    before = env.np_random.bit_generator.state
    with pytest.raises(ValueError, match=r"is not an action of Discrete\(2\)") as caught:
        env.step(action)
    assert type(caught.value) is ValueError
    assert "0 (left) or 1 (right)" in str(caught.value) and len(str(caught.value)) < 300
    assert env.np_random.bit_generator.state == before and env.state == 0
    assert env.last_action is None


def test_valid_actions_are_what_discrete_contains_accepts() -> None:
    """Python ints, numpy integers and 0-d integer arrays; bools are ints, as in gymnasium."""
    accepted = [0, 1, np.int64(1), np.int8(0), np.int32(1), np.array(1), np.array(0, np.int16)]
    accepted += [True, False]
    for action in accepted:
        assert RiverSwimEnv().action_space.contains(action)
        plain, given = RiverSwimEnv(4), RiverSwimEnv(4)
        plain.reset(seed=9)
        given.reset(seed=9)
        for _ in range(20):
            assert given.step(action) == plain.step(int(action))
        assert given.last_action == int(action) and type(given.last_action) is int
