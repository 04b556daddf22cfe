"""Benchmark of the animations: a 500-step CartPole GIF and a 1000-step double-pole GIF.

Targets: the CartPole GIF (50 fps) in at most 10 s, the
double-pole GIF (theta*, 20 s of balancing) in at most 20 s, each file under 5 MB. The
times are the whole path ``--render`` takes: drawing every frame on one Agg figure,
the shared palette, Pillow's GIF encoder. The episode itself (the compiled kernel) is
timed apart; it is milliseconds once numba's cache is warm.

Usage: ``python bench/bench_animation.py [--repeat 3] [--mp4]`` (``--mp4`` also times an
MP4 of each, when an ffmpeg binary is on PATH).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

TARGETS = {"cartpole": 10.0, "doublepole": 20.0}


def episodes():
    from orlcli.envs import doublepole as dp
    from orlcli.experiments.replay import cartpole_episode, doublepole_episode

    balancer = np.zeros(25)  # a PD law in one hidden unit: balances every start tried
    balancer[0:4] = (0.05, 0.2, 1.0, 0.3)
    balancer[20] = 1.0
    started = time.perf_counter()
    cart = cartpole_episode(balancer, False, 7)
    double = doublepole_episode(np.array(dp.THETA_STAR))
    print(f"episodes (kernels): {time.perf_counter() - started:.3f} s", file=sys.stderr)
    assert cart.length == 500
    assert double.length == 1000
    return {"cartpole": cart, "doublepole": double}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each (best kept)")
    parser.add_argument("--mp4", action="store_true", help="also an MP4 (needs ffmpeg)")
    args = parser.parse_args()

    from orlcli.output.animation import MAX_BYTES, animation_bytes, ffmpeg_binary

    failed = False
    suffixes = [".gif"] + ([".mp4"] if args.mp4 and ffmpeg_binary() else [])
    for name, episode in episodes().items():
        for suffix in suffixes:
            times = []
            for _ in range(args.repeat):
                started = time.perf_counter()
                data, info = animation_bytes(episode, suffix)
                times.append(time.perf_counter() - started)
            best = min(times)
            ok = best <= TARGETS[name] and len(data) < MAX_BYTES
            failed |= not ok
            print(
                f"{name:10s} {suffix}: {info.frames} frames {info.width}x{info.height} at "
                f"{info.fps:g} fps, {len(data) / 1e6:.2f} MB, best {best:.2f} s of "
                f"{', '.join(f'{t:.2f}' for t in times)} (target {TARGETS[name]:g} s, "
                f"< 5 MB): {'ok' if ok else 'MISSED'}"
            )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
