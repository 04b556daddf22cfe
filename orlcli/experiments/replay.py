"""Replays of one policy's episode, state by state: what ``--render`` animates.

``orl neuroevo --evaluate FILE --render OUT`` replays a saved CartPole network and
``orl doublepole --replay THETA`` a linear double-pole policy. The states come from the
kernels themselves (``orlcli.envs.cartpole.trace_mlp``, ``orlcli.envs.doublepole.trajectory``),
the very functions training and testing use, so a replayed episode has exactly the
length the kernel measured, and ``Episode.states[k]`` is the state after step ``k``.

Drawing and writing the animation are ``orlcli.output.animation``'s; this module only
computes (no matplotlib, no files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orlcli.envs import cartpole
from orlcli.envs import doublepole as dp
from orlcli.errors import ConfigError
from orlcli.experiments.neuroevo import PolicyRetest, RetestConfig, retest_policy
from orlcli.progress import SILENT, Progress
from orlcli.records import Table, columns_of, to_json
from orlcli.seeding import MAX_SEED

CARTPOLE = "cartpole"
DOUBLEPOLE = "doublepole"
#: Suffixes of the animation files ``--render`` writes.
ANIMATION_SUFFIXES = (".gif", ".mp4")


@dataclass(frozen=True, eq=False)
class Episode:
    """One episode as the kernel ran it.

    ``states`` is (T+1, n): the start state, then the state after each step; ``forces``
    is (T,), the push of each step in newtons; ``time_step`` is seconds per step.
    """

    system: str  # CARTPOLE or DOUBLEPOLE
    states: np.ndarray
    forces: np.ndarray
    time_step: float
    max_steps: int  # the truncation: 500 (CartPole-v1) or 1000 (20 s of double pole)

    @property
    def length(self) -> int:
        """T, the steps taken: the kernel's episode length."""
        return len(self.forces)

    @property
    def failure(self) -> str | None:
        """Why the last state ended the episode ("off the track", "pole past 12 deg"), or None."""
        return failure_of(self.system, self.states[-1])

    @property
    def seconds(self) -> float:
        return round(self.length * self.time_step, 10)


def failure_of(system: str, state: np.ndarray) -> str | None:
    """The limit ``state`` is outside of, in words, or None for a state inside every limit."""
    if system == CARTPOLE:
        x, theta = state[0], state[2]
        if not -cartpole.X_THRESHOLD <= x <= cartpole.X_THRESHOLD:
            return "cart off the track (|x| > 2.4 m)"
        if not -cartpole.THETA_THRESHOLD <= theta <= cartpole.THETA_THRESHOLD:
            return "pole past 12 deg"
        return None
    if not np.all(np.isfinite(state)):
        return "state not finite (the force overflowed)"
    if not -dp.X_LIMIT <= state[0] <= dp.X_LIMIT:
        return "cart off the track (|x| > 2.4 m)"
    for name, angle in (("pole 1", state[2]), ("pole 2", state[4])):
        if not -dp.ANGLE_LIMIT <= angle <= dp.ANGLE_LIMIT:
            return f"{name} past 36 deg"
    return None


def cartpole_episode(
    vector: np.ndarray, bias: bool, reset_seed: int, max_steps: int = cartpole.MAX_STEPS
) -> Episode:
    """The episode of a CartPole network from the start of ``env.reset(seed=reset_seed)``."""
    start = cartpole.reset_states([reset_seed])[0]
    states, actions = cartpole.trace_mlp(vector, bias, start, max_steps)
    forces = np.where(actions == 1, cartpole.FORCE_MAG, -cartpole.FORCE_MAG).astype(np.float64)
    return Episode(CARTPOLE, states, forces, cartpole.TAU, max_steps)


def doublepole_episode(theta: np.ndarray, max_steps: int = dp.MAX_STEPS) -> Episode:
    """The episode of the linear policy ``theta`` from the paper's start state."""
    theta = np.ascontiguousarray(theta, dtype=np.float64)
    states = dp.trajectory(theta, max_steps)
    # The force the kernel applied at each step, recomputed from the same state.
    forces = np.array([dp.force_of(dp.policy_output(theta, s)) for s in states[:-1]])
    return Episode(DOUBLEPOLE, states, forces.reshape(-1), dp.SUBSTEPS * dp.TAU, max_steps)


# ----------------------------------------------------------------------------- rows


@dataclass(frozen=True)
class CartPoleStateRow:
    """Row of trajectory.csv (CartPole): the state after ``step``, and that step's force."""

    step: int
    time_s: float
    x: float
    x_dot: float
    theta: float
    theta_dot: float
    force: float | None  # None on step 0, the start state


@dataclass(frozen=True)
class DoublePoleStateRow:
    """Row of trajectory.csv (double pole): the state after ``step``, and that step's force."""

    step: int
    time_s: float
    x: float
    x_dot: float
    theta_1: float
    theta_1_dot: float
    theta_2: float
    theta_2_dot: float
    force: float | None  # None on step 0, the start state


def trajectory_table(episode: Episode) -> Table:
    """trajectory.csv: one row per state, the start state (step 0) first."""
    row_type = CartPoleStateRow if episode.system == CARTPOLE else DoublePoleStateRow
    rows = [
        # mypy cannot count the unpacked state: it has one value per state field of row_type
        row_type(  # type: ignore[call-arg]
            k,
            round(k * episode.time_step, 10),
            *(float(v) for v in state),
            None if k == 0 else float(episode.forces[k - 1]),
        )
        for k, state in enumerate(episode.states)
    ]
    return Table("trajectory.csv", row_type, rows)


def episode_of_rows(system: str, rows: list[dict[str, str]], max_steps: int) -> Episode:
    """The episode of a trajectory.csv read back (``csv.DictReader`` rows); floats round-trip."""
    row_type = CartPoleStateRow if system == CARTPOLE else DoublePoleStateRow
    columns = columns_of(row_type)[2:-1]  # the state, between (step, time_s) and force
    states = np.array([[float(r[c]) for c in columns] for r in rows])
    forces = np.array([float(r["force"]) for r in rows[1:]])
    step = cartpole.TAU if system == CARTPOLE else dp.SUBSTEPS * dp.TAU
    return Episode(system, states, forces, step, max_steps)


# ----------------------------------------------------------------------------- configs


def _check_frames(max_frames: int | None, render: str | None) -> None:
    if max_frames is not None and not 1 <= max_frames <= 1_000_000:
        raise ConfigError("max_frames", "an integer from 1 to 1e6", max_frames)
    if max_frames is not None and render is None:
        raise ConfigError("max_frames", "a value only beside --render FILE", max_frames)
    if render is not None and not render.lower().endswith(ANIMATION_SUFFIXES):
        raise ConfigError("render", "a file name ending in .gif or .mp4", render)


@dataclass(frozen=True)
class PolicyReplayConfig:
    """``orl neuroevo --evaluate FILE --render OUT``: the re-test, then one episode animated."""

    file: str = ""  # the policy file
    test_episodes: int = 100  # random-start test episodes, as without --render
    start_seed: int | None = None  # --start-seed; None: the recorded reset seed (see start_of)
    max_frames: int | None = None  # the animation shows at most the first max_frames steps
    render: str | None = None  # the animation file (.gif or .mp4)
    seed: int = 0  # run seed; the re-test's starts come from it

    def __post_init__(self) -> None:
        if self.start_seed is not None and not 0 <= self.start_seed <= MAX_SEED:
            raise ConfigError("start_seed", "an integer from 0 to 2^32-1", self.start_seed)
        if self.start_seed is not None and self.render is None:
            raise ConfigError("start_seed", "a value only beside --render FILE", self.start_seed)
        _check_frames(self.max_frames, self.render)

    @property
    def retest(self) -> RetestConfig:
        return RetestConfig(file=self.file, test_episodes=self.test_episodes, seed=self.seed)


@dataclass(frozen=True)
class AnimationFile:
    """An animation written to disk (``orlcli.output.animation.write_animation``)."""

    file: str
    frames: int  # frames drawn
    stride: int  # every stride-th step drawn (1: every step); raised to keep the file small
    fps: float  # frames per second: real time, 1 / (time_step * stride)
    width: int  # pixels
    height: int
    bytes: int


def _episode_results(episode: Episode, animation: AnimationFile | None) -> dict[str, Any]:
    return {
        "steps": episode.length,
        "seconds": episode.seconds,
        "max_steps": episode.max_steps,
        "failure": episode.failure,
        "animation": None if animation is None else to_json(animation),
    }


@dataclass(frozen=True)
class PolicyReplay:
    """A saved CartPole policy re-tested, and one of its episodes replayed for animation."""

    retest: PolicyRetest
    start_seed: int  # the reset seed of the replayed episode
    start_from: str  # where start_seed came from: "--start-seed", the recorded seed, a test start
    episode: Episode = field(repr=False)
    animation: AnimationFile | None = None

    def tables(self) -> tuple[Table, ...]:
        return (*self.retest.tables(), trajectory_table(self.episode))

    def results(self) -> dict[str, Any]:
        replay = {"start_seed": self.start_seed, "start_from": self.start_from}
        return {
            **self.retest.results(),
            "episode": replay | _episode_results(self.episode, self.animation),
        }


def start_of(config: PolicyReplayConfig, solved_on_reset_seed: int | None, retest: PolicyRetest):
    """The replayed episode's reset seed and its origin.

    ``--start-seed`` first; else the reset seed the policy solved on (its file records
    it); else, for a policy that never solved, the first start of the re-test.
    """
    if config.start_seed is not None:
        return config.start_seed, "--start-seed"
    if solved_on_reset_seed is not None:
        return solved_on_reset_seed, "solved_on_reset_seed"
    return retest.episodes[0][0], "first test start"


def replay_policy(
    config: PolicyReplayConfig,
    vector: np.ndarray,
    bias: bool,
    solved_on_reset_seed: int | None,
    *,
    progress: Progress = SILENT,
) -> PolicyReplay:
    """``retest_policy``, then the episode from ``start_of``'s reset seed, state by state."""
    retest = retest_policy(config.retest, vector, bias, solved_on_reset_seed, progress=progress)
    seed, origin = start_of(config, solved_on_reset_seed, retest)
    return PolicyReplay(retest, seed, origin, cartpole_episode(vector, bias, seed))


@dataclass(frozen=True)
class LinearReplayConfig:
    """``orl doublepole --replay THETA``: one episode of a linear policy, nothing trained."""

    theta: tuple[float, ...] = dp.THETA_STAR  # the policy, 6 numbers
    max_frames: int | None = None  # the animation shows at most the first max_frames steps
    render: str | None = None  # the animation file (.gif or .mp4); None: no animation
    seed: int = 0  # run seed (recorded; the episode is deterministic)

    def __post_init__(self) -> None:
        values = tuple(float(v) for v in self.theta)
        if len(values) != dp.N_STATE or not all(math.isfinite(v) for v in values):
            raise ConfigError("replay", "six finite numbers, comma-separated, or theta*", values)
        object.__setattr__(self, "theta", values)
        _check_frames(self.max_frames, self.render)

    @property
    def is_theta_star(self) -> bool:
        return self.theta == dp.THETA_STAR


@dataclass(frozen=True)
class LinearReplay:
    config: LinearReplayConfig
    episode: Episode = field(repr=False)
    animation: AnimationFile | None = None

    def tables(self) -> tuple[Table, ...]:
        return (trajectory_table(self.episode),)

    def results(self) -> dict[str, Any]:
        policy = {"theta": list(self.config.theta), "theta_star": self.config.is_theta_star}
        balanced = self.episode.length == self.episode.max_steps
        return {
            "policy": policy,
            "balanced": balanced,
            **_episode_results(self.episode, self.animation),
        }


def replay_linear(config: LinearReplayConfig, *, progress: Progress = SILENT) -> LinearReplay:
    """The episode of ``config.theta`` from the start state [0, 0, 1 deg, 0, 0, 0]."""
    progress.start("episode", 1)
    episode = doublepole_episode(np.array(config.theta))
    progress.advance(1)
    return LinearReplay(config, episode)
