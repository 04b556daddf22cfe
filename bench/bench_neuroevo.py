"""Benchmark of ``orl neuroevo``: batched CartPole evaluation vs the notebook's loop; a full run.

Part 1 runs the same episodes (same networks, same reset seeds) two ways, side by side:

- the notebook's loop: one ``gymnasium.make("CartPole-v1")`` env and one torch forward
  per step (float32 module, as the notebook builds it);
- the batched path of ``orl neuroevo``: start states from gymnasium's seeding, then one
  compiled call for the whole batch (``orlcli.envs.cartpole.rollout_mlp``).

It checks that both give the same episode lengths, and prints env+policy steps per
second of each and their ratio (target >= 20x). Part 2 times
``orl neuroevo --compare --trials 10`` as a subprocess (target < 120 s on 2 cores).

Usage: ``python bench/bench_neuroevo.py [--episodes 200] [--skip-cli]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def notebook_loop(params: np.ndarray, bias: bool, seeds: list[int]) -> tuple[list[int], float]:
    import gymnasium as gym
    import torch

    from orlcli.policies.mlp import MLPPolicy

    torch.set_num_threads(1)
    env = gym.make("CartPole-v1")
    policies = [MLPPolicy(bias=bias, dtype=torch.float32).set_vector(p) for p in params]
    lengths = []
    started = time.perf_counter()
    for policy, seed in zip(policies, seeds, strict=True):
        obs, _ = env.reset(seed=seed)
        steps = 0
        while True:
            with torch.no_grad():
                out = policy(torch.from_numpy(obs))
            obs, _, terminated, truncated, _ = env.step(int(out.item() > 0))
            steps += 1
            if terminated or truncated:
                break
        lengths.append(steps)
    return lengths, time.perf_counter() - started


def batched(params: np.ndarray, bias: bool, seeds: list[int], min_time: float = 1.0):
    from orlcli.envs import cartpole

    repeats, started = 0, time.perf_counter()
    while True:
        lengths = cartpole.rollout_mlp(params, bias, cartpole.reset_states(seeds))
        repeats += 1
        elapsed = time.perf_counter() - started
        if elapsed >= min_time:
            return lengths.tolist(), elapsed / repeats


def workload(episodes: int) -> tuple[np.ndarray, list[int]]:
    """Half random networks (short episodes), half a solution (long episodes), as in a run."""
    from orlcli.experiments import neuroevo as ne

    spec = ne.trial_specs(ne.NeuroevoConfig(bias=False, trials=1, seed=1, test_episodes=1))[0]
    solution = np.array(ne.run_trial(spec).vector)
    rng = np.random.default_rng(0)
    half = episodes // 2
    params = np.vstack([rng.normal(0, 0.5, (episodes - half, 25)), np.tile(solution, (half, 1))])
    seeds = rng.integers(0, 2**32, episodes).tolist()
    return params, seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--skip-cli", action="store_true")
    args = parser.parse_args()

    from orlcli.envs import cartpole

    t0 = time.perf_counter()
    cartpole.rollout_mlp(np.zeros((1, 25)), False, np.zeros((1, 4)), 1)
    print(f"kernel compile or cache load: {time.perf_counter() - t0:.2f} s (excluded below)")
    params, seeds = workload(args.episodes)
    slow, t_slow = notebook_loop(params, False, seeds)
    fast, t_fast = batched(params, False, seeds)
    steps = sum(slow)
    if slow != fast:
        mismatches = sum(a != b for a, b in zip(slow, fast, strict=True))
        print(f"WARNING: {mismatches} episodes differ between the two paths")
    else:
        print(f"episode lengths identical on all {len(slow)} episodes ({steps} steps)")
    rate_slow, rate_fast = steps / t_slow, steps / t_fast
    print(f"notebook loop (gymnasium env + torch forward per step): {rate_slow:12,.0f} steps/s")
    print(f"batched kernel (one compiled call per batch):           {rate_fast:12,.0f} steps/s")
    print(f"speed-up: {rate_fast / rate_slow:,.0f}x (target >= 20x)")

    if not args.skip_cli:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [
                str(Path(sys.executable).parent / "orl"),
                "neuroevo",
                "--compare",
                "--trials",
                "10",
                "--seed",
                "1",
                "--quiet",
                "--out",
                str(Path(tmp) / "run"),
            ]
            started = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - started
            status = "ok" if done.returncode == 0 else f"FAILED ({done.returncode})"
            print(
                f"orl neuroevo --compare --trials 10: {wall:.1f} s wall, {status} (target < 120 s)"
            )
            if done.returncode != 0:
                print(done.stderr)


if __name__ == "__main__":
    main()
