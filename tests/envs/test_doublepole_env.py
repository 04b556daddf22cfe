"""The Gymnasium environment ``orl/DoublePole-v0`` against the compiled kernel."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from orlcli.envs import doublepole as dp
from orlcli.envs import register_envs
from orlcli.envs.doublepole_env import DoublePoleEnv

# The only warnings the checker may give: the documented infinite, unnormalised bounds.
EXPECTED_WARNINGS = (
    "A Box action space minimum value is -infinity",
    "A Box action space maximum value is infinity",
    "For Box action spaces, we recommend using a symmetric and normalized space",
    "A Box observation space minimum value is -infinity",
    "A Box observation space maximum value is infinity",
)


def make(**kwargs) -> gymnasium.Env:
    register_envs()
    return gymnasium.make("orl/DoublePole-v0", **kwargs)


def test_passes_gymnasium_checker() -> None:
    env = make()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    unexpected = [m for m in messages if not any(e in m for e in EXPECTED_WARNINGS)]
    assert unexpected == []
    assert len(messages) == len(EXPECTED_WARNINGS)
    env.close()


def test_registration_is_idempotent_and_visible_in_the_spec() -> None:
    register_envs()
    register_envs()
    env = make()
    assert env.spec.max_episode_steps == 1000
    assert isinstance(env.unwrapped, DoublePoleEnv)
    assert env.observation_space == gymnasium.spaces.Box(-np.inf, np.inf, (6,), np.float64)
    assert env.action_space == gymnasium.spaces.Box(-np.inf, np.inf, (1,), np.float64)
    env.close()


def test_reset_is_the_start_state() -> None:
    env = DoublePoleEnv()
    for seed in (None, 0, 123):
        obs, info = env.reset(seed=seed)
        np.testing.assert_array_equal(info["state"], dp.START_STATE)
        np.testing.assert_array_equal(obs, np.array(dp.START_STATE) / np.array(dp.STATE_SCALE))
        assert obs.dtype == np.float64 and info["steps"] == 0


def linear_force(theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """F = (obs . theta - 0.5) * 20, the sum taken left to right like the kernel's policy."""
    a = 0.0
    for t, o in zip(theta.tolist(), obs.tolist(), strict=True):
        a += t * o
    return np.array([(a - 0.5) * 20.0])


def run_linear(env: gymnasium.Env, theta: np.ndarray, **reset_kwargs):
    """Steps, states and flags of one episode of the linear policy on ``env``."""
    obs, info = env.reset(**reset_kwargs)
    states, flags, total = [info["state"]], [], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(linear_force(theta, obs))
        np.testing.assert_array_equal(obs, dp.normalise(info["state"]))
        states.append(info["state"])
        flags.append((terminated, truncated))
        total += reward
        if terminated or truncated:
            return np.array(states), flags, total


def policies() -> list[np.ndarray]:
    rng = np.random.default_rng(4)
    star = np.array(dp.THETA_STAR)
    return [star, *(star + rng.normal(0, 1e-6, (4, 6))), *rng.uniform(-10, 10, (6, 6))]


@pytest.mark.parametrize("wrapped", [False, True], ids=["unwrapped", "make"])
def test_env_equals_the_kernel_step_for_step(wrapped: bool) -> None:
    """Exactly equal states (not just close): same control_step, same policy arithmetic."""
    env = make() if wrapped else DoublePoleEnv()
    lengths = []
    for theta in policies():
        states, flags, total = run_linear(env, theta)
        traj = dp.trajectory(theta)
        T = dp.episode_length(theta)
        np.testing.assert_array_equal(states, traj)
        assert len(flags) == total == T
        assert all(f == (False, False) for f in flags[:-1])
        if T < 1000:
            assert flags[-1] == (True, False)
        lengths.append(T)
    assert 1000 in lengths and min(lengths) < 20 and len(set(lengths)) > 3


def test_theta_star_is_truncated_at_1000() -> None:
    for env in (DoublePoleEnv(), make(), make(max_episode_steps=5000)):
        states, flags, total = run_linear(env, np.array(dp.THETA_STAR))
        assert total == 1000 and len(states) == 1001
        assert flags[-1] == (False, True)
        with pytest.raises(RuntimeError, match="reset"):
            env.unwrapped.step(np.array([0.0]))
        env.reset()
        env.step(np.array([0.0]))  # a new episode after reset


def test_custom_start_state_equals_the_kernel() -> None:
    start = np.array([0.5, -0.1, 0.02, 0.0, -0.01, 0.3])
    env = DoublePoleEnv()
    for theta in policies()[:3]:
        states, flags, _ = run_linear(env, theta, options={"state": start})
        np.testing.assert_array_equal(states, dp.trajectory(theta, start=start))
    # The option does not stick: a plain reset is the standard start again.
    _, info = env.reset()
    np.testing.assert_array_equal(info["state"], dp.START_STATE)
    _, info = env.reset(options={})
    np.testing.assert_array_equal(info["state"], dp.START_STATE)


def test_force_is_not_clipped_and_overflow_terminates() -> None:
    env = DoublePoleEnv()
    seen = []
    for force in (50.0, 500.0, 1e6):  # any force is applied as given, however large
        env.reset()
        _, _, terminated, _, info = env.step(np.array([force]))
        y = np.array(dp.START_STATE)
        assert terminated == dp.control_step(force, y)
        np.testing.assert_array_equal(info["state"], y)
        seen.append(info["state"][1])
    assert seen[0] < seen[1]  # not clipped: a harder push moves the cart faster
    env.reset()
    _, reward, terminated, truncated, info = env.step(np.array([np.inf]))
    assert (reward, terminated, truncated) == (1.0, True, False)
    assert not np.all(np.isfinite(info["state"]))


def test_bad_input_is_refused() -> None:
    env = DoublePoleEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))  # before the first reset
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0.0, 1.0]))
    for bad in ([0.0] * 5, [0.0, 0.0, np.nan, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="state") as caught:
            env.reset(options={"state": bad})
        assert type(caught.value) is ValueError  # a library error, not the CLI's ConfigError
    with pytest.raises(ValueError, match="render_mode") as caught:
        DoublePoleEnv(render_mode="human")
    assert type(caught.value) is ValueError


def test_returned_arrays_are_copies() -> None:
    env = DoublePoleEnv()
    obs0, info0 = env.reset()
    obs1, _, _, _, info1 = env.step(np.array([1.0]))
    np.testing.assert_array_equal(obs0, np.array(dp.START_STATE) / np.array(dp.STATE_SCALE))
    np.testing.assert_array_equal(info0["state"], dp.START_STATE)
    assert not np.shares_memory(obs1, info1["state"])
