"""The RiverSwim MDP as arrays, exactly as the course's code and slides define it.

States are 0..S-1 in code and 1..S for users; state 0 is the left bank and S-1
(the slides' L) the right bank. Actions: 0 = left, 1 = right.

- left: always one state left (state 0 stays at 0), reward 0.05 at state 0;
- right from state 0: stay 0.6, right 0.4;
- right from an interior state: stay 0.55, right 0.4, left 0.05;
- right from L: stay 0.6, left 0.4; reward 1 for (L, right).

No episodes and no resets; interaction starts at state 0 (the slides' state 1).
Variant ``uniform-reward`` draws the (L, right) reward from Unif[0, 2] each time;
its mean is unchanged, so the mean model (and Q*, pi*) is the same.

>>> P, R = riverswim_model(4)
>>> P.shape, P[1, RIGHT].tolist(), float(R[3, RIGHT])
((4, 2, 4), [0.05, 0.55, 0.4, 0.0], 1.0)
>>> noisy_pair(4, "uniform-reward")
(3, 1)
"""

from __future__ import annotations

import numpy as np

LEFT, RIGHT = 0, 1
ACTION_NAMES = ("left", "right")
VARIANTS = ("standard", "uniform-reward")


def riverswim_model(n_states: int) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(P, R)`` of S-state RiverSwim: P is S x 2 x S, R is S x 2 (mean rewards)."""
    if n_states < 2:
        raise ValueError(f"n_states must be an integer >= 2, got {n_states!r}")
    S = n_states
    P = np.zeros((S, 2, S))
    R = np.zeros((S, 2))
    for s in range(S):
        P[s, LEFT, max(s - 1, 0)] = 1.0
    P[0, RIGHT, 0] = 0.6
    P[0, RIGHT, 1] = 0.4
    for s in range(1, S - 1):
        P[s, RIGHT, s] = 0.55
        P[s, RIGHT, s + 1] = 0.4
        P[s, RIGHT, s - 1] = 0.05
    P[S - 1, RIGHT, S - 1] = 0.6
    P[S - 1, RIGHT, S - 2] = 0.4
    R[0, LEFT] = 0.05
    R[S - 1, RIGHT] = 1.0
    return P, R


def noisy_pair(n_states: int, variant: str) -> tuple[int, int] | None:
    """The (state, action) whose reward is drawn from Unif[0, 2] in ``variant``, 0-based.

    ``standard``: none (every reward is its mean). ``uniform-reward``: (L, right), L = S - 1,
    the course's state L (the right bank); its mean reward stays 1.
    """
    if variant == "standard":
        return None
    if variant == "uniform-reward":
        return (n_states - 1, RIGHT)
    raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")


def sample_reward(R: np.ndarray, noisy: tuple[int, int] | None, s: int, a: int, u: float) -> float:
    """The reward of taking ``a`` in ``s``: ``2u`` (Unif[0, 2] for u ~ Unif[0, 1)) at the noisy
    pair, else the mean reward ``R[s, a]``."""
    if noisy is not None and (s, a) == noisy:
        return 2.0 * u
    return float(R[s, a])
