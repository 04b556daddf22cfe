"""CE-OPO on RiverSwim: smoothing, epsilon-greedy, exact per-step solves, metrics, statistics."""

from __future__ import annotations

import numpy as np
import pytest

from orlcli.algos import ceopo
from orlcli.algos.primitives import epsilon_greedy
from orlcli.envs.riverswim import noisy_pair, riverswim_model
from orlcli.errors import RunError
from orlcli.mdp.finite import policy_evaluation, policy_iteration, value_iteration
from orlcli.seeding import generator


def model(S: int = 4, gamma: float = 0.98, variant: str = "standard") -> ceopo.TrueModel:
    P, R = riverswim_model(S)
    return ceopo.true_model(P, R, gamma, noisy_pair(S, variant))


def log_grid(T: int, n: int = 60) -> np.ndarray:
    return np.unique(np.round(np.geomspace(1, T, n)).astype(np.int64))


# --- the plain reference loop ---------------------------------------------------------------


def _greedy_up_to_rounding(Q: np.ndarray) -> np.ndarray:
    """argmax per state, counting values within 1e-12 relative of the best as ties (to the lowest).

    numpy's matrix products may round two identical rows differently (memory alignment
    picks the kernel); the compiled loop computes such exact ties bit-identically.
    """
    best = Q.max(axis=1, keepdims=True)
    return np.argmax(Q >= best - 1e-12 * (1.0 + np.abs(best)), axis=1)


def reference_run(
    model: ceopo.TrueModel,
    epsilon: float,
    alpha: float,
    horizon: int,
    record_times: np.ndarray,
    seq: np.random.SeedSequence,
) -> dict[str, object]:
    """The same CE-OPO loop in plain Python on the same stream, re-solving every step from
    scratch: (P^, R^) from the counts by ``smoothed_model``, then cold-start
    ``policy_iteration``; the greedy action is the argmax up to rounding."""
    S, n_actions = model.R.shape
    U = generator(seq).random((horizon, ceopo.N_UNIFORMS))
    counts = np.zeros((S, n_actions, S))
    rsum = np.zeros((S, n_actions))
    record = set(int(t) for t in record_times)
    cum = np.cumsum(model.P, axis=2)
    cum[:, :, -1] = 1.0
    P_hat, R_hat = ceopo.smoothed_model(counts, rsum, alpha)
    Q, _, _ = policy_iteration(P_hat, R_hat, model.gamma)
    out: dict[str, list] = {"t": [], "q_error": [], "policy_diff": [], "return_loss": []}
    s = 0
    for t in range(1, horizon + 1):
        u = U[t - 1]
        a = (
            int(u[ceopo.U_ACTION] * n_actions)
            if u[ceopo.U_EXPLORE] < epsilon
            else int(_greedy_up_to_rounding(Q)[s])
        )
        nxt = min(int(np.searchsorted(cum[s, a], u[ceopo.U_NEXT], side="right")), S - 1)
        r = 2.0 * u[ceopo.U_REWARD] if model.noisy == (s, a) else model.R[s, a]
        counts[s, a, nxt] += 1.0
        rsum[s, a] += r
        s = nxt
        P_hat, R_hat = ceopo.smoothed_model(counts, rsum, alpha)
        Q, _, _ = policy_iteration(P_hat, R_hat, model.gamma)
        if t in record:
            pi = _greedy_up_to_rounding(Q)
            _, Q_pi = policy_evaluation(model.P, model.R, model.gamma, pi)
            out["t"].append(t)
            out["q_error"].append(float(np.max(np.abs(model.q_star - Q))))
            out["policy_diff"].append(int(sum(not model.optimal_mask[x, pi[x]] for x in range(S))))
            out["return_loss"].append(float(model.q_star[0, 1] - Q_pi[0, 1]))
    return {
        **{k: np.array(v) for k, v in out.items()},
        "counts": counts,
        "reward_sums": rsum,
        "final_state": s,
        "final_q": Q,
    }


# --- smoothing ------------------------------------------------------------------------------


def hand_table() -> tuple[np.ndarray, np.ndarray]:
    """S = 3, two actions. Pair (0, right) seen 3 times (to 0, 0, 1) with rewards 0.5 in total;
    pair (2, left) seen once (to 1) with reward 2; all other pairs unseen."""
    N = np.zeros((3, 2, 3))
    N[0, 1] = [2, 1, 0]
    N[2, 0] = [0, 1, 0]
    Rsum = np.zeros((3, 2))
    Rsum[0, 1] = 0.5
    Rsum[2, 0] = 2.0
    return N, Rsum


def test_smoothing_formulas_on_a_hand_made_count_table() -> None:
    N, Rsum = hand_table()
    P, R = ceopo.smoothed_model(N, Rsum, alpha=0.1)
    # P^(s'|s,a) = (N(s,a,s') + alpha) / (N(s,a) + alpha*S): N(0,right) = 3, so /3.3
    np.testing.assert_allclose(P[0, 1], [2.1 / 3.3, 1.1 / 3.3, 0.1 / 3.3])
    np.testing.assert_allclose(P[2, 0], [0.1 / 1.3, 1.1 / 1.3, 0.1 / 1.3])
    np.testing.assert_allclose(P[1, 0], [1 / 3, 1 / 3, 1 / 3])  # unseen: 0.1 / 0.3 each
    # R^(s,a) = (Rsum(s,a) + alpha) / (N(s,a) + alpha)
    assert R[0, 1] == pytest.approx(0.6 / 3.1)
    assert R[2, 0] == pytest.approx(2.1 / 1.1)
    assert R[1, 1] == pytest.approx(1.0)  # unseen: alpha / alpha
    np.testing.assert_allclose(P.sum(axis=2), 1.0)
    # alpha = 0: the plain empirical model, and the limit values (uniform, 1) where unseen
    P0, R0 = ceopo.smoothed_model(N, Rsum, alpha=0.0)
    np.testing.assert_allclose(P0[0, 1], [2 / 3, 1 / 3, 0])
    assert R0[0, 1] == pytest.approx(0.5 / 3) and R0[2, 0] == 2.0
    np.testing.assert_allclose(P0[1, 1], [1 / 3] * 3)
    assert R0[1, 1] == 1.0


@pytest.mark.parametrize("alpha", [0.0, 0.1, 2.5])
def test_compiled_row_update_equals_the_vectorised_formula(alpha: float) -> None:
    N, Rsum = hand_table()
    Nsa = N.sum(axis=2)
    P, R = np.empty_like(N), np.empty_like(Rsum)
    for s in range(3):
        for a in range(2):
            ceopo.smoothed_row(N, Nsa, Rsum, alpha, s, a, P, R)
    P_ref, R_ref = ceopo.smoothed_model(N, Rsum, alpha)
    np.testing.assert_allclose(P, P_ref, rtol=1e-15)
    np.testing.assert_allclose(R, R_ref, rtol=1e-15)


# --- epsilon-greedy -------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("epsilon", [0.0, 0.15, 0.5, 1.0])
def test_epsilon_greedy_action_frequencies(epsilon: float) -> None:
    """P(greedy) = 1 - epsilon/2 and P(other) = epsilon/2 with two actions (5 standard errors)."""
    Q = np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 1.0]])  # greedy: right, left, left (tie)
    u = np.random.default_rng(1).random((100_000, 2))
    n = len(u)
    for s, greedy in ((0, 1), (1, 0), (2, 0)):
        actions = np.array([epsilon_greedy(Q, s, epsilon, x, y) for x, y in u])
        other = np.mean(actions != greedy)
        p = epsilon / 2
        se = np.sqrt(p * (1 - p) / n)
        assert abs(other - p) <= 5 * se + 1e-12, (s, other, p)
        assert set(np.unique(actions)) <= {0, 1}


@pytest.mark.slow
def test_nongreedy_fraction_of_a_run_is_epsilon_over_two() -> None:
    """In the compiled loop, each step is non-greedy with probability epsilon/2, independently."""
    T = 200_000
    for epsilon in (0.15, 0.6):
        r = ceopo.run(model(), epsilon, 0.1, T, np.array([T]), np.random.SeedSequence(4))
        p = epsilon / 2
        assert abs(r.nongreedy_actions / T - p) <= 5 * np.sqrt(p * (1 - p) / T)


# --- exact per-step solve -------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["standard", "uniform-reward"])
def test_warm_started_solution_equals_from_scratch_solves(variant: str) -> None:
    """At sampled steps, Q_t of the compiled warm-started loop equals a cold solve of (P^, R^)."""
    T = 50_000
    snaps = np.array([1, 2, 3, 10, 57, 300, 1_000, 4_321, 20_000, T])
    r = ceopo.run(
        model(variant=variant),
        0.15,
        0.1,
        T,
        log_grid(T),
        np.random.SeedSequence(9),
        snapshot_times=snaps,
    )
    assert sorted(r.snapshots) == snaps.tolist()
    for t, snap in r.snapshots.items():
        assert snap["counts"].sum() == t
        P_hat, R_hat = ceopo.smoothed_model(snap["counts"], snap["reward_sums"], 0.1)
        q_vi, _ = value_iteration(P_hat, R_hat, 0.98, tol=1e-10)
        q_pi, _, _ = policy_iteration(P_hat, R_hat, 0.98)
        assert np.max(np.abs(snap["q"] - q_vi)) <= 1e-10 + 1e-12, t
        assert np.max(np.abs(snap["q"] - q_pi)) <= 1e-11, t
    np.testing.assert_array_equal(r.snapshots[T]["q"], r.final_q)
    assert r.max_bellman_residual < 1e-11
    assert r.error_bound < 1e-9
    assert 1.0 <= r.evaluations / T < 1.1  # one S x S solve per step, usually


@pytest.mark.parametrize(
    ("S", "gamma", "epsilon", "alpha", "variant"),
    [
        (4, 0.98, 0.15, 0.1, "standard"),
        (4, 0.98, 0.15, 0.1, "uniform-reward"),
        (2, 0.9, 0.3, 0.0, "uniform-reward"),
        (6, 0.95, 1.0, 1.0, "standard"),
        (3, 0.5, 0.0, 0.1, "standard"),
        (17, 0.9, 0.5, 0.1, "uniform-reward"),  # above the policy-cache limit
    ],
)
def test_compiled_loop_equals_plain_reference(S, gamma, epsilon, alpha, variant) -> None:
    """The plain-Python loop on the same stream, solving every step from scratch, agrees."""
    T = 1_500 if S < 10 else 300
    m = model(S, gamma, variant)
    grid = log_grid(T, 40)
    seq = np.random.SeedSequence([S, 77])
    fast = ceopo.run(m, epsilon, alpha, T, grid, seq, chunk_steps=333)
    slow = reference_run(m, epsilon, alpha, T, grid, seq)
    np.testing.assert_array_equal(slow["counts"], fast.counts)  # same trajectory
    np.testing.assert_allclose(slow["reward_sums"], fast.reward_sums, rtol=1e-13)
    assert slow["final_state"] == fast.final_state
    np.testing.assert_array_equal(slow["t"], fast.times)
    np.testing.assert_allclose(slow["q_error"], fast.q_error, atol=1e-9)
    np.testing.assert_array_equal(slow["policy_diff"], fast.policy_diff)
    np.testing.assert_allclose(slow["return_loss"], fast.return_loss, atol=1e-9)
    np.testing.assert_allclose(slow["final_q"], fast.final_q, atol=1e-9)


def test_chunk_size_does_not_change_the_run() -> None:
    m = model(variant="uniform-reward")
    grid = log_grid(30_000)
    a = ceopo.run(m, 0.15, 0.1, 30_000, grid, np.random.SeedSequence(3))
    b = ceopo.run(m, 0.15, 0.1, 30_000, grid, np.random.SeedSequence(3), chunk_steps=1_000)
    for name in ("q_error", "policy_diff", "return_loss", "counts", "reward_sums", "final_q"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.settle_time == b.settle_time
    c = ceopo.run(m, 0.15, 0.1, 30_000, grid, np.random.SeedSequence(4))
    assert not np.array_equal(a.counts, c.counts)


# --- metrics --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("S", "gamma", "epsilon", "alpha", "variant"),
    [
        (4, 0.98, 0.15, 0.1, "standard"),
        (4, 0.98, 0.15, 0.1, "uniform-reward"),
        (2, 0.6, 0.05, 0.0, "uniform-reward"),
        (5, 0.99, 0.5, 1.0, "standard"),
        (8, 0.9, 0.0, 0.1, "uniform-reward"),
    ],
)
def test_return_loss_is_never_negative_and_uses_the_true_policy_value(
    S, gamma, epsilon, alpha, variant
) -> None:
    T = 20_000
    m = model(S, gamma, variant)
    every = np.arange(1, T + 1)
    for seed in range(3):
        r = ceopo.run(
            m,
            epsilon,
            alpha,
            T,
            every,
            np.random.SeedSequence([seed, S]),
            snapshot_times=np.array([5, 50, 500, T]),
        )
        assert np.all(r.return_loss >= 0.0)
        assert np.all((r.policy_diff >= 0) & (r.policy_diff <= S))
        assert np.all(r.return_loss[r.policy_diff == 0] == 0.0)
        for t, snap in r.snapshots.items():
            pi = snap["q"].argmax(axis=1)
            _, q_pi = policy_evaluation(m.P, m.R, gamma, pi)  # TRUE Q of the greedy policy
            loss = m.q_star[0, 1] - q_pi[0, 1]
            assert r.return_loss[t - 1] == pytest.approx(max(loss, 0.0), abs=1e-9)
            assert r.q_error[t - 1] == pytest.approx(np.max(np.abs(m.q_star - snap["q"])))


def test_settle_time_is_when_the_policy_stays_optimal() -> None:
    T = 5_000
    every = np.arange(1, T + 1)
    for seed in range(5):
        r = ceopo.run(model(), 0.15, 0.1, T, every, np.random.SeedSequence(seed))
        bad = np.flatnonzero(r.policy_diff > 0)
        if r.settle_time is None:
            assert r.policy_diff[-1] > 0
        else:
            # Q_0 (all ties, so all left) is never optimal: the settle time is 1 if every
            # pi_t with t >= 1 is optimal, else the step after the last non-optimal t
            assert r.settle_time == (1 if bad.size == 0 else int(bad[-1]) + 2)
            assert np.all(r.policy_diff[r.settle_time - 1 :] == 0)


@pytest.mark.slow
def test_policy_diff_ends_at_zero_in_most_runs_at_default_settings() -> None:
    """Default settings (S=4, gamma=0.98, epsilon=0.15, alpha=0.1), T = 1e5: PolicyDiff(T) = 0
    in at least 15 of 20 seeded runs.

    Failure probability: in 400 runs per variant with other seeds (SeedSequence(987654)),
    PolicyDiff(1e5) was 0 in 399, so the per-run failure rate is about 0.0025 (95% upper
    bound 0.014). Runs are independent, so this test fails with probability
    P(Binomial(20, 0.014) >= 6) < 1e-6 even at that upper bound (about 1e-11 at 0.0025).
    It is seeded, so it either always passes or always fails for a given code version.
    """
    T = 100_000
    for variant in ("standard", "uniform-reward"):
        m = model(variant=variant)
        finals = [
            ceopo.run(m, 0.15, 0.1, T, np.array([T]), seq).policy_diff[-1]
            for seq in np.random.SeedSequence(2024).spawn(20)
        ]
        assert sum(f == 0 for f in finals) >= 15, (variant, finals)


@pytest.mark.slow
def test_q_error_shrinks_over_a_run() -> None:
    T = 100_000
    grid = np.array([10, 100, 1_000, T])
    errors = np.array(
        [
            ceopo.run(model(), 0.15, 0.1, T, grid, seq).q_error
            for seq in np.random.SeedSequence(1).spawn(6)
        ]
    )
    assert np.median(errors[:, -1]) < 0.5 < np.median(errors[:, 0])


def test_bad_times_are_refused() -> None:
    with pytest.raises(ValueError, match="record_times"):
        ceopo.run(model(), 0.1, 0.1, 10, np.array([5, 3]), np.random.SeedSequence(0))
    with pytest.raises(ValueError, match="record_times"):
        ceopo.run(model(), 0.1, 0.1, 10, np.array([11]), np.random.SeedSequence(0))


def test_a_solve_that_does_not_settle_is_a_run_error(monkeypatch) -> None:
    """The kernel reports the step at which policy iteration failed; ``run`` raises RunError."""
    monkeypatch.setattr(ceopo, "_run_chunk", lambda *args: args[-1]._replace(failed_at=7))
    with pytest.raises(RunError, match="did not settle at step 7"):
        ceopo.run(model(), 0.1, 0.1, 10, np.array([10]), np.random.SeedSequence(0))


_PEAKS = """
import json, tracemalloc
import numpy as np
from orlcli.algos import ceopo
from orlcli.envs.riverswim import noisy_pair, riverswim_model
P, R = riverswim_model(4)
m = ceopo.true_model(P, R, 0.98, noisy_pair(4, "standard"))
peaks = []
for T in (200_000, 1_000_000):
    grid = np.unique(np.round(np.geomspace(1, T, 200)).astype(np.int64))
    tracemalloc.start()
    ceopo.run(m, 0.15, 0.1, T, grid, np.random.SeedSequence(0))
    peaks.append(tracemalloc.get_traced_memory()[1])
    tracemalloc.stop()
print(json.dumps(peaks))
"""


@pytest.mark.slow
def test_memory_does_not_grow_with_the_horizon() -> None:
    """Peak traced allocations of a run are the same at T = 2e5 and T = 1e6 (chunk + grid).

    Measured in a fresh interpreter: tracemalloc counts every thread's allocations, and
    other tests leave threads running (the session's Dask cluster).
    """
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _PEAKS], capture_output=True, text=True, timeout=300, check=True
    )
    peaks = json.loads(done.stdout)
    assert peaks[1] <= 1.05 * peaks[0] + 4096, peaks


@pytest.mark.slow
def test_uniform_reward_run_sees_varying_rewards_at_L_right_only() -> None:
    T = 50_000
    L, right = 3, 1
    noisy = ceopo.run(
        model(variant="uniform-reward"), 0.15, 0.1, T, np.array([T]), np.random.SeedSequence(8)
    )
    plain = ceopo.run(model(), 0.15, 0.1, T, np.array([T]), np.random.SeedSequence(8))
    n = noisy.visits[L, right]
    assert n > 1_000
    mean = noisy.reward_sums[L, right] / n
    assert mean != 1.0 and abs(mean - 1.0) <= 5 * np.sqrt(1 / 3 / n)
    assert plain.reward_sums[L, right] == plain.visits[L, right]  # exactly 1 per visit
    for result in (noisy, plain):  # every other pair pays its mean exactly
        other = result.reward_sums.copy()
        other[L, right] = 0.0
        expected = np.zeros((4, 2))
        expected[0, 0] = 0.05 * result.visits[0, 0]
        np.testing.assert_allclose(other, expected, rtol=1e-12)


# --- the ReturnLoss value cache -------------------------------------------------------------


def folded_model(S: int = 70, seed: int = 5) -> tuple[ceopo.TrueModel, np.ndarray]:
    """An S-state MDP whose reachable states are {0..5} and {64..69}: the states a bit mask
    folded at 64 bits mixes up (1 << 66 wraps to 1 << 2). From a reachable state both actions
    jump to random reachable states with random rewards; the other states are never visited,
    so the greedy policy keeps its tie-break (left) there and changes only where keys fold."""
    rng = np.random.default_rng(seed)
    reach = np.r_[0:6, 64:S]
    P = np.zeros((S, 2, S))
    R = np.zeros((S, 2))
    for s in range(S):
        P[s, :, s] = 1.0  # unreachable: a self-loop paying 0 under both actions
    for s in reach:
        for a in range(2):
            P[s, a] = 0.0
            P[s, a, reach] = rng.dirichlet(np.ones(reach.size))
            R[s, a] = rng.random()
    return ceopo.true_model(P, R, 0.9), reach


def test_return_loss_is_exact_above_the_cache_limit_where_bit_keys_would_alias() -> None:
    """S = 70: ReturnLoss at every recorded step equals a direct evaluation of the greedy
    policy on the true model, and the plain reference loop, although many consecutive
    greedy policies differ only where a 64-bit mask would give them the same key."""
    S, T = 70, 300
    m, reach = folded_model(S)
    assert ceopo.cache_size(S, 2) == 0  # the uncached path
    every = np.arange(1, T + 1)
    seq = np.random.SeedSequence(11)
    r = ceopo.run(m, 0.3, 0.1, T, every, seq, snapshot_times=every)
    policies = np.array([r.snapshots[t]["q"].argmax(axis=1) for t in every])
    folded = [int(np.bitwise_or.reduce(pi << (np.arange(S) % 64))) for pi in policies]
    aliased = sum(
        folded[k] == folded[k - 1] and not np.array_equal(policies[k], policies[k - 1])
        for k in range(1, T)
    )
    assert aliased >= 5  # the case the folded key got wrong does happen, often
    expected = []
    for pi in policies:
        _, q_pi = policy_evaluation(m.P, m.R, m.gamma, pi)
        expected.append(m.q_star[0, 1] - q_pi[0, 1])
    expected = np.array(expected)
    assert np.ptp(expected) > 0.1  # the policies' values do differ
    np.testing.assert_allclose(r.return_loss, np.maximum(expected, 0.0), rtol=0, atol=1e-9)
    slow = reference_run(m, 0.3, 0.1, T, every, seq)
    np.testing.assert_array_equal(slow["counts"], r.counts)
    np.testing.assert_allclose(slow["return_loss"], r.return_loss, rtol=0, atol=1e-9)


def test_policy_keys_are_distinct_and_the_cache_is_bounded() -> None:
    for S, A in ((10, 2), (6, 3)):
        grids = np.meshgrid(*[np.arange(A)] * S, indexing="ij")
        policies = np.stack([g.ravel() for g in grids], axis=1).astype(np.int64)
        keys = {ceopo.policy_key(pi, A) for pi in policies}
        assert keys == set(range(A**S))  # one slot per policy, no two alike
        assert ceopo.cache_size(S, A) == A**S
    assert ceopo.cache_size(16, 2) == 1 << 16
    assert ceopo.cache_size(17, 2) == ceopo.cache_size(65, 2) == ceopo.cache_size(11, 3) == 0
