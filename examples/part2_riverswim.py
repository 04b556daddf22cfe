"""Assignment part 2 in one command: CE-OPO on 4-state RiverSwim, parts (i), (ii) and (iii).

Run: ``python examples/part2_riverswim.py [OUT_DIR]``. It runs

    orl riverswim --variant standard --variant uniform-reward --horizon 1e6 --runs 10 \
        --seed 2025 --out OUT_DIR --force

which writes, in OUT_DIR (default ``runs/part2-riverswim``):

- ``q_error.png``, ``policy_diff.png``, ``return_loss.png``: the three metrics of part (i)
  against t for the standard MDP and, overlaid, the uniform-reward variant of part (ii);
- ``metrics.csv``: every recorded value of every run;
- ``summary.json``: Q*, pi*, the final values per variant and the part (iii) comparison
  (confidence intervals, Welch and Mann-Whitney tests, and a sentence saying whether the
  difference is meaningful), which is also printed as tables.

It takes about 10-20 s on 2 cores. ``orl`` must be installed (``pip install -e .``); if the
console script is not on PATH, the same entry point runs through this interpreter.
"""

from __future__ import annotations

import shutil
import subprocess
import sys


def main() -> int:
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part2-riverswim"
    orl = (
        [shutil.which("orl")]
        if shutil.which("orl")
        else [sys.executable, "-c", "from orlcli.cli.app import main; main()"]
    )
    args = [
        "riverswim",
        "--variant", "standard",
        "--variant", "uniform-reward",
        "--horizon", "1e6",
        "--runs", "10",
        "--seed", "2025",
        "--out", out,
        "--force",
    ]  # fmt: skip
    print("$ orl", " ".join(args))
    return subprocess.call([*orl, *args])


if __name__ == "__main__":
    raise SystemExit(main())
