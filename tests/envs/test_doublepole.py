"""The compiled double-pole kernel ``orlcli.envs.doublepole`` against an independent reference.

The reference below is transcribed from the equations of the authors' simulator (Shark's
``DoublePole``, as the docstring of ``orlcli.envs.doublepole`` lists them) in plain Python
floats and the ``math`` module, with the textbook RK4 (k1..k4); it never calls the kernel.
The kernel follows the simulator's order of operations instead, so the two agree to
rounding (~1e-12 over a control step), not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orlcli.envs import doublepole as dp

# --- reference, from the simulator's equations -----------------------------------------

G = -9.81  # GRAVITY, used as g in the code's convention: gsin = GRAVITY * sin(th)
M_CART = 1.0
M = (0.1, 0.01)  # pole masses
L = (0.5, 0.05)  # pole half-lengths
MU_C, MU_P = 5e-4, 2e-6
TAU = 0.01
SCALE = (4.8, 2.0, 0.52, 2.0, 0.52, 2.0)
START = [0.0, 0.0, math.pi / 180.0, 0.0, 0.0, 0.0]


def ref_derivative(force: float, s: list[float]) -> list[float]:
    """ds/dt of s = [x, xdot, th1, th1dot, th2, th2dot], transcribed from the equations."""
    xdot = s[1]
    ths, thdots = (s[2], s[4]), (s[3], s[5])
    temp = [MU_P * thdots[i] / (M[i] * L[i]) for i in range(2)]
    f_eff = [
        M[i] * L[i] * thdots[i] ** 2 * math.sin(ths[i])
        + 0.75 * M[i] * math.cos(ths[i]) * (temp[i] + G * math.sin(ths[i]))
        for i in range(2)
    ]
    m_eff = [M[i] * (1.0 - 0.75 * math.cos(ths[i]) ** 2) for i in range(2)]
    sgn = 1.0 if xdot > 0 else (-1.0 if xdot < 0 else 0.0)
    xddot = (force - MU_C * sgn + sum(f_eff)) / (M_CART + sum(m_eff))
    thddot = [
        -0.75 * (xddot * math.cos(ths[i]) + G * math.sin(ths[i]) + temp[i]) / L[i] for i in range(2)
    ]
    return [xdot, xddot, thdots[0], thddot[0], thdots[1], thddot[1]]


def ref_rk4(force: float, s: list[float], h: float = TAU) -> list[float]:
    """Textbook classical RK4: s + h/6 (k1 + 2 k2 + 2 k3 + k4)."""
    k1 = ref_derivative(force, s)
    k2 = ref_derivative(force, [a + h / 2 * b for a, b in zip(s, k1, strict=True)])
    k3 = ref_derivative(force, [a + h / 2 * b for a, b in zip(s, k2, strict=True)])
    k4 = ref_derivative(force, [a + h * b for a, b in zip(s, k3, strict=True)])
    return [
        a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
    ]


def ref_control_step(force: float, s: list[float]) -> tuple[list[float], bool]:
    """Two RK4 steps with the force held, then the simulator's failure test."""
    s = ref_rk4(force, ref_rk4(force, s))
    failed = abs(s[0]) > 2.4 or abs(s[2]) > 0.628329 or abs(s[4]) > 0.628329
    return s, failed


def ref_force(theta, s: list[float]) -> float:
    a = sum(t * (v / d) for t, v, d in zip(theta, s, SCALE, strict=True))
    return (a - 0.5) * 20.0


def ref_episode_length(theta, max_steps: int = 1000) -> int:
    s = list(START)
    for t in range(1, max_steps + 1):
        s, failed = ref_control_step(ref_force(theta, s), s)
        if failed:
            return t
    return max_steps


# --- constants and derivatives -----------------------------------------------------------


def test_constants_are_the_simulators() -> None:
    assert dp.START_STATE == pytest.approx(START, abs=0)
    assert dp.STATE_SCALE == SCALE
    assert (dp.GRAVITY, dp.MUC, dp.MUP, dp.TAU, dp.SUBSTEPS) == (G, MU_C, MU_P, TAU, 2)
    assert (dp.X_LIMIT, dp.ANGLE_LIMIT, dp.MAX_STEPS) == (2.4, 0.628329, 1000)
    assert dp.THETA_STAR == (-4.19408, -13.2605, -1.54318, -36.91, 4.39037, 3.53484)


def test_derivatives_at_the_start_state_by_hand() -> None:
    """Start state [0, 0, 1 deg, 0, 0, 0], F = 0.

    No velocities, so temp_i = 0, the th^2 terms vanish and sgn(xdot) = sgn(0) = 0.
    th1 = pi/180: sin = 0.0174524064, cos = 0.9998476952, GRAVITY*sin = -0.1712081072.
      F~_1 = 0.75 * 0.1 * cos * (GRAVITY*sin) = -0.0128386523;  F~_2 = 0 (th2 = 0)
      m~_1 = 0.1 * (1 - 0.75 cos^2) = 0.0250228440;           m~_2 = 0.01 * 0.25 = 0.0025
      xddot = F~_1 / (1 + m~_1 + m~_2) = -0.0128386523 / 1.0275228440 = -0.0124947610
      th1ddot = -0.75 * (xddot*cos + GRAVITY*sin) / 0.5 = -1.5 * (-0.1837009) = 0.2755514477
      th2ddot = -0.75 * (xddot*1 + 0) / 0.05 = -15 * xddot = 0.1874214149
    The pole leans to +th, gravity (negative GRAVITY with the minus sign) pulls it further
    over, and the cart is pushed back: the signs of the code's convention.
    """
    d = dp.accelerations(0.0, *dp.START_STATE[1:])
    np.testing.assert_allclose(d, [-0.0124947610, 0.2755514477, 0.1874214149], rtol=1e-8)
    np.testing.assert_allclose(d, ref_derivative(0.0, START)[1::2], rtol=1e-14)


STATES = [
    START,
    [0.3, -0.7, 0.05, 1.1, -0.2, -3.0],  # moving left: sgn(xdot) = -1
    [-1.9, 1.4, -0.4, -2.5, 0.6, 7.0],  # near the limits, fast short pole
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # upright and at rest
]
FORCES = [0.0, 10.0, -7.3, 291.5]


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("force", FORCES)
def test_derivatives_match_the_simulators_equations(state: list[float], force: float) -> None:
    d = dp.accelerations(force, *state[1:])
    np.testing.assert_allclose(d, ref_derivative(force, state)[1::2], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("force", FORCES)
def test_control_step_is_two_textbook_rk4_steps(state: list[float], force: float) -> None:
    y = np.array(state)
    failed = dp.control_step(force, y)
    expected, expected_failed = ref_control_step(force, state)
    np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-12)
    assert failed == expected_failed


def test_rk4_step_is_one_textbook_step() -> None:
    *y, exact = dp._rk4(dp._scalar_sincos, 3.0, *STATES[1])
    assert exact
    np.testing.assert_allclose(y, ref_rk4(3.0, STATES[1]), rtol=1e-13, atol=1e-15)


def test_failure_test_is_strict_and_counts_nan() -> None:
    # A state exactly on the boundary after the step is still inside; just past it fails.
    assert dp.control_step(0.0, np.array([2.4, 0, 0, 0, 0, 0.0])) is False
    assert dp.control_step(0.0, np.array([2.41, 0, 0, 0, 0, 0.0])) is True
    assert dp.control_step(0.0, np.array([0, 0, 0, 0, -0.63, 0.0])) is True
    assert dp.control_step(float("nan"), np.array(START)) is True


# --- episodes ----------------------------------------------------------------------------


def test_theta_star_balances_1000_steps() -> None:
    """The smoke check of the set-up: the paper's theta* balances all 1000 steps in float64."""
    assert dp.episode_length(np.array(dp.THETA_STAR)) == 1000
    assert dp.rollout_linear(np.array([dp.THETA_STAR]))[0] == 1000


def test_zero_policy_fails_fast_like_the_reference() -> None:
    # theta = 0 pushes with a constant -10 N: the docstring's example, 5 steps.
    assert dp.episode_length(np.zeros(6)) == ref_episode_length([0.0] * 6) == 5


def test_short_episodes_equal_the_independent_reference() -> None:
    """Lengths of failing random policies agree with the textbook-RK4 reference exactly.

    Far from the failure boundary, rounding-level differences cannot move the failing step.
    """
    rng = np.random.default_rng(11)
    thetas = rng.uniform(-10, 10, (40, 6))
    ours = dp.rollout_linear(thetas)
    assert ours.max() < 1000  # the comparison is about failing episodes
    assert ours.tolist() == [ref_episode_length(t.tolist()) for t in thetas]


def test_theta_star_trajectory_follows_the_reference_early_on() -> None:
    traj = dp.trajectory(np.array(dp.THETA_STAR), max_steps=50)
    s = list(START)
    for t in range(1, 51):
        s, failed = ref_control_step(ref_force(dp.THETA_STAR, s), s)
        assert not failed
        np.testing.assert_allclose(traj[t], s, rtol=1e-9, atol=1e-11)


def balancing_mix(seed: int, n_random: int) -> np.ndarray:
    """Random-search thetas plus theta* and tiny perturbations of it (long episodes), shuffled."""
    rng = np.random.default_rng(seed)
    star = np.array(dp.THETA_STAR)
    thetas = np.vstack(
        [
            rng.uniform(-10, 10, (n_random, 6)),
            rng.uniform(-50, 50, (n_random // 4, 6)),
            star,
            star + rng.normal(0, 1e-6, (20, 6)),
        ]
    )
    return thetas[rng.permutation(len(thetas))]


def test_batched_rollout_equals_one_at_a_time() -> None:
    thetas = balancing_mix(3, 300)
    batch = dp.rollout_linear(thetas)
    single = [dp.episode_length(t) for t in thetas]
    assert batch.dtype == np.int64 and batch.shape == (len(thetas),)
    assert batch.tolist() == single
    assert (batch == 1000).sum() >= 2 and (batch < 20).sum() > 100  # both kinds present
    assert batch.tolist() == [len(dp.trajectory(t)) - 1 for t in thetas]
    # Order in the batch does not matter (no state leaks between episodes).
    assert dp.rollout_linear(thetas[::-1]).tolist() == single[::-1]


def test_max_steps_and_custom_start() -> None:
    star = np.array(dp.THETA_STAR)
    assert dp.episode_length(star, max_steps=37) == 37
    start = np.array([0.1, 0.0, 0.0, 0.0, -0.02, 0.0])
    traj = dp.trajectory(star, max_steps=20, start=start)
    np.testing.assert_array_equal(traj[0], start)
    assert dp.episode_length(star, max_steps=20, start=start) == len(traj) - 1


def test_trajectory_starts_at_start_and_ends_at_the_failure() -> None:
    thetas = balancing_mix(5, 30)
    inside = np.array([2.4, np.inf, 0.628329, np.inf, 0.628329, np.inf])
    for theta in thetas:
        traj = dp.trajectory(theta)
        T = dp.episode_length(theta)
        assert traj.shape == (T + 1, 6)
        np.testing.assert_array_equal(traj[0], dp.START_STATE)
        assert np.all(np.abs(traj[:-1]) <= inside)  # every state before the last is inside
        if T < 1000:
            assert not np.all(np.abs(traj[-1]) <= inside)


@pytest.mark.parametrize(
    "bad", [np.nan, np.inf, -np.inf, 1e308, -1e308], ids=["nan", "inf", "-inf", "huge", "-huge"]
)
def test_non_finite_or_huge_theta_fails_at_step_one(bad: float) -> None:
    """An overflowing force makes the state non-finite; that must fail, never balance forever."""
    for theta in (np.full(6, bad), np.array([0, 0, bad, 0, 0, 0.0])):
        assert dp.episode_length(theta) == 1
        assert dp.rollout_linear(np.vstack([theta, theta])).tolist() == [1, 1]
        assert dp.trajectory(theta).shape == (2, 6)


def test_wrappers_check_shapes() -> None:
    with pytest.raises(ValueError, match="thetas"):
        dp.rollout_linear(np.zeros(6))
    with pytest.raises(ValueError, match="thetas"):
        dp.rollout_linear(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="theta"):
        dp.trajectory(np.zeros(7))
    with pytest.raises(ValueError, match="start"):
        dp.episode_length(np.zeros(6), start=np.zeros(5))
    with pytest.raises(ValueError, match="max_steps"):
        dp.episode_length(np.zeros(6), max_steps=0)
    with pytest.raises(ValueError, match="sigma"):
        dp.stochastic_episodes(np.zeros(6), 0.0, np.zeros((1, 1000)))
    with pytest.raises(ValueError, match="noise"):
        dp.stochastic_episodes(np.zeros(6), 1.0, np.zeros((1, 999)))


def test_the_compiled_cores_are_the_wrappers() -> None:
    star = np.array(dp.THETA_STAR)
    assert dp.episode_steps(star, dp.START_ARRAY, 1000) == dp.episode_length(star) == 1000
    y = np.array(STATES[2])
    *state, failed = dp.step_scalars(7.0, *y)
    assert failed == dp.control_step(7.0, y)
    np.testing.assert_array_equal(state, y)
    assert dp.policy_output_scalars(star, *STATES[1]) == dp.policy_output(star, np.array(STATES[1]))
    np.testing.assert_array_equal(dp.START_ARRAY, dp.START_STATE)
    np.testing.assert_array_equal(dp.STATE_SCALE_ARRAY, dp.STATE_SCALE)


def test_kernel_identity_names_the_definition_and_the_paths() -> None:
    identity = dp.kernel_identity(dp.VECTORISED, dp.SCALAR)
    assert identity == {"simulator": dp.KERNEL, "paths": ["vectorised, 4 lanes", "scalar"]}
    assert "__sincos_fma" in dp.KERNEL and "tau=0.01" in dp.KERNEL
    assert dp.kernel_identity(dp.SCALAR)["paths"] == ["scalar"]
    for bad in ((), ("gpu",)):
        with pytest.raises(ValueError, match="paths"):
            dp.kernel_identity(*bad)


def test_normalise_is_the_policy_input() -> None:
    s = np.array([1.2, -1.0, 0.26, 4.0, -0.13, 0.5])
    np.testing.assert_allclose(dp.normalise(s), [0.25, -0.5, 0.5, 2.0, -0.25, 0.25])
    theta = np.arange(1.0, 7.0)
    assert dp.policy_output(theta, s) == pytest.approx(float(dp.normalise(s) @ theta), rel=1e-15)
    assert dp.force_of(0.5) == 0.0 and dp.force_of(1.0) == 10.0 and dp.force_of(0.0) == -10.0


# --- the Gaussian (eNAC) policy ----------------------------------------------------------


def test_zero_noise_equals_the_deterministic_episodes() -> None:
    thetas = balancing_mix(7, 12)
    sigma = 0.7
    for theta in thetas:
        lengths, grads = dp.stochastic_episodes(theta, sigma, np.zeros((2, 1000)))
        T = dp.episode_length(theta)
        assert lengths.tolist() == [T, T]
        # eps = 0: no theta gradient; d/dsigma log N = (eps^2 - 1)/sigma = -1/sigma per step.
        np.testing.assert_array_equal(grads[:, :6], 0.0)
        np.testing.assert_allclose(grads[:, 6], -T / sigma, rtol=1e-12)


def ref_gaussian_episode(theta, sigma: float, eps, max_steps: int):
    """One episode of a ~ N(s_n . theta, sigma) with the reference dynamics.

    grad log N(a; mu, sigma) = ((a - mu) / sigma^2 * s_n, ((a - mu)^2 - sigma^2) / sigma^3),
    summed over the steps taken, the failing step included.
    """
    s = list(START)
    g = [0.0] * 7
    for t in range(max_steps):
        sn = [v / d for v, d in zip(s, SCALE, strict=True)]
        mu = sum(a * b for a, b in zip(theta, sn, strict=True))
        a = mu + sigma * eps[t]
        for i in range(6):
            g[i] += (a - mu) / sigma**2 * sn[i]
        g[6] += ((a - mu) ** 2 - sigma**2) / sigma**3
        s, failed = ref_control_step((a - 0.5) * 20.0, s)
        if failed:
            return t + 1, g
    return max_steps, g


@pytest.mark.parametrize(
    ("theta", "sigma", "max_steps"),
    [(dp.THETA_STAR, 0.3, 40), ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 1.0, 100)],
    ids=["theta-star-truncated", "zero-fails"],
)
def test_gradient_sums_match_an_independent_computation(theta, sigma, max_steps) -> None:
    noise = np.random.default_rng(2).standard_normal((3, max_steps))
    lengths, grads = dp.stochastic_episodes(np.array(theta), sigma, noise, max_steps=max_steps)
    for e in range(3):
        T, g = ref_gaussian_episode(theta, sigma, noise[e].tolist(), max_steps)
        assert lengths[e] == T
        np.testing.assert_allclose(grads[e], g, rtol=1e-9, atol=1e-9)
    if max_steps == 40:
        assert lengths.tolist() == [40, 40, 40]
    else:
        assert lengths.max() < 100
