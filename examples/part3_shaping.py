"""Assignment part 3 (reward shaping): the shaped RiverSwim reward, verified, then learning.

Run: ``python examples/part3_shaping.py [OUT_DIR]``. It runs the ``orl shape`` engine from
Python for 6-state RiverSwim, gamma = 0.98, Phi(s) = s/2 (s = 1..6), prints R' beside the
closed forms of docs/shape.md, checks (i) and (ii), and writes the CSVs and figures of
``orl shape --states 6 --phi s/2 --learn --seed 2025`` to OUT_DIR (default runs/part3-shape).
"""

from __future__ import annotations

import sys

import numpy as np

from orlcli.experiments.shape import ShapeConfig, run_shape
from orlcli.output.figures_shape import figures
from orlcli.output.writers import write_result


def closed_form(s: int) -> tuple[float, float]:
    """R'(s, left), R'(s, right) worked out by hand for Phi(s) = s/2, gamma = 0.98."""
    if s == 1:
        return 0.05 + 0.98 * 0.5 - 0.5, 0.98 * (0.6 * 0.5 + 0.4 * 1.0) - 0.5
    left = 0.98 * (s - 1) / 2 - s / 2
    if s == 6:
        return left, 1.0 + 0.98 * (0.6 * 3.0 + 0.4 * 2.5) - 3.0
    return left, 0.98 * (s + 0.35) / 2 - s / 2


def main() -> int:
    result = run_shape(ShapeConfig(states=6, phi="s/2", learn=True, seed=2025))
    problem, check = result.problem, result.check
    print("(iii) 6-state RiverSwim, gamma = 0.98, Phi(s) = s/2, s = 1..6")
    print(f"{'s':>2} {'Phi':>5} {'R(left)':>8} {'R(right)':>9} {'Rp(left)':>9} {'Rp(right)':>10}")
    for s in problem.state_numbers:
        left, right = result.shaped_reward[s - 1]
        assert np.allclose([left, right], closed_form(s), atol=1e-12)
        R = problem.R[s - 1]
        print(f"{s:>2} {problem.phi[s - 1]:>5} {R[0]:>8} {R[1]:>9} {left:>9.4f} {right:>10.4f}")
    print(
        f"(i)  optimal policy sets coincide: {check.policy_invariant} "
        f"(max gap difference {check.action_gap_max_difference:.1e})"
    )
    print(f"(ii) max |V*_M' - (V*_M - Phi)| = {check.value_identity_max_error:.1e}")
    hindsight = run_shape(ShapeConfig(states=6, phi="vstar")).check
    print(f"     with Phi = V*_M: max |V*_M'| = {hindsight.shaped_value_max_abs:.1e}")
    for setting in result.learning.settings:
        runs = len(setting.settled_steps)
        print(f"     Q-learning, {setting.name}: {setting.settled_runs}/{runs} runs settled")
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/part3-shape"
    write_result(out, result, figures)
    print(f"wrote the CSVs and figures to {out}")
    return 0 if result.identities_hold else 1


if __name__ == "__main__":
    raise SystemExit(main())
