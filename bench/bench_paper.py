"""Benchmark of the engines behind ``orl paper``: episodes per second, and the paper's time.

Each section times one engine on one paper setting, the new path against the one it
replaced, side by side in one run (medians of ``--repeats``), and estimates the
engine's share of the whole paper on ``--workers`` processes. ``--only`` runs some
sections. Timings on a shared machine are noisy: compare the ratio, not the rates.

- ``kernel``: the double-pole kernel's episodes per second on one core, one episode at
  a time with libm against all episodes together, vectorised, on two populations.
- ``random``: one random-search setting (theta_max = 5, ``--cma-trials`` trials).
- ``cma``: one CMA-ES setting of Table 1 (``--sigma0``, ``--cma-trials`` trials of 10000
  episodes, ``--cma-seed``) with pycma (today's engine, without the active update) and
  with the batched engine, each through ``run_doublepole`` on ``--workers``: wall time,
  successes, episodes per second, the speed-up; ``--cma-row K`` also runs the whole
  CMA-ES row (10 settings) with K trials each on the batched engine.
- ``enac``: the eNAC trial loop compiled in one call (``run_nac_trial``, which uses
  ``orlcli.algos.enac_kernel``), with each update's episodes run one at a time and all
  together in the vectorised kernel, against the ask/tell loop it replaced (``run_search``
  over ``EpisodicNAC`` and ``LinearPolicyEvaluator``), on ``--trials`` trials of the
  setting ``--nac alpha:nac_sigma`` (default 0.01:10, which never solves, so every
  trial spends its whole budget); all must give the same trials. The paper's grid,
  5 alphas x 8 sigmas x 500 trials x 10000 episodes, is at most 200M episodes, which
  bounds its time at the compiled rate. ``--grid-trials K`` also runs that grid with K
  trials per setting through ``run_doublepole`` and scales its wall time to 500.

Usage: ``python bench/bench_paper.py [--only kernel,random,cma,enac] [--trials 20] [--repeats 3]
[--workers 2] [--nac 0.01:10] [--grid-trials 0] [--sigma0 1] [--cma-trials 500]
[--cma-seed 2008] [--cma-row 0]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

#: The paper's eNAC grid: alphas x sigmas x trials x budget episodes, at most.
ENAC_GRID_EPISODES = 5 * 8 * 500 * 10_000


def _ask_tell_nac_trial(spec):
    """The eNAC trial as the engine ran it before the compiled loop (the timing baseline)."""
    from orlcli.algos.enac import EpisodicNAC
    from orlcli.algos.search import run_search
    from orlcli.envs import doublepole
    from orlcli.experiments.doublepole import LinearPolicyEvaluator
    from orlcli.seeding import generator

    _opt_seq, noise_seq, _start_seq = np.random.SeedSequence(spec.seed).spawn(3)
    nac = EpisodicNAC(
        np.zeros(doublepole.N_STATE), spec.setting.nac_sigma, spec.setting.value, spec.nac_episodes
    )
    search = run_search(nac, LinearPolicyEvaluator(generator(noise_seq)), spec.budget)
    return (
        search.solved,
        search.evaluations,
        int(search.record_best[0]),
        tuple(float(v) for v in search.x_best[: doublepole.N_STATE]),
        nac.skipped_updates,
    )


def _compiled_nac_trial(spec, vectorised: bool):
    """``run_nac_trial``'s trial, its update's episodes together or one at a time."""
    from orlcli.experiments.doublepole import run_nac_trial

    t = run_nac_trial(spec, vectorised=vectorised)
    return (t.solved, t.episodes, t.best_steps, t.theta_best, t.skipped_updates)


def bench_enac(args: argparse.Namespace) -> None:
    from orlcli.experiments.doublepole import (
        DoublePoleConfig,
        trial_specs,
        warm_up,
    )

    alpha, sigma = (float(v) for v in args.nac.split(":"))
    config = DoublePoleConfig(
        optimizers=("nac",), alpha=(alpha,), nac_sigma=(sigma,), trials=args.trials, seed=args.seed
    )
    specs = trial_specs(config)
    warm_up()
    paths = {
        "ask/tell": ("run_search over EpisodicNAC", _ask_tell_nac_trial),
        "compiled": ("compiled, episode by episode", lambda s: _compiled_nac_trial(s, False)),
        "vectorised": ("compiled, episodes together", lambda s: _compiled_nac_trial(s, True)),
    }
    for _, run in paths.values():  # compile outside the timing
        run(specs[0])
    # episodes per CPU second of this process (and per wall second), each path in turn
    rates: dict[str, list[tuple[float, float]]] = {key: [] for key in paths}
    same = True
    for _ in range(args.repeats):  # interleaved, so all see the same machine load
        trials = {}
        for key, (_, run) in paths.items():
            cpu, wall = time.process_time(), time.perf_counter()
            trials[key] = [run(s) for s in specs]
            n = sum(t[1] for t in trials[key])
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            rates[key].append((n / cpu, n / wall))
        same = same and all(v == trials["ask/tell"] for v in trials.values())
    episodes = sum(t[1] for t in trials["vectorised"])
    cpu_rate = {k: statistics.median(r[0] for r in v) for k, v in rates.items()}
    wall_rate = {k: statistics.median(r[1] for r in v) for k, v in rates.items()}
    print(
        f"eNAC alpha={alpha:g} nac_sigma={sigma:g}: {len(specs)} trials, {episodes:,} episodes, "
        f"median of {args.repeats}; trials identical on all paths: {same}"
    )
    for key, (label, _) in paths.items():
        print(
            f"  {key:10s} ({label:28s}): {cpu_rate[key]:10,.0f} episodes per CPU second "
            f"({wall_rate[key]:,.0f} per wall second)"
        )
    fast = cpu_rate["vectorised"]
    print(
        f"  speed-up over ask/tell: compiled {cpu_rate['compiled'] / cpu_rate['ask/tell']:.1f}x, "
        f"vectorised {fast / cpu_rate['ask/tell']:.1f}x (vectorised/compiled time: "
        f"{cpu_rate['compiled'] / fast:.3f})"
    )
    bound = ENAC_GRID_EPISODES / (fast * args.workers)
    print(
        f"  paper grid (5 x 8 x 500 trials x 10000 episodes = {ENAC_GRID_EPISODES / 1e6:.0f}M "
        f"episodes at most): <= {bound / 60:.1f} min on {args.workers} workers of a core each"
    )
    if args.grid_trials:
        grid = DoublePoleConfig(optimizers=("nac",), trials=args.grid_trials, seed=args.seed)
        result, wall, done = _timed_sweep(grid, args.workers)
        solved = sum(t.solved for t in result.trials)
        print(
            f"  paper grid with {args.grid_trials} trials per setting: {done:,} episodes, "
            f"{solved} solved, {wall:.1f} s on {args.workers} workers ({done / wall:,.0f} "
            f"episodes/s); 500 trials: {wall * 500 / args.grid_trials / 60:.1f} min"
        )


def bench_kernel(args: argparse.Namespace) -> None:
    """The double-pole kernel's rate, one episode at a time against vectorised.

    Two populations: random-search thetas (a few steps each) and CMA-ES-like ones near
    theta* (hundreds of steps, many balancing all 1000), on one core; the two paths must
    give the same episode lengths.
    """
    from orlcli.envs import doublepole
    from orlcli.experiments.doublepole import warm_up

    warm_up()
    rng = np.random.default_rng(args.seed)
    populations = {
        "random-search thetas in [-10, 10]^6": rng.uniform(-10.0, 10.0, (20_000, 6)),
        "thetas near theta* (sd 0.3)": np.array(doublepole.THETA_STAR)
        + rng.normal(0.0, 0.3, (2_000, 6)),
    }
    paths = {
        "scalar (an episode at a time)": False,
        "vectorised (all episodes together)": True,
    }
    print(
        f"kernel, one core, median of {args.repeats}; both paths compute the same episodes "
        "(the transcribed sin and cos in each)"
    )
    for label, thetas in populations.items():
        seconds: dict[str, list[float]] = {name: [] for name in paths}
        lengths = {}
        for _ in range(args.repeats):  # interleaved, so both see the same machine load
            for name, vectorised in paths.items():
                started = time.perf_counter()
                lengths[name] = doublepole.rollout_linear(thetas, vectorised=vectorised)
                seconds[name].append(time.perf_counter() - started)
        steps = int(next(iter(lengths.values())).sum())
        same = all(np.array_equal(v, next(iter(lengths.values()))) for v in lengths.values())
        print(
            f"  {label}: {len(thetas):,} episodes, {steps / len(thetas):.1f} steps each; "
            f"lengths identical: {same}"
        )
        median = {name: statistics.median(v) for name, v in seconds.items()}
        for name in paths:
            print(
                f"    {name:36s}: {len(thetas) / median[name]:12,.0f} episodes/s, "
                f"{steps / median[name]:12,.0f} steps/s"
            )
        base, ours = (median[name] for name in paths)
        print(f"    ratio vectorised/scalar time: {ours / base:.3f} ({base / ours:.1f}x faster)")


def _timed_sweep(config, workers: int):
    """``run_doublepole(config)`` on ``workers``: (result, wall seconds, episodes run)."""
    from orlcli.experiments.doublepole import run_doublepole

    started = time.perf_counter()
    result = run_doublepole(config, workers=workers)
    wall = time.perf_counter() - started
    return result, wall, sum(t.episodes for t in result.trials)


def _cma_setting(engine: str, args: argparse.Namespace):
    """One CMA-ES setting of Table 1 through ``run_doublepole``: (result, wall s, episodes)."""
    from orlcli.experiments.doublepole import DoublePoleConfig

    config = DoublePoleConfig(
        optimizers=("cma",),
        sigma0=(args.sigma0,),
        trials=args.cma_trials,
        seed=args.cma_seed,
        cma_engine=engine,
    )
    return _timed_sweep(config, args.workers)


def bench_cma(args: argparse.Namespace) -> None:
    """One CMA-ES setting with each engine, both without the active update (the paper's).

    The engines draw the same normals for the same trial, but rounding differs and the
    double pole is chaotic, so their trials differ: the success counts are compared by
    Fisher's exact test, not for equality.
    """
    from orlcli.experiments.doublepole import warm_up
    from orlcli.stats import two_proportions

    warm_up()
    runs = {engine: _cma_setting(engine, args) for engine in ("pycma", "batch")}
    print(
        f"CMA-ES sigma0={args.sigma0:g}, {args.cma_trials} trials of 10000 episodes, seed "
        f"{args.cma_seed}, {args.workers} workers, no active update:"
    )
    counts = {}
    for engine, (result, wall, episodes) in runs.items():
        row = result.settings[0]
        counts[engine] = row.successes
        label = {"pycma": "pycma (today's engine)", "batch": "batched (lockstep)"}[engine]
        print(
            f"  {label:24s}: {wall:7.1f} s, {row.successes}/{row.trials} solved (median "
            f"{row.episodes_median_solved} episodes), {episodes:,} episodes, "
            f"{episodes / wall:,.0f} episodes/s, {row.redraws} redraws, {row.fallbacks} fallbacks"
        )
    speedup = runs["pycma"][1] / runs["batch"][1]
    p = two_proportions(counts["batch"], args.cma_trials, counts["pycma"], args.cma_trials)[2]
    print(f"  speed-up: {speedup:.1f}x; success counts: Fisher p = {p:.3g}")
    if args.cma_row:
        from orlcli.experiments.doublepole import DoublePoleConfig

        row = DoublePoleConfig(optimizers=("cma",), trials=args.cma_row, seed=args.cma_seed)
        result, wall, episodes = _timed_sweep(row, args.workers)
        print(
            f"  the CMA-ES row (10 settings x {args.cma_row} trials), batched: {wall:.1f} s, "
            f"{episodes:,} episodes; per setting: "
            + ", ".join(f"{s.value:g}: {s.successes}" for s in result.settings)
        )


def bench_random(args: argparse.Namespace) -> None:
    """One random-search setting of Table 1 (theta_max = 5), its episodes per second."""
    from orlcli.experiments.doublepole import DoublePoleConfig, warm_up

    warm_up()
    config = DoublePoleConfig(
        optimizers=("random",), theta_max=(5.0,), trials=args.cma_trials, seed=args.cma_seed
    )
    result, wall, episodes = _timed_sweep(config, args.workers)
    print(
        f"random search theta_max=5, {args.cma_trials} trials: {wall:.1f} s, "
        f"{result.settings[0].successes} solved, {episodes:,} episodes, "
        f"{episodes / wall:,.0f} episodes/s"
    )


#: The sections, in the order they run; each engine adds its own.
SECTIONS: dict[str, Callable[[argparse.Namespace], None]] = {
    "kernel": bench_kernel,
    "random": bench_random,
    "cma": bench_cma,
    "enac": bench_enac,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=2025)
    parser.add_argument("--nac", default="0.01:10", help="eNAC setting ALPHA:NAC_SIGMA")
    parser.add_argument("--grid-trials", type=int, default=0, help="also run the eNAC grid")
    parser.add_argument("--sigma0", type=float, default=1.0, help="the CMA-ES setting")
    parser.add_argument("--cma-trials", type=int, default=500, help="trials of that setting")
    parser.add_argument("--cma-seed", type=int, default=2008)
    parser.add_argument("--cma-row", type=int, default=0, help="also run the CMA-ES row")
    args = parser.parse_args()
    for name in args.only.split(","):
        SECTIONS[name](args)


if __name__ == "__main__":
    main()
