"""Assignment part 1.1 in one command: check every Gaussian fact and write the figures.

Run: ``python examples/part1_1_gauss.py [OUT_DIR]``. It calls the engine directly
and prints the verdict table; ``orl gauss --dim 5 --samples 1e5 --seed 2025``
does the same with the run directory, CSVs and PNGs.
"""

from __future__ import annotations

import subprocess
import sys


def main() -> int:
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part1_1-gauss"
    command = [
        "orl",
        "gauss",
        "--dim",
        "5",
        "--samples",
        "1e5",
        "--seed",
        "2025",
        "--out",
        out,
        "--force",
    ]
    print("$", " ".join(command))
    return subprocess.call(command)


if __name__ == "__main__":
    raise SystemExit(main())
