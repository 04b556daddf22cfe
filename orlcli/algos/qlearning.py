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
loop is compiled with numba when it is installed; the pure-Python loop computes the
same numbers, only slower.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Steps per chunk of pre-drawn uniforms (3 per step): bounds memory for long runs.
CHUNK_STEPS = 1 << 16


def _run_chunk(
    cum_P: np.ndarray,
    R: np.ndarray,
    phi: np.ndarray,
    gamma: float,
    epsilon: float,
    omega: float,
    optimal: np.ndarray,
    qstar: np.ndarray,
    vstar: np.ndarray,
    uniforms: np.ndarray,
    checkpoints: np.ndarray,
    Q: np.ndarray,
    N: np.ndarray,
    wrong: np.ndarray,
    counters: np.ndarray,
    v_error: np.ndarray,
    q_error: np.ndarray,
    policy_diff: np.ndarray,
) -> None:
    """Advance one learner by ``len(uniforms)`` steps, in place.

    ``counters`` = [t (steps done), state, next checkpoint index, n_wrong,
    first_optimal_step (-1: none yet), last step count with a wrong policy (-1: never)].
    Kept free of Python objects so numba compiles it in nopython mode.
    """
    S, A = Q.shape
    t = counters[0]
    s = counters[1]
    ck = counters[2]
    n_wrong = counters[3]
    first_ok = counters[4]
    last_wrong = counters[5]
    n_ck = checkpoints.shape[0]
    for i in range(uniforms.shape[0]):
        # epsilon-greedy action
        if uniforms[i, 0] < epsilon:
            a = int(uniforms[i, 1] * A)
            if a >= A:
                a = A - 1
        else:
            a = 0
            best = Q[s, 0]
            for b in range(1, A):
                if Q[s, b] > best:
                    best = Q[s, b]
                    a = b
        # transition by inverse CDF; zero-probability states are never chosen
        u = uniforms[i, 2]
        nxt = S - 1
        for j in range(S):
            if u < cum_P[s, a, j]:
                nxt = j
                break
        reward = R[s, a] + gamma * phi[nxt] - phi[s]
        future = Q[nxt, 0]
        for b in range(1, A):
            if Q[nxt, b] > future:
                future = Q[nxt, b]
        N[s, a] += 1
        alpha = 1.0 / N[s, a] ** omega
        Q[s, a] += alpha * (reward + gamma * future - Q[s, a])
        # only the greedy action at s can have changed
        g = 0
        best = Q[s, 0]
        for b in range(1, A):
            if Q[s, b] > best:
                best = Q[s, b]
                g = b
        now_wrong = not optimal[s, g]
        if now_wrong != wrong[s]:
            n_wrong += 1 if now_wrong else -1
            wrong[s] = now_wrong
        s = nxt
        t += 1
        if n_wrong > 0:
            last_wrong = t
        elif first_ok < 0:
            first_ok = t
        while ck < n_ck and checkpoints[ck] == t:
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
    counters[0] = t
    counters[1] = s
    counters[2] = ck
    counters[3] = n_wrong
    counters[4] = first_ok
    counters[5] = last_wrong


def _compiled() -> Callable[..., None]:
    try:
        import numba
    except ImportError:  # numba is optional: same numbers, pure Python speed
        return _run_chunk
    return numba.njit(cache=True, nogil=True)(_run_chunk)


_KERNEL: Callable[..., None] | None = None


def kernel(use_numba: bool = True) -> Callable[..., None]:
    """The chunk loop: numba-compiled (once per process) when available and asked for."""
    global _KERNEL
    if not use_numba:
        return _run_chunk
    if _KERNEL is None:
        _KERNEL = _compiled()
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


def sampling_cdf(P: np.ndarray) -> np.ndarray:
    """Cumulative rows of P for inverse-CDF sampling, pinned to exactly 1.

    A valid row may sum to 1 - 1e-9; an unpinned cumulative would then send a uniform
    above its total to the fall-back (last) state even when that state has probability
    zero. Pinning from each row's last positive entry on means u < 1 always stops at
    a state with positive probability.
    """
    cum = np.cumsum(P, axis=2)
    S = P.shape[2]
    last_positive = S - 1 - np.argmax(P[:, :, ::-1] > 0.0, axis=2)
    cum[np.arange(S) >= last_positive[..., None]] = 1.0
    return cum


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
    cum_P = sampling_cdf(P)
    vstar = qstar.max(axis=1)
    run = kernel(use_numba)
    states = []
    for spec in learners:
        Q = np.zeros((S, A)) if spec.q0 is None else np.array(spec.q0, dtype=float)
        greedy0 = np.argmax(Q, axis=1)
        wrong = ~optimal[np.arange(S), greedy0]
        n_wrong = int(wrong.sum())
        counters = np.array(
            [0, start_state, 0, n_wrong, -1 if n_wrong else 0, 0 if n_wrong else -1],
            dtype=np.int64,
        )
        n_ck = len(checkpoints)
        states.append(
            (
                np.ascontiguousarray(spec.phi, dtype=float),
                Q,
                np.zeros((S, A), dtype=np.int64),
                wrong,
                counters,
                np.zeros(n_ck),
                np.zeros(n_ck),
                np.zeros(n_ck, dtype=np.int64),
            )
        )
    done = 0
    while done < steps:
        size = min(CHUNK_STEPS, steps - done)
        uniforms = rng.random((size, 3))
        for phi, Q, N, wrong, counters, v_err, q_err, pdiff in states:
            run(
                cum_P,
                R,
                phi,
                float(gamma),
                float(epsilon),
                float(omega),
                optimal,
                qstar,
                vstar,
                uniforms,
                checkpoints,
                Q,
                N,
                wrong,
                counters,
                v_err,
                q_err,
                pdiff,
            )
        done += size
    out = []
    for phi, Q, _, _, counters, v_err, q_err, pdiff in states:
        first_ok = int(counters[4])
        settled = None if counters[3] > 0 else int(counters[5]) + 1
        out.append(
            QLearningRun(
                v_error=v_err,
                q_error=q_err,
                policy_diff=pdiff,
                first_optimal_step=None if first_ok < 0 else first_ok,
                settled_step=settled,
                q_final=Q + phi[:, None],
            )
        )
    return out
