"""Benchmark of the double-pole kernel: batched compiled episodes vs a pure-Python loop.

Both paths run the same episodes (random-search thetas drawn uniformly from
[-10, 10]^6, as in the paper's random weight guessing, plus theta*, which balances
all 1000 steps), side by side in one run:

- the baseline: one episode at a time in plain Python floats and the ``math``
  module, the same dynamics in the same order of operations as the kernel (so the
  episode lengths must agree exactly, even on the chaotic theta*);
- ours: ``orlcli.envs.doublepole.rollout_linear``, the whole population in one
  compiled call.

Each of ``--repeats`` rounds times both paths, one after the other; the script prints
the median episodes (and steps) per second of each, their ratio, and whether the
episode lengths are identical.

``--setting cma:1`` (or ``random:5``, ``nac:0.1:1`` for alpha and nac_sigma) then times
one Table-1 setting end to end through the engine: ``--trials`` trials (500) with the
paper's 10000-episode budget on ``--workers`` processes (all cores), against the
target of 5 minutes per setting on this 2-core machine (docs/paper.md).

Usage: ``python bench/bench_doublepole.py [--episodes 2000] [--repeats 5] [--seed 0]
[--setting cma:1 --trials 500 --workers 2]``
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

# The constants of the authors' simulator, Shark's DoublePole with gravity -9.81 (the paper's);
# the baseline must not call the kernel.
GRAVITY = -9.81
MASSCART = 1.0
MASSPOLE_1, LENGTH_1 = 0.1, 0.5
MASSPOLE_2, LENGTH_2 = 0.01, 0.05
MUC, MUP = 5e-4, 2e-6
TAU = 0.01
SCALE = (4.8, 2.0, 0.52, 2.0, 0.52, 2.0)
START = (0.0, 0.0, math.pi / 180.0, 0.0, 0.0, 0.0)


def _derivatives(force: float, y: list[float]) -> list[float]:
    """ds/dt, in the kernel's (the simulator's) order of operations."""
    costheta_1, sintheta_1 = math.cos(y[2]), math.sin(y[2])
    gsintheta_1 = GRAVITY * sintheta_1
    costheta_2, sintheta_2 = math.cos(y[4]), math.sin(y[4])
    gsintheta_2 = GRAVITY * sintheta_2
    ml_1 = LENGTH_1 * MASSPOLE_1
    ml_2 = LENGTH_2 * MASSPOLE_2
    temp_1 = MUP * y[3] / ml_1
    temp_2 = MUP * y[5] / ml_2
    fi_1 = (ml_1 * y[3] * y[3] * sintheta_1) + (
        0.75 * MASSPOLE_1 * costheta_1 * (temp_1 + gsintheta_1)
    )
    fi_2 = (ml_2 * y[5] * y[5] * sintheta_2) + (
        0.75 * MASSPOLE_2 * costheta_2 * (temp_2 + gsintheta_2)
    )
    mi_1 = MASSPOLE_1 * (1.0 - (0.75 * costheta_1 * costheta_1))
    mi_2 = MASSPOLE_2 * (1.0 - (0.75 * costheta_2 * costheta_2))
    sgn = 1.0 if y[1] > 0.0 else (-1.0 if y[1] < 0.0 else 0.0)
    xddot = (force - MUC * sgn + fi_1 + fi_2) / (mi_1 + mi_2 + MASSCART)
    th1ddot = -0.75 * (xddot * costheta_1 + gsintheta_1 + temp_1) / LENGTH_1
    th2ddot = -0.75 * (xddot * costheta_2 + gsintheta_2 + temp_2) / LENGTH_2
    return [y[1], xddot, y[3], th1ddot, y[5], th2ddot]


def _rk4(force: float, y: list[float]) -> list[float]:
    hh, h6 = TAU * 0.5, TAU / 6.0
    dydx = _derivatives(force, y)
    dyt = _derivatives(force, [y[i] + hh * dydx[i] for i in range(6)])
    dym = _derivatives(force, [y[i] + hh * dyt[i] for i in range(6)])
    yt = [y[i] + TAU * dym[i] for i in range(6)]
    dym = [dym[i] + dyt[i] for i in range(6)]
    dyt = _derivatives(force, yt)
    return [y[i] + h6 * (dydx[i] + dyt[i] + 2.0 * dym[i]) for i in range(6)]


def python_episode(theta: list[float], max_steps: int = 1000) -> int:
    """Steps balanced by the linear policy ``theta``: the one-episode-at-a-time baseline."""
    y = list(START)
    for t in range(1, max_steps + 1):
        a = 0.0
        for i in range(6):
            a += theta[i] * (y[i] / SCALE[i])
        force = (a - 0.5) * 20.0
        y = _rk4(force, _rk4(force, y))
        inside = -2.4 <= y[0] <= 2.4 and -0.628329 <= y[2] <= 0.628329
        if not (inside and -0.628329 <= y[4] <= 0.628329):
            return t
    return max_steps


def time_python(thetas: np.ndarray) -> tuple[list[int], float]:
    rows = thetas.tolist()
    started = time.perf_counter()
    lengths = [python_episode(t) for t in rows]
    return lengths, time.perf_counter() - started


def time_kernel(thetas: np.ndarray, min_time: float = 0.2) -> tuple[list[int], float]:
    """Seconds per batched call (calls repeated until ``min_time`` has passed)."""
    from orlcli.envs.doublepole import rollout_linear

    calls, started = 0, time.perf_counter()
    while True:
        lengths = rollout_linear(thetas)
        calls += 1
        elapsed = time.perf_counter() - started
        if elapsed >= min_time:
            return lengths.tolist(), elapsed / calls


def workload(episodes: int, seed: int) -> np.ndarray:
    """``episodes - 1`` random-search thetas, uniform in [-10, 10]^6, then theta*."""
    from orlcli.envs.doublepole import THETA_STAR

    rng = np.random.default_rng(seed)
    return np.vstack([rng.uniform(-10.0, 10.0, (episodes - 1, 6)), THETA_STAR])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--setting", default=None, help="cma:SIGMA0, random:THETA_MAX, nac:A:S")
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--flat-escape", action="store_true", help="CMA-ES flat-fitness escape")
    args = parser.parse_args()

    from orlcli.envs.doublepole import rollout_linear

    t0 = time.perf_counter()
    rollout_linear(np.zeros((1, 6)))
    print(f"kernel compile or cache load: {time.perf_counter() - t0:.2f} s (excluded below)")

    thetas = workload(args.episodes, args.seed)
    t_slow, t_fast = [], []
    for _ in range(args.repeats):  # interleaved, so both see the same machine load
        slow, seconds = time_python(thetas)
        t_slow.append(seconds)
        fast, seconds = time_kernel(thetas)
        t_fast.append(seconds)

    steps = sum(slow)
    n = len(thetas)
    if slow == fast:
        print(f"episode lengths identical on all {n} episodes ({steps} steps, theta* = {slow[-1]})")
    else:
        bad = sum(a != b for a, b in zip(slow, fast, strict=True))
        print(f"WARNING: {bad} of {n} episode lengths differ between the two paths")
    med_slow, med_fast = statistics.median(t_slow), statistics.median(t_fast)
    print(f"median of {args.repeats} repeats, {n} episodes each:")
    print(
        f"pure-Python loop (floats + math, one episode at a time): {n / med_slow:12,.0f} episodes/s"
        f"  {steps / med_slow:14,.0f} steps/s"
    )
    print(
        f"batched kernel (rollout_linear, one compiled call):      {n / med_fast:12,.0f} episodes/s"
        f"  {steps / med_fast:14,.0f} steps/s"
    )
    print(f"speed-up: {med_slow / med_fast:,.0f}x")
    if args.setting:
        time_setting(args.setting, args.trials, args.workers, args.seed, args.flat_escape)


#: The target for one Table-1 setting (500 trials, 10000 episodes each; docs/paper.md).
TARGET_S = 300.0


def time_setting(
    text: str, trials: int, workers: int | None, seed: int, flat_escape: bool = False
) -> None:
    """One Table-1 setting through ``run_doublepole``, timed end to end."""
    from orlcli.experiments.doublepole import DoublePoleConfig, run_doublepole
    from orlcli.parallel import default_workers

    name, *values = text.split(":")
    lists = {
        "cma": lambda v: {"sigma0": (float(v[0]),)},
        "random": lambda v: {"theta_max": (float(v[0]),)},
        "nac": lambda v: {"alpha": (float(v[0]),), "nac_sigma": (float(v[1]),)},
    }[name](values)
    config = DoublePoleConfig(
        optimizers=(name,), trials=trials, seed=seed, flat_escape=flat_escape, **lists
    )
    n_workers = workers or default_workers()
    started = time.perf_counter()
    result = run_doublepole(config, workers=n_workers)
    wall = time.perf_counter() - started
    row = result.settings[0]
    episodes = sum(t.episodes for t in result.trials)
    print(
        f"setting {row.label}: {trials} trials, budget {config.budget}, {n_workers} workers: "
        f"{wall:.1f} s wall, {row.successes}/{trials} solved, {episodes:,} episodes"
    )
    print(f"target {TARGET_S:.0f} s per setting: {wall / TARGET_S:.2f} of it")


if __name__ == "__main__":
    main()
