"""Compiled, batched double-pole balancing (Heidrich-Meisner & Igel 2008), linear policies.

## Description
Two poles of different length hinged side by side on one cart that moves on a
track with friction; the agent pushes the cart with a continuous force and must
keep both poles up. The set-up is the authors' own simulator, later published in
the Shark library as ``DoublePole`` ("based on code written by Verena
Heidrich-Meisner"); docs/paper.md ("What was set up") explains why it, and not the
paper's garbled footnote, is the definition. The Gymnasium registration of the
same dynamics is ``orl/DoublePole-v0`` (``orlcli.envs.doublepole_env``).

## State
| Num | State                      | unit  | normalised by | fails outside        |
|-----|----------------------------|-------|---------------|----------------------|
| 0   | cart position x            | m     | 4.8           | (-2.4, 2.4)          |
| 1   | cart velocity              | m/s   | 2             |                      |
| 2   | angle of pole 1 (long)     | rad   | 0.52          | +-0.628329 (36 deg)  |
| 3   | angular velocity of pole 1 | rad/s | 2             |                      |
| 4   | angle of pole 2 (short)    | rad   | 0.52          | +-0.628329 (36 deg)  |
| 5   | angular velocity of pole 2 | rad/s | 2             |                      |

Angles are from vertical. A policy sees the normalised state ``s_n``.

## Action
A linear policy outputs ``a = s_n . theta`` (theta in R^6); the force on the cart
is ``F = (a - 0.5) * 20`` newtons, not clipped.

## Dynamics
Cart 1 kg; pole 1 half-length 0.5 m and mass 0.1 kg; pole 2 half-length 0.05 m
and mass 0.01 kg; ``GRAVITY = -9.81`` (the code's sign convention); cart friction
mu_c = 5e-4 and pole friction mu_p = 2e-6. With l_i the half-length:

    temp_i  = mu_p * thdot_i / (m_i * l_i)
    F~_i    = m_i * l_i * thdot_i^2 * sin(th_i)
              + 0.75 * m_i * cos(th_i) * (temp_i + GRAVITY * sin(th_i))
    m~_i    = m_i * (1 - 0.75 * cos(th_i)^2)
    xddot   = (F - mu_c * sgn(xdot) + F~_1 + F~_2) / (m_c + m~_1 + m~_2)
    thddot_i = -0.75 * (xddot * cos(th_i) + GRAVITY * sin(th_i) + temp_i) / l_i

with sgn(0) = 0. Classical RK4 with step tau = 0.01 s, two RK4 steps per control
step (0.02 s) with the force held across both; the RK4 arithmetic follows the
simulator's order of operations, because the landscape is chaotic near the optimum
(perturbations of 1e-9 change the count: docs/paper.md, "How sensitive theta* is") and
rounding order is part of it.

## Start, reward, end
Every episode starts at ``[0, 0, 1 degree, 0, 0, 0]`` (deterministic). The reward
is 1 per step and the fitness of a policy is its episode length T. The episode
fails when |x| > 2.4 or |th_i| > 0.628329 after a step (that step counts), and
succeeds at ``MAX_STEPS`` = 1000 steps (20 s).

## Kernels
``episode_length`` runs one policy, ``rollout_linear`` a whole population (an
(N, 6) array, one episode each) in one compiled call, ``trajectory`` records the
states, and ``stochastic_episodes`` runs the Gaussian policy of the episodic
natural actor-critic from pre-drawn noise, returning each episode's length and its
summed log-likelihood gradient. numba does no bounds checks, so the Python
wrappers check every shape first. The compiled cores are public, for other kernels
to build on (the eNAC kernel, ``orlcli.algos.enac_kernel``): ``step_scalars`` and
``policy_output_scalars`` (a control step and the policy output, the state as six
scalars), ``episode_steps`` (one episode, unchecked), ``step_lanes`` (a control step
of many episodes), ``START_ARRAY`` and ``STATE_SCALE_ARRAY``.

``rollout_linear`` advances all its episodes together (``step_lanes``), a control
step at a time in loops that LLVM vectorises (``LANE_WIDTH`` lanes), with the
branch-free sine and cosine below (|angle| < 0.855 rad); a lane whose step met an
angle outside that range is redone by ``step_scalars``, so every episode is bit for
bit the one-at-a-time kernel's (``episode_steps``), and faster.

## Sine and cosine
Every kernel here, scalar or vectorised, and so the Gymnasium env, the replays and
the eNAC kernel, takes its sines and cosines from ``orlcli.envs.sincos``: glibc
2.36's ``__sincos_fma`` transcribed, which defines them for |angle| < 105414336 rad,
on every OS and CPU (its ``fma`` rounds once everywhere). Only beyond that, and for
inf and NaN (an overflowing state, which has failed), does libm serve; no finite
stage angle of the simulator comes near it. ``KERNEL`` names this definition, and
``kernel_identity`` is what a run records of it in summary.json.

>>> import numpy as np
>>> rollout_linear(np.zeros((2, 6))).tolist()
[5, 5]
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from orlcli.envs.sincos import sin_cos, sincos

GRAVITY = -9.81
MASSCART = 1.0
MASSPOLE_1 = 0.1
LENGTH_1 = 0.5  # half-length of pole 1
MASSPOLE_2 = 0.01
LENGTH_2 = 0.05  # half-length of pole 2
MUC = 5e-4  # cart friction
MUP = 2e-6  # pole friction
TAU = 0.01  # RK4 step
SUBSTEPS = 2  # RK4 steps per control step (0.02 s)
FORCE_SCALE = 20.0  # F = (a - 0.5) * FORCE_SCALE
FORCE_OFFSET = 0.5
X_LIMIT = 2.4
ANGLE_LIMIT = 0.628329  # 36 degrees
MAX_STEPS = 1000
N_STATE = 6
#: The start state [0, 0, 1 degree, 0, 0, 0].
START_STATE = (0.0, 0.0, math.pi / 180.0, 0.0, 0.0, 0.0)
#: Divisors of the normalised policy input.
STATE_SCALE = (4.8, 2.0, 0.52, 2.0, 0.52, 2.0)
#: The paper's reported optimum (Fig. 1d and 2); balances 1000 steps under this set-up.
THETA_STAR = (-4.19408, -13.2605, -1.54318, -36.91, 4.39037, 3.53484)
#: The paper's search box for CMA-ES candidates.
BOX = 50.0

#: ``STATE_SCALE`` and ``START_STATE`` as arrays, as the compiled kernels read them.
STATE_SCALE_ARRAY = np.array(STATE_SCALE)
START_ARRAY = np.array(START_STATE)
#: The simulator's definition, as summary.json records it (``kernel_identity``).
KERNEL = (
    f"Shark DoublePole, RK4 tau={TAU:g} s x{SUBSTEPS} per step, float64; "
    "sin/cos: glibc 2.36 __sincos_fma transcribed (libm for |x| >= 105414336)"
)


@njit(cache=True, inline="always", error_model="numpy")
def _scalar_sincos(x: float):
    """``sin_cos`` in the form ``_accelerations`` takes: its values are right for every x."""
    sin, cos = sin_cos(x)
    return sin, cos, True


@njit(cache=True, inline="always", error_model="numpy")
def _accelerations(trig, force: float, y1: float, y2: float, y3: float, y4: float, y5: float):
    """(xddot, th1ddot, th2ddot, exact) at state (., y1..y5), with ``trig`` for the angles.

    ``trig`` is the scalar ``_scalar_sincos`` or the branch-free ``sincos`` of
    ``orlcli.envs.sincos``; ``exact`` is False where an angle was outside the latter's
    range (|x| >= 0.855), whose values must then not be trusted.
    The divisions by constants are not turned into multiplications: they must round
    as the simulator's do (numba's "numpy" error model only drops the zero-divisor
    checks, which no divisor here can meet and which would stop vectorisation).
    """
    sintheta_1, costheta_1, exact_1 = trig(y2)
    gsintheta_1 = GRAVITY * sintheta_1
    sintheta_2, costheta_2, exact_2 = trig(y4)
    gsintheta_2 = GRAVITY * sintheta_2
    ml_1 = LENGTH_1 * MASSPOLE_1
    ml_2 = LENGTH_2 * MASSPOLE_2
    temp_1 = MUP * y3 / ml_1
    temp_2 = MUP * y5 / ml_2
    fi_1 = (ml_1 * y3 * y3 * sintheta_1) + (0.75 * MASSPOLE_1 * costheta_1 * (temp_1 + gsintheta_1))
    fi_2 = (ml_2 * y5 * y5 * sintheta_2) + (0.75 * MASSPOLE_2 * costheta_2 * (temp_2 + gsintheta_2))
    mi_1 = MASSPOLE_1 * (1.0 - (0.75 * costheta_1 * costheta_1))
    mi_2 = MASSPOLE_2 * (1.0 - (0.75 * costheta_2 * costheta_2))
    sgn = 1.0 if y1 > 0.0 else (-1.0 if y1 < 0.0 else 0.0)
    xddot = (force - MUC * sgn + fi_1 + fi_2) / (mi_1 + mi_2 + MASSCART)
    th1ddot = -0.75 * (xddot * costheta_1 + gsintheta_1 + temp_1) / LENGTH_1
    th2ddot = -0.75 * (xddot * costheta_2 + gsintheta_2 + temp_2) / LENGTH_2
    return xddot, th1ddot, th2ddot, exact_1 & exact_2


@njit(cache=True)
def accelerations(force: float, y1: float, y2: float, y3: float, y4: float, y5: float):
    """(xddot, th1ddot, th2ddot) at state (., y1..y5) under ``force`` (x itself does not enter)."""
    xddot, th1ddot, th2ddot, _ = _accelerations(_scalar_sincos, force, y1, y2, y3, y4, y5)
    return xddot, th1ddot, th2ddot


@njit(cache=True, inline="always", error_model="numpy")
def _rk4(trig, force: float, y0: float, y1: float, y2: float, y3: float, y4: float, y5: float):
    """One classical RK4 step of length TAU on scalars, in the simulator's order of operations.

    The state lives in registers (no array views, so no reference counting in the loop);
    the four stages are k1 = d, k2 = e, k3 = m, k4 = e again, and the update is
    y + h/6 * (k1 + k4 + 2 * (k2 + k3)), summed exactly as the simulator sums it. The
    intermediate cart positions are never needed: the accelerations do not depend on x.
    The last value says whether every angle was in the transcription's range (see
    ``_accelerations``).
    """
    hh = TAU * 0.5
    h6 = TAU / 6.0
    a1, a3, a5, exact_d = _accelerations(trig, force, y1, y2, y3, y4, y5)
    d0, d1, d2, d3, d4, d5 = y1, a1, y3, a3, y5, a5
    t1, t2 = y1 + hh * d1, y2 + hh * d2
    t3, t4, t5 = y3 + hh * d3, y4 + hh * d4, y5 + hh * d5
    a1, a3, a5, exact_e = _accelerations(trig, force, t1, t2, t3, t4, t5)
    e0, e1, e2, e3, e4, e5 = t1, a1, t3, a3, t5, a5
    t1, t2 = y1 + hh * e1, y2 + hh * e2
    t3, t4, t5 = y3 + hh * e3, y4 + hh * e4, y5 + hh * e5
    a1, a3, a5, exact_m = _accelerations(trig, force, t1, t2, t3, t4, t5)
    m0, m1, m2, m3, m4, m5 = t1, a1, t3, a3, t5, a5
    t1, t2 = y1 + TAU * m1, y2 + TAU * m2
    t3, t4, t5 = y3 + TAU * m3, y4 + TAU * m4, y5 + TAU * m5
    m0, m1, m2, m3, m4, m5 = m0 + e0, m1 + e1, m2 + e2, m3 + e3, m4 + e4, m5 + e5
    a1, a3, a5, exact_k = _accelerations(trig, force, t1, t2, t3, t4, t5)
    e0, e1, e2, e3, e4, e5 = t1, a1, t3, a3, t5, a5
    return (
        y0 + h6 * (d0 + e0 + 2.0 * m0),
        y1 + h6 * (d1 + e1 + 2.0 * m1),
        y2 + h6 * (d2 + e2 + 2.0 * m2),
        y3 + h6 * (d3 + e3 + 2.0 * m3),
        y4 + h6 * (d4 + e4 + 2.0 * m4),
        y5 + h6 * (d5 + e5 + 2.0 * m5),
        exact_d & exact_e & exact_m & exact_k,
    )


@njit(cache=True)
def _inside(y0: float, y2: float, y4: float) -> bool:
    """Whether the state is within the limits; False for a non-finite state.

    Written as "inside" so that a non-finite state (an overflowing force) fails
    instead of balancing forever: every comparison with NaN is false.
    """
    return (
        -X_LIMIT <= y0 <= X_LIMIT
        and -ANGLE_LIMIT <= y2 <= ANGLE_LIMIT
        and -ANGLE_LIMIT <= y4 <= ANGLE_LIMIT
    )


@njit(cache=True)
def step_scalars(force: float, y0: float, y1: float, y2: float, y3: float, y4: float, y5: float):
    """One 0.02 s control step on scalars: the new state and whether it has failed."""
    for _ in range(SUBSTEPS):
        y0, y1, y2, y3, y4, y5, _exact = _rk4(_scalar_sincos, force, y0, y1, y2, y3, y4, y5)
    return y0, y1, y2, y3, y4, y5, not _inside(y0, y2, y4)


@njit(cache=True)
def control_step(force: float, y: np.ndarray) -> bool:
    """One 0.02 s control step (two RK4 steps) in place; True if the state has failed.

    A non-finite state fails.
    """
    y[0], y[1], y[2], y[3], y[4], y[5], failed = step_scalars(
        force, y[0], y[1], y[2], y[3], y[4], y[5]
    )
    return failed


@njit(cache=True, inline="always", error_model="numpy")
def _dot(t0, t1, t2, t3, t4, t5, y0, y1, y2, y3, y4, y5):
    """s_n . theta, summed left to right."""
    a = 0.0
    a += t0 * (y0 / STATE_SCALE_ARRAY[0])
    a += t1 * (y1 / STATE_SCALE_ARRAY[1])
    a += t2 * (y2 / STATE_SCALE_ARRAY[2])
    a += t3 * (y3 / STATE_SCALE_ARRAY[3])
    a += t4 * (y4 / STATE_SCALE_ARRAY[4])
    a += t5 * (y5 / STATE_SCALE_ARRAY[5])
    return a


@njit(cache=True)
def policy_output_scalars(
    theta: np.ndarray, y0: float, y1: float, y2: float, y3: float, y4: float, y5: float
) -> float:
    """``policy_output`` of the state given as six scalars."""
    t = theta
    return _dot(t[0], t[1], t[2], t[3], t[4], t[5], y0, y1, y2, y3, y4, y5)


@njit(cache=True)
def policy_output(theta: np.ndarray, y: np.ndarray) -> float:
    """a = s_n . theta for the normalised state of ``y``, summed left to right."""
    return policy_output_scalars(theta, y[0], y[1], y[2], y[3], y[4], y[5])


@njit(cache=True, inline="always")
def force_of(a: float) -> float:
    """The force in newtons for policy output ``a``."""
    return (a - FORCE_OFFSET) * FORCE_SCALE


@njit(cache=True)
def episode_steps(theta: np.ndarray, start: np.ndarray, max_steps: int) -> int:
    """The length of one episode of linear policy ``theta`` from ``start``, unchecked.

    The compiled core of ``episode_length`` (which checks its arguments); ``start``
    is a (6,) float64 array, e.g. ``START_ARRAY``.
    """
    y0, y1, y2, y3, y4, y5 = start[0], start[1], start[2], start[3], start[4], start[5]
    return _continue_episode(theta, y0, y1, y2, y3, y4, y5, 0, max_steps)


@njit(cache=True)
def _continue_episode(theta, y0, y1, y2, y3, y4, y5, done: int, max_steps: int) -> int:
    """The length of an episode that is at state y after ``done`` steps."""
    for t in range(done + 1, max_steps + 1):
        force = force_of(policy_output_scalars(theta, y0, y1, y2, y3, y4, y5))
        y0, y1, y2, y3, y4, y5, failed = step_scalars(force, y0, y1, y2, y3, y4, y5)
        if failed:
            return t
    return max_steps


@njit(cache=True)
def _rollout_batch(thetas: np.ndarray, start: np.ndarray, max_steps: int) -> np.ndarray:
    out = np.empty(thetas.shape[0], dtype=np.int64)
    for k in range(thetas.shape[0]):
        out[k] = episode_steps(thetas[k], start, max_steps)
    return out


@njit(cache=True, error_model="numpy")
def _linear_forces(n: int, thetas_t: np.ndarray, y: np.ndarray, force: np.ndarray) -> None:
    """The force of each lane j < n's linear policy ``thetas_t[:, j]`` at state ``y[:, j]``."""
    t = thetas_t
    for j in range(n):
        a = _dot(
            t[0, j], t[1, j], t[2, j], t[3, j], t[4, j], t[5, j],
            y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j],
        )  # fmt: skip
        force[j] = force_of(a)


@njit(cache=True, error_model="numpy")
def _rk4_lanes(n: int, force, src, dst, exact) -> None:
    """One RK4 step of lanes 0..n-1 from ``src`` (6, n) to ``dst``, with the branch-free ``sincos``.

    LLVM vectorises this loop, 4 lanes wide with AVX2. ``src`` and ``dst`` must be
    different arrays: a loop that reads and writes one array fails LLVM's run-time
    overlap check and runs scalar. Lane j's ``exact`` is cleared where it met an angle
    outside the branch-free range.
    """
    for j in range(n):
        z0, z1, z2, z3, z4, z5, ok = _rk4(
            sincos, force[j], src[0, j], src[1, j], src[2, j], src[3, j], src[4, j], src[5, j]
        )
        dst[0, j] = z0
        dst[1, j] = z1
        dst[2, j] = z2
        dst[3, j] = z3
        dst[4, j] = z4
        dst[5, j] = z5
        exact[j] = exact[j] & ok


@njit(cache=True)
def step_lanes(n: int, force, y, w, z, exact) -> None:
    """One control step of lanes 0..n-1 under ``force``: ``y`` (6, n) to ``z``; ``w`` is scratch.

    Exactly ``step_scalars`` for every lane. Each RK4 step is its own vectorised loop (a
    loop holding both has more table loads than LLVM's dependence analysis accepts), and
    a lane whose step met an angle outside the branch-free range is redone by
    ``step_scalars``, whose ``sin_cos`` transcribes glibc's other paths there.
    The loops run on to ``padded_lanes(n)``: the lanes past n hold finished episodes'
    states, whose results nobody reads.
    """
    width = padded_lanes(n, y.shape[1])
    exact[:width] = True
    src = y
    for sub in range(SUBSTEPS):
        dst = w if (SUBSTEPS - sub) % 2 == 0 else z  # the last step lands in z
        _rk4_lanes(width, force, src, dst, exact)
        src = dst
    for j in range(n):
        if not exact[j]:
            r = step_scalars(force[j], y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j])
            z[0, j], z[1, j], z[2, j], z[3, j], z[4, j], z[5, j] = r[:6]


#: Lanes per vector (AVX2: 4 doubles); lane arrays are allocated in whole vectors.
LANE_WIDTH = 4


@njit(cache=True)
def padded_lanes(n: int, capacity: int) -> int:
    """n rounded up to whole vectors, at most ``capacity``: the lanes a loop runs on.

    The last few episodes of a batch would otherwise run in the loop's scalar
    remainder, which is slower than one vector.
    """
    return min(capacity, (n + LANE_WIDTH - 1) // LANE_WIDTH * LANE_WIDTH)


#: Running episodes at which lanes stop paying: a step of a few lanes costs more than
#: the scalar steps of those lanes, so the last ones finish one at a time.
SCALAR_TAIL = 2


@njit(cache=True)
def lane_failed(z: np.ndarray, j: int) -> bool:
    """Whether lane j's new state ``z[:, j]`` has failed (``step_scalars``' test)."""
    return not _inside(z[0, j], z[2, j], z[4, j])


@njit(cache=True)
def _rollout_lanes(thetas: np.ndarray, start: np.ndarray, max_steps: int) -> np.ndarray:
    """``_rollout_batch`` with all episodes advanced together, a vectorised step at a time.

    Lanes hold the running episodes; a finished one leaves, and the rest close up, so
    the loops stay dense; the last ``SCALAR_TAIL`` finish one at a time. Every episode
    is exactly ``episode_steps``'.
    """
    n = thetas.shape[0]
    out = np.empty(n, dtype=np.int64)
    ids = np.arange(n)
    width = padded_lanes(n, n + LANE_WIDTH)
    thetas_t = np.zeros((N_STATE, width))
    thetas_t[:, :n] = thetas.T
    y = np.empty((N_STATE, width))
    for i in range(N_STATE):
        y[i, :] = start[i]
    w = np.empty((N_STATE, width))
    z = np.empty((N_STATE, width))
    force = np.zeros(width)
    exact = np.empty(width, dtype=np.bool_)
    t = 0
    while n > SCALAR_TAIL:
        t += 1
        _linear_forces(padded_lanes(n, width), thetas_t, y, force)
        step_lanes(n, force, y, w, z, exact)
        kept = 0
        for j in range(n):
            if t == max_steps or lane_failed(z, j):
                out[ids[j]] = t
                continue
            ids[kept] = ids[j]
            for i in range(N_STATE):
                y[i, kept] = z[i, j]
                thetas_t[i, kept] = thetas_t[i, j]
            kept += 1
        n = kept
    for j in range(n):
        theta = thetas[ids[j]]
        out[ids[j]] = _continue_episode(theta, *_lane_state(y, j), t, max_steps)
    return out


@njit(cache=True)
def _lane_state(y: np.ndarray, j: int):
    return y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j]


@njit(cache=True)
def _trajectory(theta: np.ndarray, start: np.ndarray, max_steps: int) -> np.ndarray:
    states = np.empty((max_steps + 1, N_STATE))
    y = start.copy()
    states[0] = y
    for t in range(1, max_steps + 1):
        failed = control_step(force_of(policy_output(theta, y)), y)
        states[t] = y
        if failed:
            return states[: t + 1]
    return states


@njit(cache=True)
def _stochastic_batch(
    thetas: np.ndarray, sigmas: np.ndarray, noise: np.ndarray, start: np.ndarray, max_steps: int
):
    n_episodes = noise.shape[0]
    lengths = np.empty(n_episodes, dtype=np.int64)
    grads = np.zeros((n_episodes, N_STATE + 1))
    y = np.empty(N_STATE)
    for e in range(n_episodes):
        theta = thetas[e]
        sigma = sigmas[e]
        for i in range(N_STATE):
            y[i] = start[i]
        length = max_steps
        for t in range(max_steps):
            eps = noise[e, t]
            # grad log N(a; s_n.theta, sigma) with a - s_n.theta = sigma * eps
            for i in range(N_STATE):
                grads[e, i] += eps / sigma * (y[i] / STATE_SCALE_ARRAY[i])
            grads[e, N_STATE] += (eps * eps - 1.0) / sigma
            a = policy_output(theta, y) + sigma * eps
            if control_step(force_of(a), y):
                length = t + 1
                break
        lengths[e] = length
    return lengths, grads


def _start(start: np.ndarray | None) -> np.ndarray:
    if start is None:
        return START_ARRAY
    s = np.ascontiguousarray(start, dtype=np.float64)
    if s.shape != (N_STATE,):
        raise ValueError(f"start must have shape ({N_STATE},), got {s.shape}")
    return s


def _check_steps(max_steps: int) -> int:
    if not 1 <= int(max_steps) <= 100_000_000:
        raise ValueError("max_steps must be from 1 to 1e8")
    return int(max_steps)


def rollout_linear(
    thetas: np.ndarray,
    max_steps: int = MAX_STEPS,
    start: np.ndarray | None = None,
    *,
    vectorised: bool = True,
) -> np.ndarray:
    """Episode lengths (N,) of the N linear policies ``thetas`` (N, 6), one episode each.

    ``vectorised=False`` runs the episodes one at a time with the scalar kernel: the same
    lengths, more slowly (the benchmarks' baseline).
    """
    t = np.ascontiguousarray(thetas, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != N_STATE:
        raise ValueError(f"thetas must have shape (N, {N_STATE}), got {t.shape}")
    kernel = _rollout_lanes if vectorised else _rollout_batch
    return kernel(t, _start(start), _check_steps(max_steps))


def episode_length(
    theta: np.ndarray, max_steps: int = MAX_STEPS, start: np.ndarray | None = None
) -> int:
    """The fitness T of one linear policy: steps balanced, at most ``max_steps``."""
    return int(rollout_linear(np.reshape(theta, (1, N_STATE)), max_steps, start)[0])


def trajectory(
    theta: np.ndarray, max_steps: int = MAX_STEPS, start: np.ndarray | None = None
) -> np.ndarray:
    """States (T+1, 6) of one episode, the start state first and the failing state last."""
    t = np.ascontiguousarray(theta, dtype=np.float64)
    if t.shape != (N_STATE,):
        raise ValueError(f"theta must have shape ({N_STATE},), got {t.shape}")
    return _trajectory(t, _start(start), _check_steps(max_steps))


def stochastic_episodes(
    theta: np.ndarray,
    sigma: float,
    noise: np.ndarray,
    max_steps: int = MAX_STEPS,
    start: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Episodes of the Gaussian policy a ~ N(s_n . theta, sigma), one per row of ``noise``.

    ``noise`` is (E, max_steps) standard normals: step t of episode e takes
    ``a = s_n . theta + sigma * noise[e, t]``. Returns the lengths (E,) and, per
    episode, the sum over its steps of grad log pi with respect to (theta, sigma),
    an (E, 7) array.
    """
    t = np.ascontiguousarray(theta, dtype=np.float64)
    if t.shape != (N_STATE,):
        raise ValueError(f"theta must have shape ({N_STATE},), got {t.shape}")
    z = np.asarray(noise)
    rows = z.shape[0] if z.ndim == 2 else 0
    return stochastic_rollouts(np.tile(t, (rows, 1)), np.full(rows, sigma), noise, max_steps, start)


def stochastic_rollouts(
    thetas: np.ndarray,
    sigmas: np.ndarray,
    noise: np.ndarray,
    max_steps: int = MAX_STEPS,
    start: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``stochastic_episodes`` with a policy (theta, sigma) per episode: (E, 6) and (E,)."""
    t = np.ascontiguousarray(thetas, dtype=np.float64)
    s = np.ascontiguousarray(sigmas, dtype=np.float64)
    steps = _check_steps(max_steps)
    z = np.ascontiguousarray(noise, dtype=np.float64)
    if z.ndim != 2 or z.shape[1] < steps:
        raise ValueError(f"noise must have shape (E, >= {steps}), got {z.shape}")
    if t.shape != (z.shape[0], N_STATE) or s.shape != (z.shape[0],):
        raise ValueError(f"thetas must be (E, {N_STATE}) and sigmas (E,) for E = {z.shape[0]}")
    if not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError("sigma must be a finite number > 0")
    return _stochastic_batch(t, s, z, _start(start), steps)


def normalise(state: np.ndarray) -> np.ndarray:
    """The policy input s_n of a state (or of states, along the last axis)."""
    return np.asarray(state, dtype=np.float64) / STATE_SCALE_ARRAY


def kernels_ready() -> bool:
    """Whether a rollout kernel is compiled (or loaded) in this process already."""
    return bool(getattr(_rollout_lanes, "signatures", True))


#: How the kernels run a run's episodes, as ``kernel_identity`` names them.
VECTORISED = f"vectorised, {LANE_WIDTH} lanes"
SCALAR = "scalar"


def kernel_identity(*paths: str) -> dict[str, Any]:
    """summary.json's record of the double pole: the simulator's definition and its paths.

    ``paths`` are ``VECTORISED`` and/or ``SCALAR``, the kernels a command runs. Both
    compute the same episodes, so the paths say what ran, not what the numbers
    depend on; ``KERNEL`` does that.
    """
    if not paths or not set(paths) <= {VECTORISED, SCALAR}:
        raise ValueError(f"paths must be VECTORISED and/or SCALAR, got {paths!r}")
    return {"simulator": KERNEL, "paths": list(paths)}


# Kept while bench/bench_paper.py reads this name; it moves to START_ARRAY.
