"""Double-pole balancing as a Gymnasium environment, ``orl/DoublePole-v0``.

Importing ``orlcli.envs`` registers it. The physics is the compiled kernel's
(``orlcli.envs.doublepole.control_step``), sines and cosines included (the
simulator's own, ``orlcli.envs.sincos``, not this machine's libm); this module only
wraps it in the Gymnasium API, so an episode stepped here equals the kernel's
``trajectory`` and its batched evaluation bit for bit.
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from orlcli.envs import doublepole as dp

#: The largest speed the observation space admits: m/s for the cart, rad/s for each pole.
#: The force is unbounded, so the dynamics bound no speed; this is a documented choice
#: (``DoublePoleEnv``, "Observation Space").
SPEED_LIMIT = 5000.0
#: Bounds of the raw state ``[x, xdot, th1, th1dot, th2, th2dot]`` in the observation space:
#: the failure region for the positions, ``SPEED_LIMIT`` for the speeds.
STATE_LIMIT = (dp.X_LIMIT, SPEED_LIMIT, dp.ANGLE_LIMIT, SPEED_LIMIT, dp.ANGLE_LIMIT, SPEED_LIMIT)

_SHOWN = reprlib.Repr()
_SHOWN.maxother = _SHOWN.maxlong = _SHOWN.maxstring = 60


def shown(action: Any) -> str:
    """``repr(action)`` cut to a readable length, for an error message."""
    return _SHOWN.repr(action)


class DoublePoleEnv(gym.Env):
    """
    ## Description
    Two poles of different length are hinged side by side on a cart that moves on a
    track with friction; the agent pushes the cart with a continuous force and must
    keep both poles up for 20 s. This is the benchmark of Heidrich-Meisner & Igel,
    "Evolution Strategies for Direct Policy Search" (PPSN 2008), in the set-up of the
    authors' own simulator, later published in the Shark library as ``DoublePole``
    (``DoublePole.h``, "based on code written by Verena Heidrich-Meisner"), which is the
    definition (docs/paper.md, "What was set up"); the dynamics are those of the
    compiled kernel ``orlcli.envs.doublepole`` (one function, shared with the batched
    evaluation).

    ## Action Space
    ``Box(0, 1, (1,), float64)``: the controller output ``a``. The force on the cart is
    ``F = (a - 0.5) * 20`` newtons, as in Shark's ``DoublePole::move``, which "expects
    values in [0,1]": the box is a push of -10 N to 10 N. A value outside the box is
    applied as given, never clipped, because the paper's linear policy
    ``a = s_n . theta`` is unbounded (theta* itself pushes with up to ~294 N). So
    ``env.step(np.array([a]))`` with ``a = orlcli.envs.doublepole.policy_output(theta,
    info["state"])`` is that policy, to the last bit.

    Accepted: one finite real number, as an array of shape (1,) (the space's own shape,
    any integer or float dtype) or a scalar (a Python or numpy int or float, or a 0-d
    array). Refused with a ``ValueError`` that names the action and the action space,
    before anything moves: NaN and +-inf; an output whose force overflows to +-inf
    (|a| above about 9e306, e.g. 1e308); None, strings, bools, complex numbers and any
    other shape (``(2,)``, ``(1, 1)``). Unlike Gymnasium's ``Box.contains``, a finite
    value outside [0, 1] is accepted, as said above.

    ## Observation Space
    ``Box(-high, high, (6,), float64)``: the normalised state ``s_n``, the state divided
    elementwise by ``(4.8, 2, 0.52, 2, 0.52, 2)``, exactly what the paper's policy sees.

    | Num | Observation                     | state unit | divisor | state bound      | high     |
    |-----|---------------------------------|------------|---------|------------------|----------|
    | 0   | cart position x / 4.8           | m          | 4.8     | 2.4 (fails)      | 0.5      |
    | 1   | cart velocity / 2               | m/s        | 2       | 5000             | 2500     |
    | 2   | angle of pole 1 (long) / 0.52   | rad        | 0.52    | 0.628329 (fails) | 1.208325 |
    | 3   | angular velocity of pole 1 / 2  | rad/s      | 2       | 5000             | 2500     |
    | 4   | angle of pole 2 (short) / 0.52  | rad        | 0.52    | 0.628329 (fails) | 1.208325 |
    | 5   | angular velocity of pole 2 / 2  | rad/s      | 2       | 5000             | 2500     |

    Angles are from vertical; 0.628329 rad is 36 degrees. ``info["state"]`` carries the
    raw (unnormalised) state ``[x, xdot, th1, th1dot, th2, th2dot]`` and
    ``info["steps"]`` the steps taken. The observation is never clipped.

    The position and angle bounds are the failure region, so every observation before
    the end of an episode lies inside them, exactly. No speed bound follows from the
    dynamics, because the force is unbounded: shaking the cart with alternating pushes
    of growing size roughly triples the speeds at every step until the state fails. The
    speed bound ``SPEED_LIMIT`` = 5000 is therefore a choice: about ten times the
    fastest non-failed state that random linear policies (80000, theta in [-c, c]^6 for
    c = 1, 10, 50, 1000: 79 m/s, 111 and 295 rad/s) and an adversarial search (CMA-ES
    maximising one speed over linear policies and over free force sequences: 227 m/s,
    235 and 521 rad/s) reached.
    The observation of the step that fails is the failed state, which lies outside the
    box by any amount (it is not finite after a push so large that the state overflows,
    say a = 1e20: the force is finite, the accelerations are not).

    ## Transitions
    Deterministic: the dynamics of ``orlcli.envs.doublepole`` (the equations and constants
    of its "Dynamics" section, with their RK4 order of operations, and the sines and
    cosines of its "Sine and cosine" section). One step is 0.02 s:
    two classical RK4 steps of tau = 0.01 s with the force held across both
    (``orlcli.envs.doublepole.control_step``).

    ## Rewards
    1 for every step, including the step that fails, so the return is the paper's
    fitness: the number of steps balanced.

    ## Starting State
    ``[0, 0, 1 degree, 0, 0, 0]`` (deterministic; ``seed`` changes nothing). For tests
    and experiments ``reset(options={"state": s})`` starts from a custom raw state
    ``s`` instead: 6 finite numbers within the state bounds above (a state that has
    not failed), so that the first observation lies in the observation space.

    ## Episode End
    - Termination: after a step, |x| > 2.4 or |th1| > 0.628329 or |th2| > 0.628329
      (36 degrees), or the state is not finite (a push so large that the state
      overflows); that step counts.
    - Truncation: at 1000 steps (20 s), the paper's success. The env truncates by itself
      (``truncated`` is True on step 1000, also when that step fails), so even
      ``env.unwrapped`` never runs longer than 1000 steps, exactly like the kernel's
      ``MAX_STEPS``. The registration also sets ``max_episode_steps=1000``, which
      only makes the limit visible in ``env.spec``; a larger ``max_episode_steps``
      passed to ``gymnasium.make`` cannot lengthen an episode. ``step`` after the end
      raises ``RuntimeError`` until ``reset``.

    ## Rendering
    ``render_mode="rgb_array"``: ``render()`` returns the current state drawn as a
    (200, 560, 3) uint8 frame: the cart, both poles to scale, the +-2.4 m track limits,
    the 36 degree failure angles and the step count and last force
    (``orlcli.output.animation``, matplotlib's Agg canvas, no pygame). ``render_fps`` is
    50, one frame per 0.02 s step.

    ## Arguments
    - ``render_mode``: None (no rendering) or ``"rgb_array"``.

    >>> import gymnasium, numpy as np
    >>> import orlcli.envs  # registers orl/DoublePole-v0
    >>> env = gymnasium.make("orl/DoublePole-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.round(4).tolist()
    [0.0, 0.0, 0.0336, 0.0, 0.0, 0.0]
    >>> bool(env.observation_space.contains(obs))
    True
    >>> obs, reward, terminated, truncated, info = env.step(np.array([0.5]))  # no push
    >>> reward, terminated, truncated, info["steps"]
    (1.0, False, False, 1)

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / (dp.SUBSTEPS * dp.TAU))}

    def __init__(self, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._stage: Any = None  # the drawing, made by the first render()
        self._force: float | None = None  # the last step's push, shown by render()
        # Divided like the observation itself, so a state inside STATE_LIMIT maps inside high.
        high = dp.normalise(np.array(STATE_LIMIT))
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self.action_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
        self.max_steps = dp.MAX_STEPS
        self._state = np.array(dp.START_STATE, dtype=np.float64)
        self._steps = 0
        self._done = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        start = (options or {}).get("state")
        if start is None:
            self._state = np.array(dp.START_STATE, dtype=np.float64)
        else:
            s = np.array(start, dtype=np.float64)
            # "not <=" also refuses NaN, whose comparisons are all false.
            if s.shape != (dp.N_STATE,) or not np.all(np.abs(s) <= np.array(STATE_LIMIT)):
                raise ValueError(
                    f"options['state'] must be {dp.N_STATE} finite numbers with "
                    f"|x| <= {dp.X_LIMIT}, |angles| <= {dp.ANGLE_LIMIT} and "
                    f"|speeds| <= {SPEED_LIMIT:g}, got {start!r}"
                )
            self._state = s
        self._steps = 0
        self._done = False
        self._force = None
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._done:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        self._force = self._force_of(action)
        failed = bool(dp.control_step(self._force, self._state))
        self._steps += 1
        truncated = self._steps >= self.max_steps
        self._done = failed or truncated
        return self._obs(), 1.0, failed, truncated, self._info()

    def _force_of(self, action: Any) -> float:
        """The push of ``action`` in newtons; a malformed or non-finite action is refused.

        Refused (``ValueError``, naming the action and the action space): anything but one
        real number (None, strings, bools, complex numbers, other shapes), NaN and +-inf,
        and an output whose force ``(a - 0.5) * 20`` overflows to +-inf.
        """
        a = None
        if not isinstance(action, (str, bytes, bool, np.bool_)) and action is not None:
            try:
                a = np.asarray(action)
            except (TypeError, ValueError, OverflowError):
                a = None
        if a is None or a.dtype.kind not in "iuf" or a.shape not in ((), (1,)):
            raise ValueError(
                f"{shown(action)} ({type(action).__name__}) is not an action of "
                f"{self.action_space}: give one real number, a float or an array of shape (1,)"
            )
        value = float(a.reshape(-1)[0])
        if not math.isfinite(value):
            raise ValueError(
                f"{shown(action)} is not an action of {self.action_space}: the controller output "
                "must be finite (outside [0, 1] is applied unclipped, NaN and inf are refused)"
            )
        force = float(dp.force_of(value))
        if not math.isfinite(force):
            raise ValueError(
                f"{shown(action)} is not an action of {self.action_space}: its force "
                f"(a - {dp.FORCE_OFFSET:g}) * {dp.FORCE_SCALE:g} N overflows to {force}"
            )
        return force

    def _obs(self) -> np.ndarray:
        return dp.normalise(self._state)

    def _info(self) -> dict[str, Any]:
        return {"state": self._state.copy(), "steps": self._steps}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._stage is None:
            # Imported here, as gymnasium's own environments import pygame: only to render.
            from orlcli.output.animation import Stage

            self._stage = Stage("doublepole")
        steps = self._steps
        time_s = steps * dp.SUBSTEPS * dp.TAU
        return self._stage.draw(
            self._state, step=steps, steps=self.max_steps, time_s=time_s, force=self._force
        )

    def close(self) -> None:
        self._stage = None
        super().close()
