"""The numba primitives both tabular learners act with: greedy, epsilon-greedy, sampling.

CE-OPO (``orlcli.algos.ceopo``) and Q-learning (``orlcli.algos.qlearning``) choose
actions and draw transitions the same way, from pre-drawn uniforms, so the rules are
written once here:

- ``greedy_action``: argmax_a Q[s, a], ties to the lowest action index;
- ``epsilon_greedy``: a uniform random action if ``u_explore < epsilon``, else greedy;
- ``sampling_cdf`` + ``sample_next``: the next state by inverse CDF of the true row.

The functions are compiled with numba when it is installed and stay plain Python
otherwise (Q-learning's pure-Python loop calls them too, with the same results).
"""

from __future__ import annotations

import numpy as np

try:
    from numba import njit
except ImportError:  # numba is a dependency, but Q-learning also runs without it

    def njit(*args, **kwargs):  # type: ignore[no-redef]  # a stand-in for numba's, same name
        if args and callable(args[0]):
            return args[0]
        return lambda function: function


@njit(cache=True)
def greedy_action(Q: np.ndarray, s: int) -> int:
    """argmax_a Q[s, a], ties to the lowest index."""
    best = 0
    for a in range(1, Q.shape[1]):
        if Q[s, a] > Q[s, best]:
            best = a
    return best


@njit(cache=True)
def epsilon_greedy(Q: np.ndarray, s: int, epsilon: float, u_explore: float, u_action: float) -> int:
    """Explore (a uniform action from ``u_action``) if ``u_explore < epsilon``, else greedy."""
    if u_explore < epsilon:
        a = int(u_action * Q.shape[1])
        return min(a, Q.shape[1] - 1)
    return greedy_action(Q, s)


def sampling_cdf(P: np.ndarray) -> np.ndarray:
    """Cumulative rows of P for inverse-CDF sampling, pinned to exactly 1.

    A valid row may sum to 1 - 1e-9; an unpinned cumulative would then send a uniform
    above its total to the fall-back (last) state even when that state has probability
    zero. Pinning from each row's last positive entry on means u < 1 always stops at
    a state with positive probability.
    """
    cum = np.cumsum(P, axis=2)
    S = P.shape[2]
    last_positive = S - 1 - np.argmax(P[:, :, ::-1] > 0.0, axis=2)
    cum[np.arange(S) >= last_positive[..., None]] = 1.0
    return cum


@njit(cache=True)
def sample_next(cdf: np.ndarray, s: int, a: int, u: float) -> int:
    """The first s' with ``u < cdf[s, a, s']`` (``cdf`` from ``sampling_cdf``; u in [0, 1))."""
    S = cdf.shape[2]
    for j in range(S):
        if u < cdf[s, a, j]:
            return j
    return S - 1
