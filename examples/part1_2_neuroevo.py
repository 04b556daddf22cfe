"""Assignment part 1.2 in one command: CMA-ES neuroevolution on CartPole, with and without bias.

Run: ``python examples/part1_2_neuroevo.py [OUT_DIR]``. It prints the network's source
(part 1.2.1 asks for the snippet), then runs

    orl neuroevo --compare --trials 10 --test-episodes 100 --seed 2025 --out OUT_DIR --force

which answers part 1.2.2. In OUT_DIR (default ``runs/part1_2-neuroevo``) it writes:

- ``trials.csv``: per trial, the evaluations to the first 500-step episode and the test
  from 100 random starts;
- ``summary.json``: ``by_architecture`` (means and medians with 95% CIs) and
  ``comparison`` (Mann-Whitney U tests and a short reading);
- ``curves.png``, ``distributions.png`` and ``policies/*.json``, one per trial.

docs/neuroevo.md explains the protocol and why the bias-free network is faster.
"""

from __future__ import annotations

import inspect
import shutil
import subprocess
import sys


def orl_launcher() -> list[str]:
    """The ``orl`` console script if it is on PATH, else the same entry point through Python."""
    orl = shutil.which("orl")
    return [orl] if orl else [sys.executable, "-c", "from orlcli.cli.app import main; main()"]


def main() -> int:
    from orlcli.policies.mlp import MLPPolicy

    print("# The policy network (orlcli/policies/mlp.py)")
    print(inspect.getsource(MLPPolicy))
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part1_2-neuroevo"
    launcher = orl_launcher()
    command = [
        *launcher,
        "neuroevo",
        "--compare",
        "--trials",
        "10",
        "--test-episodes",
        "100",
        "--seed",
        "2025",
        "--out",
        out,
        "--force",
    ]
    print("$", " ".join(["orl", *command[len(launcher) :]]))
    return subprocess.call(command)


if __name__ == "__main__":
    raise SystemExit(main())
