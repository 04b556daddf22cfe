"""Benchmark of `orl riverswim`: the compiled exact loop against a straightforward implementation.

Run: ``python bench/bench_riverswim.py`` (add ``--multi`` to also time the full
two-variant, 10-run, 1e6-step experiment on all cores).

- **ours**: one CE-OPO run of ``--horizon`` steps (default 1e6) at the default settings
  (S=4, gamma=0.98, epsilon=0.15, alpha=0.1, recording log:200), with the exact
  per-step re-solve (warm-started policy iteration) and all metrics, compiled with
  numba. Compilation is excluded (a warm-up run first); the median of ``--repeat``
  runs is reported (timings here are noisy).
- **baseline**: the same algorithm written plainly in numpy: at every step rebuild
  P^ and R^ from the counts and solve the empirical MDP by cold-start value iteration
  (``orlcli.mdp.finite.value_iteration`` from Q = 0, tolerance ``--baseline-tol``).
  It is timed on ``--baseline-steps`` steps and its throughput extrapolated.
- **memory**: peak traced allocations (tracemalloc) of one run at two horizons; it must
  not grow with the horizon.

Targets (docs/riverswim.md, "Performance"): ours <= 2 s per 1e6 steps, and >= 1000x the
baseline's throughput.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import tracemalloc

import numpy as np

from orlcli.algos import ceopo
from orlcli.envs.riverswim import noisy_pair, riverswim_model
from orlcli.experiments.riverswim import RecordSpec, RiverSwimConfig, run_riverswim
from orlcli.mdp.finite import greedy, policy_evaluation, value_iteration
from orlcli.parallel import default_workers

S, GAMMA, EPSILON, ALPHA = 4, 0.98, 0.15, 0.1


def model(variant: str = "standard") -> ceopo.TrueModel:
    P, R = riverswim_model(S)
    return ceopo.true_model(P, R, GAMMA, noisy_pair(S, variant))


def ours(horizon: int, seed: int) -> float:
    m = model()
    grid = RecordSpec(log=200).times(horizon)
    started = time.perf_counter()
    ceopo.run(m, EPSILON, ALPHA, horizon, grid, np.random.SeedSequence(seed))
    return time.perf_counter() - started


def baseline(steps: int, horizon: int, tol: float, seed: int) -> float:
    """The straightforward loop: numpy model rebuild + cold-start value iteration every step."""
    m = model()
    record = set(RecordSpec(log=200).times(horizon).tolist())
    rng = np.random.default_rng(seed)
    counts = np.zeros((S, 2, S))
    rsum = np.zeros((S, 2))
    s = 0
    started = time.perf_counter()
    P_hat, R_hat = ceopo.smoothed_model(counts, rsum, ALPHA)
    Q, _ = value_iteration(P_hat, R_hat, GAMMA, tol=tol)
    for t in range(1, steps + 1):
        a = int(rng.integers(2)) if rng.random() < EPSILON else int(np.argmax(Q[s]))
        nxt = int(rng.choice(S, p=m.P[s, a]))
        counts[s, a, nxt] += 1
        rsum[s, a] += m.R[s, a]
        s = nxt
        P_hat, R_hat = ceopo.smoothed_model(counts, rsum, ALPHA)
        Q, _ = value_iteration(P_hat, R_hat, GAMMA, tol=tol)  # cold start, every step
        if t in record:
            pi = greedy(Q)
            _, q_pi = policy_evaluation(m.P, m.R, GAMMA, pi)
            _ = (np.abs(m.q_star - Q).max(), (pi != m.optimal_policy).sum(), q_pi[0, 1])
    return time.perf_counter() - started


def peak_memory(horizon: int) -> int:
    m = model()
    grid = RecordSpec(log=200).times(horizon)
    tracemalloc.start()
    ceopo.run(m, EPSILON, ALPHA, horizon, grid, np.random.SeedSequence(0))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--baseline-steps", type=int, default=300)
    parser.add_argument("--baseline-tol", type=float, default=1e-10)
    parser.add_argument("--multi", action="store_true", help="also time the 2 x 10 x 1e6 run")
    args = parser.parse_args(argv)

    ours(2_000, 0)  # compile (or load numba's cache)
    times = [ours(args.horizon, seed) for seed in range(args.repeat)]
    t_ours = statistics.median(times)
    ours_rate = args.horizon / t_ours
    t_base = baseline(args.baseline_steps, args.horizon, args.baseline_tol, 0)
    base_rate = args.baseline_steps / t_base
    ratio = ours_rate / base_rate
    per_1e6 = 1e6 / ours_rate

    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
    print(
        f"baseline: cold-start numpy value iteration (tol {args.baseline_tol:g}) every step, "
        f"{args.baseline_steps} steps in {t_base:.2f} s: {base_rate:,.1f} steps/s "
        f"(extrapolated: {1e6 / base_rate / 3600:.1f} h per 1e6 steps)"
    )
    print(
        f"ours:     compiled warm-started policy iteration, exact every step, "
        f"{args.horizon:,} steps in {t_ours:.3f} s (median of {args.repeat}: "
        f"{', '.join(f'{t:.3f}' for t in times)}): {ours_rate:,.0f} steps/s"
    )
    print(f"ratio:    {ratio:,.0f}x")
    small, large = peak_memory(args.horizon // 5), peak_memory(args.horizon)
    print(
        f"memory:   peak traced allocations {small / 2**20:.2f} MiB at T={args.horizon // 5:,}, "
        f"{large / 2**20:.2f} MiB at T={args.horizon:,}"
    )
    ok_time = per_1e6 <= 2.0
    ok_ratio = ratio >= 1000
    ok_memory = large <= 1.1 * small + 2**16
    print(f"target <= 2 s per 1e6 steps: {'met' if ok_time else 'MISSED'} ({per_1e6:.3f} s)")
    print(f"target >= 1000x baseline:    {'met' if ok_ratio else 'MISSED'} ({ratio:,.0f}x)")
    print(f"memory flat in the horizon:  {'met' if ok_memory else 'MISSED'}")

    if args.multi:
        workers = default_workers()
        config = RiverSwimConfig(
            horizon=1_000_000, runs=10, variants=("standard", "uniform-reward"), seed=0
        )
        started = time.perf_counter()
        run_riverswim(config, workers=workers)
        wall = time.perf_counter() - started
        print(f"multi:    2 variants x 10 runs x 1e6 steps on {workers} workers: {wall:.1f} s")
    return 0 if (ok_time and ok_ratio and ok_memory) else 1


if __name__ == "__main__":
    raise SystemExit(main())
