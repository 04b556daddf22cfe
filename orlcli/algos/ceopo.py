"""CE-OPO: certainty-equivalence off-policy optimisation, exact at every step.

The algorithm (SPEC.md "CE-OPO"), for t = 1..T, starting in state 1 (index 0), no resets:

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

Everything per step, recording included, runs inside one compiled numba loop per
chunk; memory is the chunk, the model and the recording grid, independent of T.
``reference_run`` is a plain-Python/numpy implementation of the same loop on the
same stream that solves every step from scratch; tests compare the two.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from orlcli.mdp.finite import (
    bellman_q,
    greedy,
    optimal_action_sets,
    policy_evaluation,
    policy_iteration,
)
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

# Indices into the kernel's integer and float state vectors.
_I_STATE, _I_REC, _I_SNAP, _I_LASTBAD, _I_EVALS, _I_NONGREEDY, _I_FAIL, _I_HAVELAST = range(8)
_N_ISTATE = 8
_F_MAXRES, _F_LASTVAL = 0, 1
_N_FSTATE = 2


# ---------------------------------------------------------------------------------------------
# Small pieces, shared by the kernel and by tests (njit functions are callable from Python).


@njit(cache=True)
def greedy_action(Q: np.ndarray, s: int) -> int:
    """argmax_a Q[s, a], ties to the lowest index."""
    best = 0
    for a in range(1, Q.shape[1]):
        if Q[s, a] > Q[s, best]:
            best = a
    return best


@njit(cache=True)
def epsilon_greedy(Q: np.ndarray, s: int, epsilon: float, u_explore: float, u_action: float) -> int:
    """Explore (a uniform action from ``u_action``) if ``u_explore < epsilon``, else greedy."""
    if u_explore < epsilon:
        a = int(u_action * Q.shape[1])
        return min(a, Q.shape[1] - 1)
    return greedy_action(Q, s)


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
            acc = 0.0
            for j in range(S):
                acc += P[s, a, j] * V[j]
            Q[s, a] = R[s, a] + gamma * acc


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
            acc = 0.0
            for j in range(S):
                acc += P[s, a, j] * V[j]
            diff = abs(R[s, a] + gamma * acc - Q[s, a])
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
    pol: np.ndarray,
    A: np.ndarray,
    V: np.ndarray,
    Qpi: np.ndarray,
) -> float:
    """Q^{pol}(state 1, right) on the true model."""
    evaluate_policy(P, R, gamma, pol, A, V, Qpi)
    return Qpi[0, 1]


@njit(cache=True)
def _run_chunk(
    U,
    n_steps,
    t0,
    P_true,
    cum_true,
    R_true,
    noisy_s,
    noisy_a,
    gamma,
    epsilon,
    alpha,
    N,
    Nsa,
    Rsum,
    Phat,
    Rhat,
    Q,
    policy,
    Qstar,
    opt_mask,
    cache,
    record_t,
    out_q,
    out_pd,
    out_rl,
    snap_t,
    snap_Q,
    snap_N,
    snap_R,
    istate,
    fstate,
    A,
    V,
    Qpi,
    pol,
    last_pol,
):
    """Run steps t0+1 .. t0+n_steps; every per-step update and every record happens here."""
    S = N.shape[0]
    n_rec = record_t.shape[0]
    n_snap = snap_t.shape[0]
    use_cache = cache.shape[0] > 0
    q01_star = Qstar[0, 1]
    for i in range(n_steps):
        t = t0 + i + 1
        s = istate[_I_STATE]
        a = epsilon_greedy(Q, s, epsilon, U[i, U_EXPLORE], U[i, U_ACTION])
        if a != greedy_action(Q, s):
            istate[_I_NONGREEDY] += 1
        # true transition by inverse CDF, and the reward
        u = U[i, U_NEXT]
        nxt = S - 1
        for j in range(S):
            if u < cum_true[s, a, j]:
                nxt = j
                break
        if s == noisy_s and a == noisy_a:
            r = 2.0 * U[i, U_REWARD]
        else:
            r = R_true[s, a]
        # counts and the smoothed row of (s, a)
        N[s, a, nxt] += 1.0
        Nsa[s, a] += 1.0
        Rsum[s, a] += r
        smoothed_row(N, Nsa, Rsum, alpha, s, a, Phat, Rhat)
        istate[_I_STATE] = nxt
        # exact re-solve of the empirical MDP, warm-started from the previous policy
        evals = solve_warm(Phat, Rhat, gamma, policy, A, V, Q)
        if evals < 0:
            istate[_I_FAIL] = t
            return
        istate[_I_EVALS] += evals
        res = bellman_residual(Phat, Rhat, gamma, Q, V)
        if res > fstate[_F_MAXRES]:
            fstate[_F_MAXRES] = res
        # is pi_t optimal? (every step, for the settle time)
        optimal = True
        for x in range(S):
            if not opt_mask[x, greedy_action(Q, x)]:
                optimal = False
                break
        if not optimal:
            istate[_I_LASTBAD] = t
        # snapshots (for tests)
        k = istate[_I_SNAP]
        if k < n_snap and snap_t[k] == t:
            for x in range(S):
                for b in range(Q.shape[1]):
                    snap_Q[k, x, b] = Q[x, b]
                    snap_R[k, x, b] = Rsum[x, b]
                    for y in range(S):
                        snap_N[k, x, b, y] = N[x, b, y]
            istate[_I_SNAP] = k + 1
        # metrics at recorded times
        k = istate[_I_REC]
        if k < n_rec and record_t[k] == t:
            err = 0.0
            diff = 0
            for x in range(S):
                for b in range(Q.shape[1]):
                    e = abs(Qstar[x, b] - Q[x, b])
                    if e > err:
                        err = e
                pol[x] = greedy_action(Q, x)
                if not opt_mask[x, pol[x]]:
                    diff += 1
            if use_cache:
                key = policy_key(pol, Q.shape[1])
                value = cache[key]
                if np.isnan(value):
                    value = _true_value_01(P_true, R_true, gamma, pol, A, V, Qpi)
                    cache[key] = value
            else:
                # no cache: reuse the last value only for the very same policy, entry by entry
                same = istate[_I_HAVELAST] == 1
                if same:
                    for x in range(S):
                        if pol[x] != last_pol[x]:
                            same = False
                            break
                if same:
                    value = fstate[_F_LASTVAL]
                else:
                    value = _true_value_01(P_true, R_true, gamma, pol, A, V, Qpi)
                    for x in range(S):
                        last_pol[x] = pol[x]
                    istate[_I_HAVELAST] = 1
                    fstate[_F_LASTVAL] = value
            loss = q01_star - value
            if loss < 0.0 and loss > -ROUNDING_REL * (1.0 + abs(q01_star)):
                loss = 0.0
            out_q[k] = err
            out_pd[k] = diff
            out_rl[k] = loss
            istate[_I_REC] = k + 1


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
    """
    S = model.n_states
    n_actions = model.R.shape[1]
    record_times = _check_times(record_times, horizon, "record_times")
    snap = _check_times(
        np.array([] if snapshot_times is None else snapshot_times), horizon, "snapshot_times"
    )
    P_true, R_true = model.P, model.R
    cum_true = np.cumsum(P_true, axis=2)
    cum_true[:, :, -1] = 1.0
    noisy_s, noisy_a = model.noisy if model.noisy is not None else (-1, -1)

    N = np.zeros((S, n_actions, S))
    Nsa = np.zeros((S, n_actions))
    Rsum = np.zeros((S, n_actions))
    Phat = np.empty((S, n_actions, S))
    Rhat = np.empty((S, n_actions))
    for s in range(S):
        for a in range(n_actions):
            smoothed_row(N, Nsa, Rsum, alpha, s, a, Phat, Rhat)
    policy = np.zeros(S, dtype=np.int64)
    Q = np.empty((S, n_actions))
    A, V, Qpi, pol = np.empty((S, S)), np.empty(S), np.empty((S, n_actions)), np.empty(S, np.int64)
    if solve_warm(Phat, Rhat, model.gamma, policy, A, V, Q) < 0:
        raise RuntimeError("policy iteration did not settle on the initial model")

    cache = np.full(cache_size(S, n_actions), np.nan)
    last_pol = np.zeros(S, dtype=np.int64)
    n_rec = record_times.size
    out_q, out_pd, out_rl = np.empty(n_rec), np.empty(n_rec, np.int64), np.empty(n_rec)
    n_snap = snap.size
    snap_Q = np.empty((n_snap, S, n_actions))
    snap_N = np.empty((n_snap, S, n_actions, S))
    snap_R = np.empty((n_snap, S, n_actions))
    istate = np.zeros(_N_ISTATE, dtype=np.int64)  # _I_HAVELAST = 0: no policy evaluated yet
    fstate = np.zeros(_N_FSTATE)
    optimal0 = all(model.optimal_mask[s, greedy_action(Q, s)] for s in range(S))
    istate[_I_LASTBAD] = -1 if optimal0 else 0

    rng = generator(seq)
    buffer = np.empty((min(chunk_steps, horizon), N_UNIFORMS))  # reused: memory stays flat
    t0 = 0
    while t0 < horizon:
        n = min(chunk_steps, horizon - t0)
        U = buffer[:n]
        rng.random(out=U)
        _run_chunk(
            U,
            n,
            t0,
            P_true,
            cum_true,
            R_true,
            noisy_s,
            noisy_a,
            model.gamma,
            epsilon,
            alpha,
            N,
            Nsa,
            Rsum,
            Phat,
            Rhat,
            Q,
            policy,
            model.q_star,
            model.optimal_mask,
            cache,
            record_times,
            out_q,
            out_pd,
            out_rl,
            snap,
            snap_Q,
            snap_N,
            snap_R,
            istate,
            fstate,
            A,
            V,
            Qpi,
            pol,
            last_pol,
        )
        if istate[_I_FAIL]:
            raise RuntimeError(f"policy iteration did not settle at step {istate[_I_FAIL]}")
        t0 += n

    last_bad = int(istate[_I_LASTBAD])
    return RunResult(
        times=record_times,
        q_error=out_q,
        policy_diff=out_pd,
        return_loss=out_rl,
        settle_time=None if last_bad >= horizon else last_bad + 1,
        final_q=Q.copy(),
        counts=N,
        reward_sums=Rsum,
        final_state=int(istate[_I_STATE]),
        evaluations=int(istate[_I_EVALS]),
        nongreedy_actions=int(istate[_I_NONGREEDY]),
        max_bellman_residual=float(fstate[_F_MAXRES]),
        horizon=horizon,
        gamma=model.gamma,
        snapshots={
            int(t): {"q": snap_Q[i], "counts": snap_N[i], "reward_sums": snap_R[i]}
            for i, t in enumerate(snap)
        },
    )


# ---------------------------------------------------------------------------------------------
# Plain reference implementation (for tests): same loop, same stream, from-scratch solves.


def smoothed_model(
    counts: np.ndarray, reward_sums: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """(P^, R^) from a count table N(s,a,s') and reward sums Rsum(s,a), vectorised.

    P^(s'|s,a) = (N(s,a,s') + alpha) / (N(s,a) + alpha*S); R^(s,a) = (Rsum(s,a) + alpha) /
    (N(s,a) + alpha). For alpha = 0 an unseen pair gets the limit values: uniform and 1.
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


def _greedy_up_to_rounding(Q: np.ndarray) -> np.ndarray:
    """argmax per state, counting values within 1e-12 relative of the best as ties (to the lowest).

    numpy's matrix products may round two identical rows differently (memory alignment
    picks the kernel); the compiled loop computes such exact ties bit-identically.
    """
    best = Q.max(axis=1, keepdims=True)
    return np.argmax(Q >= best - 1e-12 * (1.0 + np.abs(best)), axis=1)


def reference_run(
    model: TrueModel,
    epsilon: float,
    alpha: float,
    horizon: int,
    record_times: np.ndarray,
    seq: np.random.SeedSequence,
) -> dict[str, object]:
    """The same CE-OPO loop in plain Python, re-solving every step from scratch (slow; tests only).

    Each step builds (P^, R^) from the counts with ``smoothed_model`` and solves it
    with cold-start ``policy_iteration``; the greedy action is the argmax up to rounding.
    """
    S, n_actions = model.R.shape
    rng = generator(seq)
    U = rng.random((horizon, N_UNIFORMS))
    counts = np.zeros((S, n_actions, S))
    rsum = np.zeros((S, n_actions))
    record = set(int(t) for t in record_times)
    cum = np.cumsum(model.P, axis=2)
    cum[:, :, -1] = 1.0
    P_hat, R_hat = smoothed_model(counts, rsum, alpha)
    Q, _, _ = policy_iteration(P_hat, R_hat, model.gamma)
    out: dict[str, list] = {"t": [], "q_error": [], "policy_diff": [], "return_loss": []}
    q_at: dict[int, np.ndarray] = {}
    s = 0
    for t in range(1, horizon + 1):
        u = U[t - 1]
        a = (
            int(u[U_ACTION] * n_actions)
            if u[U_EXPLORE] < epsilon
            else int(_greedy_up_to_rounding(Q)[s])
        )
        nxt = int(np.searchsorted(cum[s, a], u[U_NEXT], side="right"))
        nxt = min(nxt, S - 1)
        r = 2.0 * u[U_REWARD] if model.noisy == (s, a) else model.R[s, a]
        counts[s, a, nxt] += 1.0
        rsum[s, a] += r
        s = nxt
        P_hat, R_hat = smoothed_model(counts, rsum, alpha)
        Q, _, _ = policy_iteration(P_hat, R_hat, model.gamma)
        if t in record:
            pi = _greedy_up_to_rounding(Q)
            _, Q_pi = policy_evaluation(model.P, model.R, model.gamma, pi)
            out["t"].append(t)
            out["q_error"].append(float(np.max(np.abs(model.q_star - Q))))
            out["policy_diff"].append(int(sum(not model.optimal_mask[x, pi[x]] for x in range(S))))
            out["return_loss"].append(float(model.q_star[0, 1] - Q_pi[0, 1]))
            q_at[t] = Q.copy()
    return {
        **{k: np.array(v) for k, v in out.items()},
        "counts": counts,
        "reward_sums": rsum,
        "final_state": s,
        "final_q": Q,
        "q_at": q_at,
    }
