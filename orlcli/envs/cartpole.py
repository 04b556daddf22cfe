"""A compiled, batched CartPole-v1 that reproduces gymnasium's episodes exactly; its start states.

## Description
The cart-pole of Barto, Sutton and Anderson (1983) as gymnasium's ``CartPole-v1``
implements it (``gymnasium/envs/classic_control/cartpole.py``): a pole hinged on a
cart that moves on a frictionless track; the agent pushes the cart left or right.

## Action Space
0 pushes the cart left with 10 N, 1 pushes it right with 10 N.

## Observation Space
| Num | Observation           | terminates outside |
|-----|-----------------------|--------------------|
| 0   | cart position x       | (-2.4, 2.4)        |
| 1   | cart velocity         |                    |
| 2   | pole angle theta      | +-12 degrees       |
| 3   | pole angular velocity |                    |

As in gymnasium, the state is float64 and the policy sees it rounded to float32.

## Transitions
Explicit Euler with tau = 0.02 s, gravity 9.8, cart 1.0 kg, pole 0.1 kg, half-length
0.5 m; every operation in gymnasium's order, so each step is bit-identical to
``CartPoleEnv.step`` (a test compares trajectories step for step).

## Rewards
+1 for every step, including the terminating one: an episode's return is its length.

## Starting State
Each component uniform in (-0.05, 0.05), drawn with gymnasium's own
``gymnasium.utils.seeding.np_random(seed)``, the generator ``env.reset(seed=seed)``
uses, so ``reset_states([s])[0]`` is the state behind ``env.reset(seed=s)``.

## Episode End
Termination when x or theta leaves its range (checked on the float64 state after
the step); truncation after ``max_steps`` = 500 steps, the ``max_episode_steps`` of
the ``CartPole-v1`` registration. The length of an episode is the number of steps
taken, at most 500.

## Policies
The kernels here run the 4-5-1 tanh network of ``orlcli.policies.mlp`` (parameter
order documented in ``orlcli.policies.layout``), evaluated in float64. One call
evaluates a whole population: an (N, P) array of parameter vectors, one episode
each (``rollout_mlp``), or one network from N starts (``rollout_policy``). numba
does no bounds checks, so the Python wrappers check every shape first.

>>> import numpy as np
>>> lengths = rollout_mlp(np.zeros((2, 25)), False, reset_states([1, 2]), 500)
>>> lengths.shape
(2,)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from orlcli.policies.layout import HIDDEN as _HIDDEN
from orlcli.policies.layout import INPUTS as _INPUTS
from orlcli.policies.layout import n_params

GRAVITY = 9.8
MASSCART = 1.0
MASSPOLE = 0.1
TOTAL_MASS = MASSPOLE + MASSCART
LENGTH = 0.5  # half the pole's length
POLEMASS_LENGTH = MASSPOLE * LENGTH
FORCE_MAG = 10.0
TAU = 0.02
THETA_THRESHOLD = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
#: Truncation of CartPole-v1 (its registration's ``max_episode_steps``).
MAX_STEPS = 500
#: Gymnasium's default reset bounds.
RESET_LOW, RESET_HIGH = -0.05, 0.05


@njit(cache=True)
def step(x: float, x_dot: float, theta: float, theta_dot: float, action: int):
    """One step of gymnasium's CartPole dynamics: (x, x_dot, theta, theta_dot, terminated)."""
    force = FORCE_MAG if action == 1 else -FORCE_MAG
    costheta = np.cos(theta)
    sintheta = np.sin(theta)
    # Same expression trees as gymnasium (left to right), so rounding is identical.
    temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / TOTAL_MASS)
    )
    xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    x = x + TAU * x_dot
    x_dot = x_dot + TAU * xacc
    theta = theta + TAU * theta_dot
    theta_dot = theta_dot + TAU * thetaacc
    terminated = (
        x < -X_THRESHOLD or x > X_THRESHOLD or theta < -THETA_THRESHOLD or theta > THETA_THRESHOLD
    )
    return x, x_dot, theta, theta_dot, terminated


@njit(cache=True)
def mlp_output(params: np.ndarray, bias: bool, obs: np.ndarray) -> float:
    """The network's output for one float32 observation, in float64 (order of ``policies.mlp``)."""
    w2_start = _HIDDEN * _INPUTS + (_HIDDEN if bias else 0)
    out = 0.0
    for j in range(_HIDDEN):
        a = 0.0
        for k in range(_INPUTS):
            a += params[j * _INPUTS + k] * np.float64(obs[k])
        if bias:
            a += params[_HIDDEN * _INPUTS + j]
        out += params[w2_start + j] * np.tanh(a)
    if bias:
        out += params[w2_start + _HIDDEN]
    return out


@njit(cache=True)
def _episode(params, bias, start, max_steps, trace_states, trace_act, record):
    x, x_dot, theta, theta_dot = start[0], start[1], start[2], start[3]
    obs = np.empty(4, dtype=np.float32)
    t = 0
    while t < max_steps:
        if record:
            trace_states[t, 0] = x
            trace_states[t, 1] = x_dot
            trace_states[t, 2] = theta
            trace_states[t, 3] = theta_dot
        # The policy sees what gymnasium returns: the float64 state rounded to float32.
        obs[0] = np.float32(x)
        obs[1] = np.float32(x_dot)
        obs[2] = np.float32(theta)
        obs[3] = np.float32(theta_dot)
        action = 1 if mlp_output(params, bias, obs) > 0.0 else 0
        if record:
            trace_act[t] = action
        x, x_dot, theta, theta_dot, terminated = step(x, x_dot, theta, theta_dot, action)
        t += 1
        if terminated:
            break
    if record:
        trace_states[t, 0] = x
        trace_states[t, 1] = x_dot
        trace_states[t, 2] = theta
        trace_states[t, 3] = theta_dot
    return t


@njit(cache=True)
def _rollout_batch(params, bias, starts, max_steps):
    # Network i from start i; a single network (one row) from every start, without copies.
    n = starts.shape[0]
    shared = params.shape[0] == 1
    lengths = np.empty(n, dtype=np.int64)
    no_states = np.empty((1, 4))
    no_actions = np.empty(1, dtype=np.int64)
    for i in range(n):
        network = params[0] if shared else params[i]
        lengths[i] = _episode(network, bias, starts[i], max_steps, no_states, no_actions, False)
    return lengths


def _check_steps(max_steps: int) -> int:
    if isinstance(max_steps, bool) or int(max_steps) != max_steps or max_steps < 0:
        raise ValueError(f"max_steps must be an integer >= 0, got {max_steps!r}")
    return int(max_steps)


def _check_params(params: np.ndarray, bias: bool, ndim: int) -> np.ndarray:
    # numba reads past the rows of a too-short parameter vector without complaint.
    params = np.ascontiguousarray(params, dtype=np.float64)
    p = n_params(bool(bias))
    if params.ndim != ndim or params.shape[-1] != p:
        wanted = f"(N, {p})" if ndim == 2 else f"({p},)"
        raise ValueError(f"params must be {wanted} with bias={bool(bias)}, got {params.shape}")
    return params


def _check_starts(starts: np.ndarray, n: int | None) -> np.ndarray:
    starts = np.ascontiguousarray(starts, dtype=np.float64)
    if starts.ndim != 2 or starts.shape[1] != 4 or (n is not None and starts.shape[0] != n):
        wanted = "(N, 4)" if n is None else f"({n}, 4)"
        raise ValueError(f"starts must be {wanted}, got {starts.shape}")
    return starts


def rollout_mlp(
    params: np.ndarray, bias: bool, starts: np.ndarray, max_steps: int = MAX_STEPS
) -> np.ndarray:
    """Episode lengths of N networks, network i from start state i: one compiled call.

    ``params`` is (N, 31) with bias or (N, 25) without, ``starts`` is (N, 4) float64
    (from ``reset_states``); other shapes raise ``ValueError``.
    """
    params = _check_params(params, bias, 2)
    starts = _check_starts(starts, params.shape[0])
    return _rollout_batch(params, bool(bias), starts, _check_steps(max_steps))


def rollout_policy(
    vector: np.ndarray, bias: bool, starts: np.ndarray, max_steps: int = MAX_STEPS
) -> np.ndarray:
    """Episode lengths of ONE network (a (31,) or (25,) vector) from each of N starts.

    The same as ``rollout_mlp`` on the vector repeated N times, without the N copies.
    """
    vector = _check_params(vector, bias, 1)
    starts = _check_starts(starts, None)
    return _rollout_batch(vector[np.newaxis], bool(bias), starts, _check_steps(max_steps))


def trace_mlp(
    params: np.ndarray, bias: bool, start: np.ndarray, max_steps: int = MAX_STEPS
) -> tuple[np.ndarray, np.ndarray]:
    """One episode: its float64 states (length+1 rows, the start included) and its actions.

    The observations gymnasium returns are ``states.astype(np.float32)``.
    """
    p = _check_params(params, bias, 1)
    s = np.ascontiguousarray(start, dtype=np.float64)
    if s.shape != (4,):
        raise ValueError(f"start must be (4,), got {s.shape}")
    max_steps = _check_steps(max_steps)
    states = np.zeros((max_steps + 1, 4))
    act = np.zeros(max_steps, dtype=np.int64)
    t = _episode(p, bool(bias), s, max_steps, states, act, True)
    return states[: t + 1].copy(), act[:t].copy()


def reset_states(seeds: Sequence[int]) -> np.ndarray:
    """The start states ``CartPole-v1`` draws on ``reset(seed=s)``, one row per seed (float64)."""
    from gymnasium.utils import seeding

    out = np.empty((len(seeds), 4), dtype=np.float64)
    for i, seed in enumerate(seeds):
        rng, _ = seeding.np_random(int(seed))
        out[i] = rng.uniform(low=RESET_LOW, high=RESET_HIGH, size=(4,))
    return out


def kernels_ready() -> bool:
    """Whether the batch kernel is compiled (or loaded) in this process already."""
    return bool(getattr(_rollout_batch, "signatures", True))
