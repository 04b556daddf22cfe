"""Tabular Q-learning with epsilon-greedy exploration, optionally on a potential-shaped reward.

The learner interacts with a finite MDP ``(P, R, gamma)`` in one continuing stream
(no episodes, no resets), starting in a given state. At step t it is in s_t:

- action: with probability ``epsilon`` a uniformly random action, otherwise the
  greedy action argmax_a Q'(s_t, a) (ties to the lowest index);
- s_{t+1} ~ P(.|s_t, a_t); the reward it observes is the mean reward R(s_t, a_t)
  plus the potential-based shaping term of the observed transition,
  ``r'_t = R(s_t, a_t) + gamma * Phi(s_{t+1}) - Phi(s_t)`` (Phi = 0: no shaping);
- update: ``Q'(s,a) += alpha * (r'_t + gamma * max_b Q'(s_{t+1}, b) - Q'(s,a))`` with the
  polynomial step size ``alpha = 1 / N(s,a)^omega``, N(s,a) counting this visit, so the
  first visit takes alpha = 1. For omega in (1/2, 1] the steps satisfy Robbins-Monro
  (sum alpha = inf, sum alpha^2 < inf), so Q' converges; omega < 1 avoids the
  convergence time exponential in 1/(1-gamma) of alpha = 1/N (Even-Dar & Mansour 2003).

Only the reward the learner sees is shaped. Its estimate in M's terms is
``Q_M(s, a) = Q'(s, a) + Phi(s)``, which is what the metrics measure. (With Q'_0 = 0
this learner is exactly Q-learning on M started from Q_0(s, a) = Phi(s), Wiewiora 2003;
the tests check it.)

Metrics against the true MDP, at the requested checkpoints t (steps done):
``||V* - V_t||_inf`` with V_t(s) = max_a Q_M(s, a), ``||Q* - Q_t||_inf`` and
PolicyDiff(t) = #{s : greedy action of Q_t at s is not an optimal action of M}.
Also, at step resolution, the first step at which the greedy policy is optimal and
the step from which it stays optimal to the end of the run.

Randomness: three uniforms per step from a numpy Generator, drawn in chunks, so a
caller can feed the same stream to several learners (common random numbers). The
action rules and the inverse-CDF draw of the next state are CE-OPO's
(``orlcli.algos.primitives``). The chunk loop takes the true ``Model``, one
``Learner``'s arrays and its ``Checkpoints``, and threads the learner's scalars
through chunks as a ``LearnerState`` value. It is compiled with numba when numba is
installed; the pure-Python loop computes the same numbers, only slower.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from orlcli.algos.primitives import epsilon_greedy, greedy_action, sample_next, sampling_cdf

#: Steps per chunk of pre-drawn uniforms (3 per step): bounds memory for long runs.
CHUNK_STEPS = 1 << 16


class Model(NamedTuple):
    """The true MDP as the loop reads it, and what the metrics compare with."""

    cdf: np.ndarray  # sampling_cdf(P)
    R: np.ndarray  # S x A mean rewards
    gamma: float
    q_star: np.ndarray  # M's Q*
    v_star: np.ndarray  # M's V*
    optimal: np.ndarray  # S x A: is a an optimal action of M at s


class Learner(NamedTuple):
    """One learner's arrays, updated in place: its potential, Q', visit counts, wrong states."""

    phi: np.ndarray  # potential per state
    Q: np.ndarray  # Q' (S x A), in the learner's terms
    N: np.ndarray  # visits N(s, a) (int64)
    wrong: np.ndarray  # is the greedy action at s not optimal in M (bool, S)


class Checkpoints(NamedTuple):
    """The checkpoint steps and the metrics recorded at them."""

    steps: np.ndarray
    v_error: np.ndarray
    q_error: np.ndarray
    policy_diff: np.ndarray


class LearnerState(NamedTuple):
    """A learner's scalars between chunks."""

    t: int  # steps done
    state: int  # s_t
    recorded: int  # checkpoints done
    n_wrong: int  # states whose greedy action is not optimal
    first_optimal: int  # first t whose greedy policy was optimal (-1: none yet)
    last_wrong: int  # last t whose greedy policy was not optimal (-1: never)


def run_chunk(
    uniforms: np.ndarray,
    epsilon: float,
    omega: float,
    model: Model,
    learner: Learner,
    checkpoints: Checkpoints,
    state: LearnerState,
) -> LearnerState:
    """Advance one learner by ``len(uniforms)`` steps, in place; return its new scalars.

    The pure-Python loop: ``kernel()`` is this function compiled by numba.
    """
    # Arrays are taken out of their groups once, not read as fields at every step (compiled,
    # each such read counts a reference to the array); the scalars come out of ``state`` in
    # the order the return puts them back.
    cdf, R, gamma, qstar, vstar, optimal = model
    phi, Q, N, wrong = learner
    steps, v_error, q_error, policy_diff = checkpoints
    t, s, ck, n_wrong, first_ok, last_wrong = state
    S, A = Q.shape
    n_ck = steps.shape[0]
    for i in range(uniforms.shape[0]):
        a = epsilon_greedy(Q, s, epsilon, uniforms[i, 0], uniforms[i, 1])
        nxt = sample_next(cdf, s, a, uniforms[i, 2])
        reward = R[s, a] + gamma * phi[nxt] - phi[s]
        future = Q[nxt, greedy_action(Q, nxt)]
        N[s, a] += 1
        alpha = 1.0 / N[s, a] ** omega
        Q[s, a] += alpha * (reward + gamma * future - Q[s, a])
        # only the greedy action at s can have changed
        now_wrong = not optimal[s, greedy_action(Q, s)]
        if now_wrong != wrong[s]:
            n_wrong += 1 if now_wrong else -1
            wrong[s] = now_wrong
        s = nxt
        t += 1
        if n_wrong > 0:
            last_wrong = t
        elif first_ok < 0:
            first_ok = t
        while ck < n_ck and steps[ck] == t:
            ve = 0.0
            qe = 0.0
            for x in range(S):
                vmax = Q[x, 0]
                for b in range(A):
                    if Q[x, b] > vmax:
                        vmax = Q[x, b]
                    d = abs(qstar[x, b] - (Q[x, b] + phi[x]))
                    if d > qe:
                        qe = d
                d = abs(vstar[x] - (vmax + phi[x]))
                if d > ve:
                    ve = d
            v_error[ck] = ve
            q_error[ck] = qe
            policy_diff[ck] = n_wrong
            ck += 1
    return LearnerState(t, s, ck, n_wrong, first_ok, last_wrong)


def compile_kernel() -> Callable[..., LearnerState]:
    """``run_chunk`` compiled by numba, or ``run_chunk`` itself when numba is not installed."""
    try:
        import numba
    except ImportError:  # numba is optional: same numbers, pure Python speed
        return run_chunk
    return numba.njit(cache=True, nogil=True)(run_chunk)


_KERNEL: Callable[..., LearnerState] | None = None


def kernel(use_numba: bool = True) -> Callable[..., LearnerState]:
    """The chunk loop: numba-compiled (once per process) when available and asked for."""
    global _KERNEL
    if not use_numba:
        return run_chunk
    if _KERNEL is None:
        _KERNEL = compile_kernel()
    return _KERNEL


@dataclass(frozen=True)
class LearnerSpec:
    """One Q-learner: its shaping potential and initial Q' (both in the learner's terms)."""

    phi: np.ndarray  # potential per state (zeros: the unshaped learner)
    q0: np.ndarray | None = None  # initial Q' (S x A); None means zeros


@dataclass(frozen=True)
class QLearningRun:
    """One learner's trace over one run."""

    v_error: np.ndarray  # ||V* - V_t||_inf at each checkpoint (M's terms)
    q_error: np.ndarray  # ||Q* - Q_t||_inf at each checkpoint (M's terms)
    policy_diff: np.ndarray  # PolicyDiff(t) at each checkpoint
    first_optimal_step: int | None  # first t whose greedy policy is optimal; None if never
    settled_step: int | None  # t from which the greedy policy stays optimal; None if not at the end
    q_final: np.ndarray  # final Q in M's terms (Q' + Phi)


def q_learning(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    learners: list[LearnerSpec],
    steps: int,
    checkpoints: np.ndarray,
    rng: np.random.Generator,
    qstar: np.ndarray,
    optimal: np.ndarray,
    epsilon: float = 0.15,
    omega: float = 0.6,
    start_state: int = 0,
    use_numba: bool = True,
) -> list[QLearningRun]:
    """Run several Q-learners on one shared random stream (same seed for all).

    ``checkpoints`` are increasing step counts in 1..steps at which the metrics are
    recorded; ``qstar`` is M's Q* and ``optimal[s, a]`` marks M's optimal actions.
    Every learner consumes the same uniforms, so differences between them come from
    the reward they see, not from luck.
    """
    S, A = R.shape
    checkpoints = np.asarray(checkpoints, dtype=np.int64)
    if checkpoints.size and (
        np.any(np.diff(checkpoints) <= 0) or checkpoints[0] < 1 or checkpoints[-1] > steps
    ):
        raise ValueError("checkpoints must be strictly increasing step counts in 1..steps")
    model = Model(sampling_cdf(P), R, float(gamma), qstar, qstar.max(axis=1), optimal)
    run = kernel(use_numba)
    n_ck = len(checkpoints)
    runs: list[tuple[Learner, Checkpoints]] = []
    states: list[LearnerState] = []
    for spec in learners:
        Q = np.zeros((S, A)) if spec.q0 is None else np.array(spec.q0, dtype=float)
        wrong = ~optimal[np.arange(S), np.argmax(Q, axis=1)]
        n_wrong = int(wrong.sum())
        learner = Learner(
            np.ascontiguousarray(spec.phi, dtype=float), Q, np.zeros((S, A), dtype=np.int64), wrong
        )
        trace = Checkpoints(checkpoints, np.zeros(n_ck), np.zeros(n_ck), np.zeros(n_ck, np.int64))
        state = LearnerState(
            0, int(start_state), 0, n_wrong, -1 if n_wrong else 0, 0 if n_wrong else -1
        )
        runs.append((learner, trace))
        states.append(state)
    done = 0
    while done < steps:
        size = min(CHUNK_STEPS, steps - done)
        uniforms = rng.random((size, 3))
        for i, (learner, trace) in enumerate(runs):
            states[i] = run(
                uniforms, float(epsilon), float(omega), model, learner, trace, states[i]
            )
        done += size
    out = []
    for (learner, trace), state in zip(runs, states, strict=True):
        out.append(
            QLearningRun(
                v_error=trace.v_error,
                q_error=trace.q_error,
                policy_diff=trace.policy_diff,
                first_optimal_step=None if state.first_optimal < 0 else state.first_optimal,
                settled_step=None if state.n_wrong > 0 else state.last_wrong + 1,
                q_final=learner.Q + learner.phi[:, None],
            )
        )
    return out
