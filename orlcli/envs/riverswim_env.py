"""RiverSwim as a Gymnasium environment, ``orl/RiverSwim-v0``.

Importing ``orlcli.envs`` registers it.
"""

from __future__ import annotations

import reprlib
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from orlcli.envs.riverswim import ACTION_NAMES, VARIANTS, noisy_pair, riverswim_model, sample_reward

_SHOWN = reprlib.Repr()
_SHOWN.maxother = _SHOWN.maxlong = _SHOWN.maxstring = 60


class RiverSwimEnv(gym.Env):
    """
    ## Description
    A swimmer in a river of ``n_states`` segments, numbered 1..S from the left bank
    (observations are 0..S-1). Swimming left (downstream) always works; swimming right
    (upstream) often fails. The left bank pays a little, the right bank ("state L")
    pays a lot, so exploration matters. Definition: the assignment's RiverSwim (part 2),
    from the course's code and slides (docs/riverswim.md, "The MDP"); the model is
    ``orlcli.envs.riverswim.riverswim_model``.

    ## Action Space
    ``Discrete(2)``: 0 = left, 1 = right.

    ``step`` accepts exactly what ``action_space.contains`` accepts, like Gymnasium's own
    ``CartPole``: a Python int or a numpy integer (a scalar or a 0-d integer array, of a
    type that casts safely to int64, so not uint64) equal to 0 or 1. Anything else
    raises a ``ValueError`` naming the action and the space, before any randomness is
    drawn: floats (0.9 and 1.0 alike: no rounding), strings ('1'), arrays of shape (1,),
    numpy bools and None. Python's ``True`` and ``False`` are ints (``bool`` subclasses
    ``int``), so, as in every ``Discrete`` space, they are accepted as 1 and 0.

    ## Observation Space
    ``Discrete(S)``: the state index.

    | Observation | Meaning |
    |---|---|
    | 0 | state 1, the left bank |
    | 1..S-2 | interior states 2..S-1 |
    | S-1 | state L = S, the right bank |

    ## Transitions
    - left: one state left with probability 1 (state 1 stays at state 1);
    - right from state 1: stay 0.6, right 0.4;
    - right from an interior state: stay 0.55, right 0.4, left 0.05;
    - right from L: stay 0.6, left 0.4.

    ## Rewards
    r(1, left) = 0.05 and r(L, right) = 1; every other reward is 0. With
    ``variant="uniform-reward"`` the reward of (L, right) is drawn from Unif[0, 2] at
    each step (mean 1), so the mean MDP, Q* and pi* do not change.

    ## Starting State
    State 1 (observation 0), the left bank.

    ## Episode End
    Never: RiverSwim has no episodes (``terminated`` and ``truncated`` are always
    False). Pass ``max_episode_steps`` to ``gymnasium.make`` for a time limit.

    ## Arguments
    - ``n_states`` (int, default 4): S >= 2.
    - ``variant`` (str, default ``"standard"``): ``"standard"`` or ``"uniform-reward"``.
    - ``render_mode`` (None or ``"ansi"``): ``"ansi"`` returns the river as text.

    ``reset(seed=...)`` seeds ``self.np_random``, the only source of randomness: one
    uniform draw picks the next state (inverse CDF of ``P[s, a]``), a second one the reward.

    >>> import gymnasium
    >>> import orlcli.envs  # registers orl/RiverSwim-v0
    >>> env = gymnasium.make("orl/RiverSwim-v0", n_states=4)
    >>> env.observation_space, env.action_space
    (Discrete(4), Discrete(2))
    >>> env.reset(seed=0)
    (0, {})

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self, n_states: int = 4, variant: str = "standard", render_mode: str | None = None
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.P, self.R = riverswim_model(n_states)
        self.n_states = n_states
        self.variant = variant
        self.noisy = noisy_pair(n_states, variant)
        self._cum = np.cumsum(self.P, axis=2)
        self._cum[:, :, -1] = 1.0
        self.observation_space = spaces.Discrete(n_states)
        self.action_space = spaces.Discrete(2)
        self.render_mode = render_mode
        self.state = 0
        self.last_action: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.state = 0
        self.last_action = None
        return self.state, {}

    def step(self, action):
        # Discrete.contains, not int(action): int() would turn 0.9 into 0 and '1' into 1.
        if not self.action_space.contains(action):
            raise ValueError(
                f"{_SHOWN.repr(action)} ({type(action).__name__}) is not an action of "
                f"{self.action_space}: give 0 (left) or 1 (right), a Python int or a numpy integer"
            )
        a = int(action)
        s = self.state
        u_next, u_reward = self.np_random.random(2)
        nxt = int(np.searchsorted(self._cum[s, a], u_next, side="right"))
        reward = sample_reward(self.R, self.noisy, s, a, float(u_reward))
        self.state = min(nxt, self.n_states - 1)
        self.last_action = a
        return self.state, reward, False, False, {}

    def render(self):
        if self.render_mode != "ansi":
            return None
        cells = ["[*]" if s == self.state else "[ ]" for s in range(self.n_states)]
        moved = "" if self.last_action is None else f"  (last: {ACTION_NAMES[self.last_action]})"
        return "left bank " + "".join(cells) + " right bank" + moved + "\n"
