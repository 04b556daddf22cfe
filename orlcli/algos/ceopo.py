"""CE-OPO: certainty-equivalence off-policy optimisation, exact at every step.

The algorithm (as the course's slides define it), for t = 1..T, starting in state 1
(index 0), no resets:

1. act epsilon-greedily with respect to Q_{t-1} in the current state s_t: with
   probability epsilon a uniformly random action, otherwise argmax_a Q_{t-1}(s_t, a)
   (ties go to the lowest action index, "left");
2. observe s_{t+1} ~ P(.|s_t, a_t) and the reward r_t of the true MDP;
3. update the counts N(s,a,s'), N(s,a), Rsum(s,a) and the smoothed model
   P^(s'|s,a) = (N(s,a,s') + alpha) / (N(s,a) + alpha*S),
   R^(s,a)    = (Rsum(s,a) + alpha) / (N(s,a) + alpha);
4. re-solve Q_t, the optimal Q of the empirical MDP (P^, R^, gamma), at this very step.

Q_0 is the solution for the count-free model (P^ uniform, R^ = 1; with alpha = 0 the
same, as the limit alpha -> 0+ of the formulas).

**The per-step solve** is Howard's policy iteration warm-started from the previous
step's policy: evaluate the policy exactly (one S x S Gaussian elimination with
partial pivoting), improve it where another action is better by more than
``IMPROVE_REL * (1 + max|Q|)``, repeat until no state improves. A step changes one
row of the model, so one evaluation per step is the usual cost. At the end Q_t is
Q^pi for a policy pi that is greedy up to that threshold, so
``||T Q_t - Q_t||_inf <= gamma * threshold`` and
``||Q_t - Q^_*||_inf <= ||T Q_t - Q_t||_inf / (1 - gamma)`` (Q^_* the empirical optimum);
the kernel also measures the actual Bellman residual ``||T Q_t - Q_t||_inf`` at every
step (rounding of the solve included) and returns its maximum over the run.

**Metrics** at each recorded time t, against the true MDP (P, R mean rewards):
``q_error = ||Q* - Q_t||_inf``; ``policy_diff = #{s : pi_t(s) not optimal}`` (pi_t is
greedy w.r.t. Q_t; with a unique optimum this is #{s : pi_t(s) != pi*(s)});
``return_loss = Q*(1,right) - Q^{pi_t}(1,right)`` with Q^{pi_t} the TRUE Q of pi_t by
exact policy evaluation on P, R. For small S every policy's value is cached (there are
only A^S policies, A = 2 actions); for larger S the last evaluated policy is kept and
compared entry by entry, so a value is reused only for the very same policy.
The kernel also checks at EVERY step whether pi_t is optimal, which gives the
settle time: the first t after which pi_t stays optimal up to T.

**Random numbers.** Uniforms are pre-drawn from a numpy ``Generator`` (PCG64 on the
run's ``SeedSequence``) in chunks of ``CHUNK_STEPS`` steps x 4 columns: column 0
decides exploration, 1 the random action, 2 the next state (inverse CDF of the
true row), 3 the reward draw (used only by the noisy (state, action) pair). Chunking
keeps memory flat and does not change the stream: PCG64 doubles come out in the
same order whatever the chunk size, so the result does not depend on it.

**The kernel.** Everything per step, recording included, runs inside one compiled
numba loop per chunk, ``_run_chunk``. Its arrays come in four named groups: the true
model (``Truth``), what the run has seen (``Counts``, with the smoothed model they
define), the solver's ``Workspace`` and the ``Recorder`` of metrics and snapshots;
its scalars (the current state, counters, the running maximum residual) are a
``LoopState`` value that each chunk takes and returns. Memory is the chunk, the
model and the recording grid, independent of T. The tests compare the kernel with a
plain-Python loop on the same stream that solves every step from scratch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from orlcli.algos.primitives import epsilon_greedy, greedy_action, sample_next, sampling_cdf
from orlcli.errors import RunError
from orlcli.mdp.finite import bellman_q, greedy, optimal_action_sets, policy_iteration
from orlcli.seeding import generator

#: Steps per chunk of pre-drawn uniforms (4 doubles per step: 2 MiB per chunk).
CHUNK_STEPS = 1 << 16
#: Uniforms consumed per step, in this column order.
U_EXPLORE, U_ACTION, U_NEXT, U_REWARD = 0, 1, 2, 3
N_UNIFORMS = 4
#: Policy iteration switches an action only if it improves Q by more than this times (1 + max|Q|).
IMPROVE_REL = 1e-12
#: Policy iteration rounds allowed per step before the kernel reports failure.
MAX_PI_ROUNDS = 1000
#: Every policy's ReturnLoss value is cached (one float per policy, indexed by the policy read
#: as a base-A number) when there are at most 2**CACHE_MAX_STATES policies (S <= 16 for A = 2).
CACHE_MAX_STATES = 16
#: A return loss in (-ROUNDING_REL * (1 + |Q*(1,right)|), 0) is rounding and reported as 0.
ROUNDING_REL = 1e-10


# ---------------------------------------------------------------------------------------------
# The kernel's argument groups (namedtuples: numba passes them as structs of arrays).


class Truth(NamedTuple):
    """The true MDP as the kernel reads it (nothing here is written)."""

    P: np.ndarray  # S x A x S transition probabilities
    cdf: np.ndarray  # sampling_cdf(P), for the next state
    R: np.ndarray  # S x A mean rewards
    gamma: float
    q_star: np.ndarray  # S x A
    optimal: np.ndarray  # S x A: is a an optimal action at s
    noisy_state: int  # the pair whose reward is 2 * Unif[0, 1) (-1: none)
    noisy_action: int


class Counts(NamedTuple):
    """What the run has seen, and the smoothed model (P^, R^) it defines."""

    N: np.ndarray  # N(s, a, s'), S x A x S
    Nsa: np.ndarray  # N(s, a)
    Rsum: np.ndarray  # sum of the rewards seen at (s, a)
    P_hat: np.ndarray
    R_hat: np.ndarray


class Workspace(NamedTuple):
    """Q_t and the policy that warm-starts the next solve, scratch, and the ReturnLoss cache."""

    Q: np.ndarray  # S x A
    policy: np.ndarray  # the solver's policy (int64, S)
    A: np.ndarray  # S x S scratch of the linear solves
    V: np.ndarray  # S scratch
    Q_pi: np.ndarray  # S x A scratch: Q of a greedy policy on the true model
    greedy: np.ndarray  # the greedy policy at a recorded time (int64, S)
    last_greedy: np.ndarray  # the last policy evaluated on the true model (no cache)
    cache: np.ndarray  # Q^pi(1, right) per policy key (NaN: not yet), or empty


class Recorder(NamedTuple):
    """Metrics at the recorded times, and the optional snapshots of Q_t and the counts."""

    times: np.ndarray
    q_error: np.ndarray
    policy_diff: np.ndarray
    return_loss: np.ndarray
    snap_times: np.ndarray
    snap_q: np.ndarray
    snap_counts: np.ndarray
    snap_reward_sums: np.ndarray


class LoopState(NamedTuple):
    """The loop's scalars between chunks."""

    state: int  # s_t
    recorded: int  # recorded times done
    snapped: int  # snapshots done
    last_bad: int  # last t whose greedy policy was not optimal (-1: none, not even Q_0)
    evaluations: int  # policy evaluations of the per-step solves
    nongreedy: int  # steps whose action was not the greedy one
    failed_at: int  # step at which policy iteration did not settle (0: none)
    max_residual: float  # max_t ||T Q_t - Q_t||_inf
    have_last: bool  # has a policy been evaluated on the true model (no-cache path)
    last_value: float  # its Q^pi(1, right)


# ---------------------------------------------------------------------------------------------
# Small pieces, shared by the kernel and by tests (njit functions are callable from Python).


@njit(cache=True)
def smoothed_row(
    N: np.ndarray,
    Nsa: np.ndarray,
    Rsum: np.ndarray,
    alpha: float,
    s: int,
    a: int,
    Phat: np.ndarray,
    Rhat: np.ndarray,
) -> None:
    """Write P^(.|s,a) and R^(s,a) from the counts (uniform and 1 for an unseen pair at alpha=0)."""
    S = N.shape[0]
    n = Nsa[s, a]
    if n == 0.0 and alpha == 0.0:
        for j in range(S):
            Phat[s, a, j] = 1.0 / S
        Rhat[s, a] = 1.0
        return
    denom = n + alpha * S
    for j in range(S):
        Phat[s, a, j] = (N[s, a, j] + alpha) / denom
    Rhat[s, a] = (Rsum[s, a] + alpha) / (n + alpha)


@njit(cache=True)
def _solve_in_place(A: np.ndarray, b: np.ndarray) -> None:
    """Solve A x = b by Gaussian elimination with partial pivoting; x overwrites b, A is scratch."""
    n = A.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(k, n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= A[k, j] * b[j]
        b[k] = acc / A[k, k]


@njit(cache=True)
def _backup(P: np.ndarray, R: np.ndarray, gamma: float, V: np.ndarray, s: int, a: int) -> float:
    """R(s, a) + gamma * sum_j P(j | s, a) V(j)."""
    acc = 0.0
    for j in range(P.shape[0]):
        acc += P[s, a, j] * V[j]
    return R[s, a] + gamma * acc


@njit(cache=True)
def evaluate_policy(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    policy: np.ndarray,
    A: np.ndarray,
    V: np.ndarray,
    Q: np.ndarray,
) -> None:
    """Exact Q^pi of a deterministic policy: V = (I - gamma P_pi)^-1 R_pi, Q = R + gamma P V.

    ``A`` (S x S) and ``V`` (S) are scratch; the result is written into ``Q`` (S x A).
    """
    S = P.shape[0]
    for i in range(S):
        a = policy[i]
        for j in range(S):
            A[i, j] = -gamma * P[i, a, j]
        A[i, i] += 1.0
        V[i] = R[i, a]
    _solve_in_place(A, V)
    for s in range(S):
        for a in range(P.shape[1]):
            Q[s, a] = _backup(P, R, gamma, V, s, a)


@njit(cache=True)
def solve_warm(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    policy: np.ndarray,
    A: np.ndarray,
    V: np.ndarray,
    Q: np.ndarray,
) -> int:
    """Optimal Q of (P, R, gamma) by policy iteration from ``policy`` (updated in place).

    Returns the number of policy evaluations, or -1 if it did not settle in
    ``MAX_PI_ROUNDS`` rounds.
    """
    S = P.shape[0]
    for rounds in range(1, MAX_PI_ROUNDS + 1):
        evaluate_policy(P, R, gamma, policy, A, V, Q)
        scale = 0.0
        for s in range(S):
            for a in range(Q.shape[1]):
                if abs(Q[s, a]) > scale:
                    scale = abs(Q[s, a])
        threshold = IMPROVE_REL * (1.0 + scale)
        changed = False
        for s in range(S):
            best = greedy_action(Q, s)
            if Q[s, best] > Q[s, policy[s]] + threshold:
                policy[s] = best
                changed = True
        if not changed:
            return rounds
    return -1


@njit(cache=True)
def bellman_residual(
    P: np.ndarray, R: np.ndarray, gamma: float, Q: np.ndarray, V: np.ndarray
) -> float:
    """||T Q - Q||_inf for the Bellman optimality operator T of (P, R, gamma); ``V`` is scratch."""
    S = P.shape[0]
    for s in range(S):
        V[s] = Q[s, greedy_action(Q, s)]
    worst = 0.0
    for s in range(S):
        for a in range(P.shape[1]):
            diff = abs(_backup(P, R, gamma, V, s, a) - Q[s, a])
            if diff > worst:
                worst = diff
    return worst


def cache_size(n_states: int, n_actions: int) -> int:
    """Entries of the per-policy value cache: A^S if at most 2**CACHE_MAX_STATES, else 0 (none)."""
    size = n_actions**n_states
    return size if size <= 1 << CACHE_MAX_STATES else 0


@njit(cache=True)
def policy_key(policy: np.ndarray, n_actions: int) -> int:
    """The policy read as a base-``n_actions`` number (state 1 the most significant digit).

    Distinct policies get distinct keys below n_actions**S; only used while that is at
    most 2**CACHE_MAX_STATES, so it never overflows (a bit shift by s >= 64 would wrap).
    """
    key = 0
    for s in range(policy.shape[0]):
        key = key * n_actions + policy[s]
    return key


@njit(cache=True)
def _true_value_01(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float,
    policy: np.ndarray,
    A: np.ndarray,
    V: np.ndarray,
    Q_pi: np.ndarray,
) -> float:
    """Q^{policy}(state 1, right) on the true model; ``A``, ``V`` and ``Q_pi`` are scratch."""
    evaluate_policy(P, R, gamma, policy, A, V, Q_pi)
    return Q_pi[0, 1]


@njit(cache=True)
def _run_chunk(
    U: np.ndarray,
    t0: int,
    epsilon: float,
    alpha: float,
    truth: Truth,
    counts: Counts,
    work: Workspace,
    recorder: Recorder,
    state: LoopState,
) -> LoopState:
    """Run steps t0+1 .. t0+len(U); every per-step update and every record happens here."""
    # Arrays are taken out of their groups once, not read as fields at every step: compiled,
    # each such read counts a reference to the array, which cost 10% of the time per step.
    P_true, cdf, R_true, gamma, Qstar, opt_mask, noisy_s, noisy_a = truth
    N, Nsa, Rsum, Phat, Rhat = counts
    Q, policy, A, V, Qpi, pol, last_pol, cache = work
    record_t, out_q, out_pd, out_rl, snap_t, snap_Q, snap_N, snap_R = recorder
    S = N.shape[0]
    n_actions = Q.shape[1]
    n_rec = record_t.shape[0]
    n_snap = snap_t.shape[0]
    use_cache = cache.shape[0] > 0
    q01_star = Qstar[0, 1]
    s = state.state
    k_rec = state.recorded
    k_snap = state.snapped
    last_bad = state.last_bad
    evaluations = state.evaluations
    nongreedy = state.nongreedy
    max_res = state.max_residual
    have_last = state.have_last
    last_value = state.last_value
    failed_at = 0
    for i in range(U.shape[0]):
        t = t0 + i + 1
        a = epsilon_greedy(Q, s, epsilon, U[i, U_EXPLORE], U[i, U_ACTION])
        if a != greedy_action(Q, s):
            nongreedy += 1
        nxt = sample_next(cdf, s, a, U[i, U_NEXT])
        r = 2.0 * U[i, U_REWARD] if s == noisy_s and a == noisy_a else R_true[s, a]
        N[s, a, nxt] += 1.0
        Nsa[s, a] += 1.0
        Rsum[s, a] += r
        smoothed_row(N, Nsa, Rsum, alpha, s, a, Phat, Rhat)
        s = nxt
        # exact re-solve of the empirical MDP, warm-started from the previous policy
        evals = solve_warm(Phat, Rhat, gamma, policy, A, V, Q)
        if evals < 0:
            failed_at = t
            break
        evaluations += evals
        res = bellman_residual(Phat, Rhat, gamma, Q, V)
        if res > max_res:
            max_res = res
        # is pi_t optimal? (every step, for the settle time)
        optimal = True
        for x in range(S):
            if not opt_mask[x, greedy_action(Q, x)]:
                optimal = False
                break
        if not optimal:
            last_bad = t
        if k_snap < n_snap and snap_t[k_snap] == t:
            for x in range(S):
                for b in range(n_actions):
                    snap_Q[k_snap, x, b] = Q[x, b]
                    snap_R[k_snap, x, b] = Rsum[x, b]
                    for y in range(S):
                        snap_N[k_snap, x, b, y] = N[x, b, y]
            k_snap += 1
        if k_rec < n_rec and record_t[k_rec] == t:
            err = 0.0
            diff = 0
            for x in range(S):
                for b in range(n_actions):
                    e = abs(Qstar[x, b] - Q[x, b])
                    if e > err:
                        err = e
                pol[x] = greedy_action(Q, x)
                if not opt_mask[x, pol[x]]:
                    diff += 1
            if use_cache:
                key = policy_key(pol, n_actions)
                value = cache[key]
                if np.isnan(value):
                    value = _true_value_01(P_true, R_true, gamma, pol, A, V, Qpi)
                    cache[key] = value
            else:
                # no cache: reuse the last value only for the very same policy, entry by entry
                same = have_last
                if same:
                    for x in range(S):
                        if pol[x] != last_pol[x]:
                            same = False
                            break
                if same:
                    value = last_value
                else:
                    value = _true_value_01(P_true, R_true, gamma, pol, A, V, Qpi)
                    for x in range(S):
                        last_pol[x] = pol[x]
                    have_last = True
                    last_value = value
            loss = q01_star - value
            if loss < 0.0 and loss > -ROUNDING_REL * (1.0 + abs(q01_star)):
                loss = 0.0
            out_q[k_rec] = err
            out_pd[k_rec] = diff
            out_rl[k_rec] = loss
            k_rec += 1
    return LoopState(
        s,
        k_rec,
        k_snap,
        last_bad,
        evaluations,
        nongreedy,
        failed_at,
        max_res,
        have_last,
        last_value,
    )


# ---------------------------------------------------------------------------------------------
# The Python-facing API.


@dataclass(frozen=True)
class TrueModel:
    """The true MDP and what the metrics need from it: Q*, pi*, the optimal-action mask.

    ``noisy`` is the (state, action) pair whose reward is drawn from Unif[0, 2]
    (mean 1, equal to ``R`` there), or None when every reward is deterministic.
    """

    P: np.ndarray
    R: np.ndarray
    gamma: float
    noisy: tuple[int, int] | None
    q_star: np.ndarray
    optimal_mask: np.ndarray

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def optimal_policy(self) -> np.ndarray:
        return greedy(self.q_star)

    def truth(self) -> Truth:
        """The kernel's view of this model."""
        noisy_s, noisy_a = self.noisy if self.noisy is not None else (-1, -1)
        return Truth(
            self.P,
            sampling_cdf(self.P),
            self.R,
            self.gamma,
            self.q_star,
            self.optimal_mask,
            noisy_s,
            noisy_a,
        )


def true_model(
    P: np.ndarray, R: np.ndarray, gamma: float, noisy: tuple[int, int] | None = None
) -> TrueModel:
    """Solve the true MDP once: Q* by policy iteration, evaluated by the kernel's own solver.

    Q* is re-evaluated with the same compiled solve that evaluates pi_t, so the
    return loss of an optimal policy is exactly 0. Optimal actions are those within
    1e-9 * (1 + max|Q*|) of the best.
    """
    P = np.ascontiguousarray(P, dtype=np.float64)
    R = np.ascontiguousarray(R, dtype=np.float64)
    S = P.shape[0]
    # Policy iteration from all-left needs hundreds of rounds (one S x S solve each) on a
    # long river: 20-60 s at S = 1000. 4S value-iteration sweeps first (matrix-vector
    # products; the reward at the right bank needs ~3S sweeps to reach state 1) give a start
    # policy a round or two from pi* (2.5 s at S = 1000); PI then ends exact.
    q0 = np.zeros_like(R)
    for _ in range(4 * S):
        q0 = bellman_q(P, R, gamma, q0.max(axis=1))
    _, pi_star, _ = policy_iteration(P, R, gamma, policy0=greedy(q0))
    Q = np.empty_like(R)
    evaluate_policy(
        P, R, gamma, np.asarray(pi_star, dtype=np.int64), np.empty((S, S)), np.empty(S), Q
    )
    tol = 1e-9 * (1.0 + float(np.abs(Q).max()))
    mask = np.zeros(R.shape, dtype=np.bool_)
    for s, actions in enumerate(optimal_action_sets(Q, tol)):
        mask[s, list(actions)] = True
    if noisy is not None and not np.isclose(R[noisy], 1.0):
        raise ValueError("the noisy reward is Unif[0, 2], so its mean reward must be 1")
    return TrueModel(P, R, float(gamma), noisy, Q, mask)


@dataclass
class RunResult:
    """One CE-OPO run: metrics on the recording grid, and what the run ended with.

    ``settle_time`` is the first t such that pi_t' is optimal for every t <= t' <= T,
    or None if pi_T is not optimal. ``evaluations`` counts policy evaluations (S x S
    solves) over all steps; ``nongreedy_actions`` counts steps whose action differed
    from the greedy one (expected epsilon/2 of the steps with two actions).
    """

    times: np.ndarray
    q_error: np.ndarray
    policy_diff: np.ndarray
    return_loss: np.ndarray
    settle_time: int | None
    final_q: np.ndarray
    counts: np.ndarray
    reward_sums: np.ndarray
    final_state: int
    evaluations: int
    nongreedy_actions: int
    max_bellman_residual: float
    horizon: int
    gamma: float
    snapshots: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def visits(self) -> np.ndarray:
        return self.counts.sum(axis=2)

    @property
    def error_bound(self) -> float:
        """Bound on max_t ||Q_t - Q^_*||_inf (Q^_* the empirical optimum), from the residual."""
        return self.max_bellman_residual / (1.0 - self.gamma)


def _check_times(times: np.ndarray, horizon: int, name: str) -> np.ndarray:
    times = np.asarray(times, dtype=np.int64)
    if (
        times.ndim != 1
        or np.any(np.diff(times) <= 0)
        or (times.size and (times[0] < 1 or times[-1] > horizon))
    ):
        raise ValueError(f"{name} must be strictly increasing integers in 1..horizon")
    return times


def _initial_counts(S: int, n_actions: int, alpha: float) -> Counts:
    counts = Counts(
        np.zeros((S, n_actions, S)),
        np.zeros((S, n_actions)),
        np.zeros((S, n_actions)),
        np.empty((S, n_actions, S)),
        np.empty((S, n_actions)),
    )
    for s in range(S):
        for a in range(n_actions):
            smoothed_row(counts.N, counts.Nsa, counts.Rsum, alpha, s, a, counts.P_hat, counts.R_hat)
    return counts


def _recorder(times: np.ndarray, snap: np.ndarray, S: int, n_actions: int) -> Recorder:
    n_rec, n_snap = times.size, snap.size
    return Recorder(
        times,
        np.empty(n_rec),
        np.empty(n_rec, np.int64),
        np.empty(n_rec),
        snap,
        np.empty((n_snap, S, n_actions)),
        np.empty((n_snap, S, n_actions, S)),
        np.empty((n_snap, S, n_actions)),
    )


def run(
    model: TrueModel,
    epsilon: float,
    alpha: float,
    horizon: int,
    record_times: np.ndarray,
    seq: np.random.SeedSequence,
    snapshot_times: np.ndarray | None = None,
    chunk_steps: int = CHUNK_STEPS,
) -> RunResult:
    """One CE-OPO run of ``horizon`` steps on ``model``, recording at ``record_times``.

    ``snapshot_times`` (optional, sorted) also returns Q_t and the counts at those
    steps, so a test can re-solve the empirical MDP from scratch and compare.
    Raises ``RunError`` if a per-step policy iteration does not settle.
    """
    S = model.n_states
    n_actions = model.R.shape[1]
    epsilon, alpha = float(epsilon), float(alpha)
    record_times = _check_times(record_times, horizon, "record_times")
    snap = _check_times(
        np.array([] if snapshot_times is None else snapshot_times), horizon, "snapshot_times"
    )
    truth = model.truth()
    counts = _initial_counts(S, n_actions, alpha)
    work = Workspace(
        Q=np.empty((S, n_actions)),
        policy=np.zeros(S, dtype=np.int64),
        A=np.empty((S, S)),
        V=np.empty(S),
        Q_pi=np.empty((S, n_actions)),
        greedy=np.empty(S, np.int64),
        last_greedy=np.zeros(S, dtype=np.int64),
        cache=np.full(cache_size(S, n_actions), np.nan),
    )
    if solve_warm(counts.P_hat, counts.R_hat, model.gamma, work.policy, work.A, work.V, work.Q) < 0:
        raise RunError("policy iteration did not settle on the initial model")
    recorder = _recorder(record_times, snap, S, n_actions)
    optimal0 = all(model.optimal_mask[s, greedy_action(work.Q, s)] for s in range(S))
    state = LoopState(
        state=0,
        recorded=0,
        snapped=0,
        last_bad=-1 if optimal0 else 0,
        evaluations=0,
        nongreedy=0,
        failed_at=0,
        max_residual=0.0,
        have_last=False,
        last_value=0.0,
    )

    rng = generator(seq)
    buffer = np.empty((min(chunk_steps, horizon), N_UNIFORMS))  # reused: memory stays flat
    t0 = 0
    while t0 < horizon:
        n = min(chunk_steps, horizon - t0)
        U = buffer[:n]
        rng.random(out=U)
        state = _run_chunk(U, t0, epsilon, alpha, truth, counts, work, recorder, state)
        if state.failed_at:
            raise RunError(f"policy iteration did not settle at step {state.failed_at}")
        t0 += n

    return RunResult(
        times=record_times,
        q_error=recorder.q_error,
        policy_diff=recorder.policy_diff,
        return_loss=recorder.return_loss,
        settle_time=None if state.last_bad >= horizon else state.last_bad + 1,
        final_q=work.Q.copy(),
        counts=counts.N,
        reward_sums=counts.Rsum,
        final_state=state.state,
        evaluations=state.evaluations,
        nongreedy_actions=state.nongreedy,
        max_bellman_residual=state.max_residual,
        horizon=horizon,
        gamma=model.gamma,
        snapshots={
            int(t): {
                "q": recorder.snap_q[i],
                "counts": recorder.snap_counts[i],
                "reward_sums": recorder.snap_reward_sums[i],
            }
            for i, t in enumerate(snap)
        },
    )


def smoothed_model(
    counts: np.ndarray, reward_sums: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """(P^, R^) from a count table N(s,a,s') and reward sums Rsum(s,a), vectorised.

    P^(s'|s,a) = (N(s,a,s') + alpha) / (N(s,a) + alpha*S); R^(s,a) = (Rsum(s,a) + alpha) /
    (N(s,a) + alpha). For alpha = 0 an unseen pair gets the limit values: uniform and 1.
    The kernel updates one row at a time (``smoothed_row``); this is the whole-table form.
    """
    counts = np.asarray(counts, dtype=float)
    reward_sums = np.asarray(reward_sums, dtype=float)
    S = counts.shape[0]
    n = counts.sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        P = (counts + alpha) / (n + alpha * S)[:, :, None]
        R = (reward_sums + alpha) / (n + alpha)
    unseen = n == 0.0
    if alpha == 0.0 and unseen.any():
        P[unseen] = 1.0 / S
        R[unseen] = 1.0
    return P, R
