"""Assignment part 3 (reward shaping): the shaped RiverSwim reward, verified, then learning.

Run: ``python examples/part3_shaping.py [OUT_DIR]``. It derives R' for 6-state RiverSwim,
gamma = 0.98, Phi(s) = s/2 (s = 1..6) with the library, prints it beside the closed forms
of docs/shape.md, checks (i) and (ii) numerically, and then runs
``orl shape --states 6 --phi s/2 --learn`` for the run directory, CSVs and figures.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from orlcli.envs.riverswim import riverswim_model
from orlcli.mdp.shaping import optimal_value, shaped_reward, verify_shaping


def closed_form(s: int) -> tuple[float, float]:
    """R'(s, left), R'(s, right) worked out by hand for Phi(s) = s/2, gamma = 0.98."""
    if s == 1:
        return 0.05 + 0.98 * 0.5 - 0.5, 0.98 * (0.6 * 0.5 + 0.4 * 1.0) - 0.5
    left = 0.98 * (s - 1) / 2 - s / 2
    if s == 6:
        return left, 1.0 + 0.98 * (0.6 * 3.0 + 0.4 * 2.5) - 3.0
    return left, 0.98 * (s + 0.35) / 2 - s / 2


def main() -> int:
    gamma, S = 0.98, 6
    P, R = riverswim_model(S)
    phi = np.arange(1, S + 1) / 2  # Phi(s) = s/2, states numbered 1..6 as in the course
    shaped = shaped_reward(P, R, gamma, phi)
    print("(iii) 6-state RiverSwim, gamma = 0.98, Phi(s) = s/2, s = 1..6")
    print(f"{'s':>2} {'Phi':>5} {'R(left)':>8} {'R(right)':>9} {'Rp(left)':>9} {'Rp(right)':>10}")
    for s in range(1, S + 1):
        left, right = shaped[s - 1]
        assert np.allclose([left, right], closed_form(s), atol=1e-12)
        print(
            f"{s:>2} {phi[s - 1]:>5} {R[s - 1, 0]:>8} {R[s - 1, 1]:>9} {left:>9.4f} {right:>10.4f}"
        )
    check = verify_shaping(P, R, gamma, phi)
    print(
        f"(i)  optimal policy sets coincide: {check.policy_invariant} "
        f"(max gap difference {check.action_gap_max_difference:.1e})"
    )
    print(f"(ii) max |V*_M' - (V*_M - Phi)| = {check.value_identity_max_error:.1e}")
    hindsight = verify_shaping(P, R, gamma, optimal_value(P, R, gamma))
    print(f"     with Phi = V*_M: max |V*_M'| = {hindsight.shaped_value_max_abs:.1e}")
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part3-shape"
    command = [
        "orl",
        "shape",
        "--states",
        "6",
        "--phi",
        "s/2",
        "--learn",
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
