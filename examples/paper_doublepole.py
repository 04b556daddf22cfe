"""The paper (Heidrich-Meisner & Igel 2008) end to end: Table 1, Figure 1 and Figure 2.

Run: ``python examples/paper_doublepole.py [OUT_DIR] [TRIALS]``. It runs, into
subdirectories of OUT_DIR (default ``runs/paper``), the commands of docs/paper.md:

    orl doublepole --optimizer random --seed 2008                  -> random/  (Table 1, Fig. 1b)
    orl doublepole --optimizer cma --flat-escape --seed 2008       -> cma/     (Table 1, Fig. 1a)
    orl doublepole --optimizer nac --start-radius 0.1 \\
        --alpha 0.01 --nac-sigma 1 --seed 2008                     -> nac1d/   (Fig. 1d)
    orl landscape                                                  -> fig2/    (Fig. 2)

each with ``--trials TRIALS`` (default 500, the paper's; 50 gives a quick look in about
a tenth of the time). The full eNAC grid (Table 1's NAC row, Fig. 1c) is
``orl doublepole --optimizer nac``; it is left out here because it is the slowest.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path


def orl_launcher() -> list[str]:
    """The ``orl`` console script if it is on PATH, else the same entry point through Python."""
    orl = shutil.which("orl")
    return [orl] if orl else [sys.executable, "-c", "from orlcli.cli.app import main; main()"]


def main() -> int:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/paper")
    trials = sys.argv[2] if len(sys.argv) > 2 else "500"
    sweep = ["--trials", trials, "--seed", "2008"]
    runs = {
        "random": ["doublepole", "--optimizer", "random", *sweep],
        "cma": ["doublepole", "--optimizer", "cma", "--flat-escape", *sweep],
        "nac1d": [
            "doublepole",
            "--optimizer",
            "nac",
            "--start-radius",
            "0.1",
            "--alpha",
            "0.01",
            "--nac-sigma",
            "1",
            *sweep,
        ],
        "fig2": ["landscape"],
    }
    launcher = orl_launcher()
    for name, args in runs.items():
        command = [*args, "--out", str(out / name), "--force"]
        print("$ orl", " ".join(command), flush=True)
        code = subprocess.call([*launcher, *command])
        if code != 0:
            return code
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
