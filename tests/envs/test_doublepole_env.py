"""The Gymnasium environment ``orl/DoublePole-v0`` against the compiled kernel.

Registration and Gymnasium's checker are tests/envs/test_registration.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from orlcli.envs import DOUBLEPOLE_ID
from orlcli.envs import doublepole as dp
from orlcli.envs.doublepole_env import SPEED_LIMIT, STATE_LIMIT, DoublePoleEnv


def make(**kwargs) -> gymnasium.Env:
    return gymnasium.make(DOUBLEPOLE_ID, **kwargs)


def test_spec_and_spaces() -> None:
    env = make()
    assert env.spec.max_episode_steps == dp.MAX_STEPS == 1000
    assert isinstance(env.unwrapped, DoublePoleEnv)
    high = np.array([0.5, 2500.0, 0.628329 / 0.52, 2500.0, 0.628329 / 0.52, 2500.0])
    assert env.observation_space == gymnasium.spaces.Box(-high, high, (6,), np.float64)
    assert np.all(np.isfinite(env.observation_space.low))
    assert env.action_space == gymnasium.spaces.Box(0.0, 1.0, (1,), np.float64)
    assert STATE_LIMIT == (2.4, SPEED_LIMIT, 0.628329, SPEED_LIMIT, 0.628329, SPEED_LIMIT)
    env.close()


def test_reset_is_the_start_state() -> None:
    env = DoublePoleEnv()
    for seed in (None, 0, 123):
        obs, info = env.reset(seed=seed)
        np.testing.assert_array_equal(info["state"], dp.START_STATE)
        np.testing.assert_array_equal(obs, np.array(dp.START_STATE) / np.array(dp.STATE_SCALE))
        assert obs.dtype == np.float64 and info["steps"] == 0
        assert env.observation_space.contains(obs)


def linear_output(theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """a = obs . theta, the sum taken left to right like the kernel's policy."""
    a = 0.0
    for t, o in zip(theta.tolist(), obs.tolist(), strict=True):
        a += t * o
    return np.array([a])


def run_linear(env: gymnasium.Env, theta: np.ndarray, **reset_kwargs):
    """Steps, states and flags of one episode of the linear policy on ``env``.

    Every observation before the end lies in the observation space.
    """
    obs, info = env.reset(**reset_kwargs)
    states, flags, total = [info["state"]], [], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(linear_output(theta, obs))
        np.testing.assert_array_equal(obs, dp.normalise(info["state"]))
        if not terminated:
            assert env.observation_space.contains(obs), (theta, info)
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


def _steps_past_the_sincos_range(theta: np.ndarray) -> int:
    """Non-failing steps of ``theta``'s episode in which an angle left |x| < 0.855.

    Each step is redone by the vectorised kernel, whose flag says so; it must land on
    the trajectory's next state.
    """
    traj = dp.trajectory(theta)
    y = np.zeros((dp.N_STATE, dp.LANE_WIDTH))
    w, z = np.empty_like(y), np.empty_like(y)
    exact = np.empty(dp.LANE_WIDTH, dtype=np.bool_)
    count = 0
    for k in range(len(traj) - 1):
        y[:, 0] = traj[k]
        force = np.full(dp.LANE_WIDTH, dp.force_of(dp.policy_output(theta, traj[k])))
        dp.step_lanes(1, force, y, w, z, exact)
        np.testing.assert_array_equal(z[:, 0], traj[k + 1])
        count += bool(not exact[0] and k < len(traj) - 2)
    return count


def test_env_equals_both_kernels_where_a_step_leaves_the_sincos_range() -> None:
    """Past the branch-free range the scalar transcription serves, in the env and both kernels."""
    rng = np.random.default_rng(4)
    thetas = np.array(dp.THETA_STAR) + rng.normal(0, 0.3, (60, 6))
    chosen = [t for t in thetas if _steps_past_the_sincos_range(t) > 0]
    assert len(chosen) >= 2
    lengths = dp.rollout_linear(np.array(chosen))
    env = DoublePoleEnv()
    for theta, length in zip(chosen, lengths, strict=True):
        states, flags, total = run_linear(env, theta)
        np.testing.assert_array_equal(states, dp.trajectory(theta))
        assert total == length == dp.episode_steps(theta, dp.START_ARRAY, dp.MAX_STEPS)


def test_theta_star_is_truncated_at_1000() -> None:
    for env in (DoublePoleEnv(), make(), make(max_episode_steps=5000)):
        states, flags, total = run_linear(env, np.array(dp.THETA_STAR))
        assert total == 1000 and len(states) == 1001
        assert flags[-1] == (False, True)
        with pytest.raises(RuntimeError, match="reset"):
            env.unwrapped.step(np.array([0.5]))
        env.reset()
        env.step(np.array([0.5]))  # a new episode after reset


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
    # A start on the edge of the bounds is accepted, and observed inside the box.
    obs, _ = env.reset(options={"state": np.array(STATE_LIMIT)})
    assert env.observation_space.contains(obs)
    obs, _ = env.reset(options={"state": -np.array(STATE_LIMIT)})
    assert env.observation_space.contains(obs)


def test_action_is_the_controller_output_of_shark() -> None:
    """F = (a - 0.5) * 20 N: the action box [0, 1] pushes with -10 N to 10 N."""
    env = DoublePoleEnv()
    for a, force in ((0.0, -10.0), (0.5, 0.0), (1.0, 10.0), (0.75, 5.0)):
        env.reset()
        _, _, terminated, _, info = env.step(np.array([a]))
        y = np.array(dp.START_STATE)
        assert terminated == dp.control_step(force, y)
        np.testing.assert_array_equal(info["state"], y)


def test_force_is_not_clipped_and_overflow_terminates() -> None:
    env = DoublePoleEnv()
    seen = []
    for a in (3.0, 25.5, 5e4):  # outside the action box, applied as given
        env.reset()
        _, _, terminated, _, info = env.step(np.array([a]))
        y = np.array(dp.START_STATE)
        assert terminated == dp.control_step((a - 0.5) * 20.0, y)
        np.testing.assert_array_equal(info["state"], y)
        seen.append(info["state"][1])
    assert seen[0] < seen[1]  # not clipped: a harder push moves the cart faster
    # A finite force so large that the state overflows ends the episode, as in the kernel.
    env.reset()
    _, reward, terminated, truncated, info = env.step(np.array([1e20]))
    assert (reward, terminated, truncated) == (1.0, True, False)
    assert not np.all(np.isfinite(info["state"]))
    assert dp.control_step(dp.force_of(1e20), np.array(dp.START_STATE)) is True


ACTIONS_REFUSED = [
    np.nan,
    np.array([np.nan]),
    np.inf,
    np.array([-np.inf]),
    1e308,  # finite, but its force (a - 0.5) * 20 is inf
    np.array([-1e308]),
    None,
    [None],
    "0.5",
    ["0.5"],
    True,
    np.array([True]),
    1j,
    np.array([0.5, 0.5]),
    np.array([[0.5]]),
    np.zeros(0),
    10**400,
    object(),
]


def _action_id(action: object) -> str:
    # a bare object's repr holds its address, which differs between pytest-xdist workers
    return "object()" if type(action) is object else repr(action)


@pytest.mark.parametrize("action", ACTIONS_REFUSED, ids=_action_id)
def test_malformed_and_non_finite_actions_are_refused(action) -> None:
    """Refused before anything moves, naming the action and the space (not an all-NaN step)."""
    env = DoublePoleEnv()
    env.reset()
    with pytest.raises(ValueError, match=r"is not an action of Box\(0\.0, 1\.0, \(1,\)") as caught:
        env.step(action)
    assert type(caught.value) is ValueError
    assert len(str(caught.value)) < 300 and "\n" not in str(caught.value)
    # The episode goes on from the untouched start state.
    _, _, terminated, _, info = env.step(np.array([0.5]))
    assert not terminated and info["steps"] == 1
    after = np.array(dp.START_STATE)
    dp.control_step(0.0, after)
    np.testing.assert_array_equal(info["state"], after)


def test_refusals_name_the_cause() -> None:
    env = DoublePoleEnv()
    env.reset()
    for action, needle in ((np.nan, "finite"), (np.inf, "finite"), (1e308, "overflows")):
        with pytest.raises(ValueError, match=needle):
            env.step(action)
    with pytest.raises(ValueError, match="one real number"):
        env.step(None)
    with pytest.raises(ValueError, match=r"^'x+\.\.\.x+' \(str\) is not"):  # a long repr is cut
        env.step("x" * 10_000)


def test_accepted_actions_are_one_finite_real_number() -> None:
    """Any integer or float dtype, shape (1,) or a scalar; all push like np.array([a])."""
    import torch

    reference = DoublePoleEnv()
    reference.reset()
    expected = reference.step(np.array([0.75]))[4]["state"]
    env = DoublePoleEnv()
    for action in (
        0.75,
        np.float64(0.75),
        np.float32(0.75),
        np.array(0.75),
        np.array([0.75], dtype=np.float32),
        [0.75],
        (0.75,),
        torch.tensor([0.75]),
    ):
        env.reset()
        np.testing.assert_array_equal(env.step(action)[4]["state"], expected, str(action))
    for integer in (1, np.int64(1), np.array([1]), np.array([1], dtype=np.uint8)):
        env.reset()
        _, _, _, _, info = env.step(integer)
        reference.reset()
        np.testing.assert_array_equal(info["state"], reference.step(np.array([1.0]))[4]["state"])
    env.reset()
    assert env.step(np.array([8e306]))[2] is True  # the largest finite forces are applied


def episode_observations(env: DoublePoleEnv, act) -> tuple[list[np.ndarray], bool]:
    """The observations of one episode under ``act(obs)``, and whether the last one failed."""
    obs, _ = env.reset()
    seen = [obs]
    while True:
        obs, _, terminated, truncated, _ = env.step(act(obs))
        seen.append(obs)
        if terminated or truncated:
            return seen, terminated


def assert_inside_until_the_end(env: DoublePoleEnv, act) -> int:
    seen, failed = episode_observations(env, act)
    inside = seen[:-1] if failed else seen
    for obs in inside:
        assert env.observation_space.contains(obs), obs
    return len(seen) - 1


def test_observations_stay_in_the_box_over_random_policies() -> None:
    """Every non-terminal observation lies in the box, whatever the policy pushes with."""
    env = DoublePoleEnv()
    rng = np.random.default_rng(8)
    lengths = []
    # theta*, linear policies near it and in the paper's search box
    star = np.array(dp.THETA_STAR)
    thetas = [star, *rng.normal(star, 1.0, (20, 6)), *rng.uniform(-dp.BOX, dp.BOX, (150, 6))]
    for theta in thetas:
        lengths.append(assert_inside_until_the_end(env, lambda obs, t=theta: linear_output(t, obs)))
    # random outputs in the action box (forces within +-10 N), and far outside it
    env.action_space.seed(9)
    for _ in range(20):
        lengths.append(assert_inside_until_the_end(env, lambda obs: env.action_space.sample()))
    for _ in range(20):
        lengths.append(assert_inside_until_the_end(env, lambda obs: rng.uniform(-30, 30, 1)))
    assert max(lengths) == 1000 and min(lengths) < 10  # both ends of the episode are covered


def has_failed(states: np.ndarray) -> np.ndarray:
    """The kernel's failure test, row by row (NaN compares false, so it fails)."""
    inside = (
        (np.abs(states[:, 0]) <= dp.X_LIMIT)
        & (np.abs(states[:, 2]) <= dp.ANGLE_LIMIT)
        & (np.abs(states[:, 4]) <= dp.ANGLE_LIMIT)
    )
    return ~inside


def test_speeds_of_random_linear_policies_stay_far_below_the_bound() -> None:
    """Over 20000 random linear policies (the kernel, same dynamics), the fastest non-failed
    state is far below SPEED_LIMIT, and every non-failed state lies within STATE_LIMIT."""
    rng = np.random.default_rng(10)
    limit = np.array(STATE_LIMIT)
    fastest = np.zeros(3)
    for scale in (1.0, 10.0, dp.BOX, 1000.0):
        for theta in rng.uniform(-scale, scale, (5000, 6)):
            states = dp.trajectory(theta)[1:]
            before = states[~has_failed(states)]
            if len(before):
                assert np.all(np.abs(before) <= limit)
                fastest = np.maximum(fastest, np.abs(before[:, 1::2]).max(axis=0))
    assert np.all(fastest < SPEED_LIMIT / 10), fastest


def test_bad_input_is_refused() -> None:
    env = DoublePoleEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.5]))  # before the first reset
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0.0, 1.0]))
    bad_starts = (
        [0.0] * 5,
        [0.0, 0.0, np.nan, 0.0, 0.0, 0.0],
        [2.5, 0.0, 0.0, 0.0, 0.0, 0.0],  # outside the track: already failed
        [0.0, 0.0, 0.0, 0.0, -0.7, 0.0],  # pole 2 beyond 36 degrees
        [0.0, 0.0, 0.0, 2 * SPEED_LIMIT, 0.0, 0.0],
        [0.0, np.inf, 0.0, 0.0, 0.0, 0.0],
    )
    for bad in bad_starts:
        with pytest.raises(ValueError, match="state") as caught:
            env.reset(options={"state": bad})
        assert type(caught.value) is ValueError  # a library error, not the CLI's ConfigError
    with pytest.raises(ValueError, match="render_mode") as caught:
        DoublePoleEnv(render_mode="human")
    assert type(caught.value) is ValueError


def test_returned_arrays_are_copies() -> None:
    env = DoublePoleEnv()
    obs0, info0 = env.reset()
    obs1, _, _, _, info1 = env.step(np.array([0.55]))
    np.testing.assert_array_equal(obs0, np.array(dp.START_STATE) / np.array(dp.STATE_SCALE))
    np.testing.assert_array_equal(info0["state"], dp.START_STATE)
    assert not np.shares_memory(obs1, info1["state"])
