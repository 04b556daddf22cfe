"""Assignment part 2 from Python: CE-OPO on 4-state RiverSwim, parts (i), (ii) and (iii).

Run: ``python examples/part2_riverswim.py [OUT_DIR]``. It runs the ``orl riverswim``
engine for both variants, 10 runs of 10^6 steps each, seed 2025, on all cores; prints Q*
and pi*, each variant's final metrics and the part (iii) comparison; and writes to OUT_DIR
(default ``runs/part2-riverswim``) the files

    orl riverswim --variant standard --variant uniform-reward --horizon 1e6 --runs 10 \\
        --seed 2025

writes, with the same numbers:

- ``q_error.png``, ``policy_diff.png``, ``return_loss.png``: the three metrics of part (i)
  against t for the standard MDP and, overlaid, the uniform-reward variant of part (ii);
- ``metrics.csv``: every recorded value of every run.

(The CLI adds ``summary.json``, with confidence intervals, Welch and Mann-Whitney tests, and
the resume log ``trials.jsonl``.) It takes about 10-20 s on 2 cores.
"""

from __future__ import annotations

import sys

from orlcli.experiments.riverswim import RiverSwimConfig, run_riverswim
from orlcli.output.figures_riverswim import figures
from orlcli.output.writers import write_result
from orlcli.parallel import default_workers


def main() -> int:
    config = RiverSwimConfig(
        variants=("standard", "uniform-reward"), horizon=1_000_000, runs=10, seed=2025
    )
    result = run_riverswim(config, workers=default_workers())
    print("Q* of 4-state RiverSwim, gamma = 0.98 (state 1 = left bank):")
    for s, (left, right) in enumerate(result.q_star, start=1):
        best = result.optimal_policy[s - 1]
        print(f"  state {s}: Q*(left) = {left:.4f}, Q*(right) = {right:.4f}, pi* = {best}")
    results = result.results()
    for name, variant in results["variants"].items():
        final = ", ".join(f"{m} {v:.4g}" for m, v in variant["final"].items())
        print(f"{name} at T = 1e6, means over {config.runs} runs: {final}")
    for row in results["comparison"]["rows"]:
        print(row["statement"])
    print(results["comparison"]["statement"])
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part2-riverswim"
    write_result(out, result, figures)
    print(f"wrote metrics.csv and the figures to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
