"""Test helpers shared by every test module: run ``orl`` as a real subprocess, read summaries."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest


def orl_command() -> list[str]:
    """The installed console script, or the same entry point through this interpreter."""
    script = shutil.which("orl", path=str(Path(sys.executable).parent)) or shutil.which("orl")
    if script:
        return [script]
    return [sys.executable, "-c", "from orlcli.cli.app import main; main()"]


def run_orl(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONHASHSEED="0")
    return subprocess.run(
        [*orl_command(), *args], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=env
    )


def load_summary(directory: Path) -> dict:
    return json.loads((directory / "summary.json").read_text())


# ----------------------------------------------------------------------------- sweep fixtures
# Module-level, so spawned worker processes can import them by name.


@dataclass(frozen=True)
class SquareSpec:
    index: int

    @property
    def key(self) -> str:
        return f"t-{self.index}"


@dataclass(frozen=True)
class Square:
    index: int
    square: int


def square(spec: SquareSpec) -> Square:
    return Square(spec.index, spec.index**2)


# ----------------------------------------------------------------------------- gymnasium replays
# The independent check of the compiled CartPole kernel: the plain gymnasium loop.


@dataclass(frozen=True)
class GymEpisode:
    """One episode of a 4-5-1 network in gymnasium's own ``CartPole-v1``, step by step."""

    states: object  # (steps + 1, 4) float64 array of ``env.unwrapped.state``, the start first
    observations: object  # (steps + 1, 4) float32 array: what reset and step returned
    actions: object  # (steps,) int array: the policy's actions
    rewards: list[float]
    truncated: bool  # ended by the 500-step limit, not by a fall

    @property
    def steps(self) -> int:
        return len(self.rewards)


def gymnasium_episode(
    vector: object, bias: bool, seed: int, *, mirrored: bool = False
) -> GymEpisode:
    """Run the network ``vector`` in ``gymnasium.make("CartPole-v1")`` from ``reset(seed=seed)``.

    One torch forward per step (``MLPPolicy.act``), as the course notebook does it, so it
    never touches the compiled kernel. ``mirrored`` negates the start state first (the
    reflected start of the mirror-symmetry test).
    """
    import gymnasium
    import numpy as np

    from orlcli.policies.mlp import MLPPolicy

    policy = MLPPolicy.from_vector(np.asarray(vector, dtype=np.float64), bias)
    env = gymnasium.make("CartPole-v1")
    try:
        obs, _ = env.reset(seed=seed)
        if mirrored:
            env.unwrapped.state = -np.array(env.unwrapped.state)
            obs = np.array(env.unwrapped.state, dtype=np.float32)
        states = [np.array(env.unwrapped.state, dtype=np.float64)]
        observations, actions, rewards = [obs], [], []
        truncated = False
        while True:
            action = policy.act(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            actions.append(action)
            rewards.append(float(reward))
            observations.append(obs)
            states.append(np.array(env.unwrapped.state, dtype=np.float64))
            if terminated or truncated:
                break
    finally:
        env.close()
    return GymEpisode(
        np.array(states), np.array(observations), np.array(actions), rewards, bool(truncated)
    )


# ----------------------------------------------------------------------------- figures
# Figures are plain matplotlib Figures (no pyplot): Agg lays them out and renders them.


def png_bytes(figure: object) -> bytes:
    """``figure`` rendered as a PNG, as ``orl`` writes it; fails if it cannot be drawn."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    data = buffer.getvalue()
    assert data.startswith(b"\x89PNG"), "not a PNG"
    return data


def tick_labels(ax: object, axis: str = "y") -> list[str]:
    """The non-empty major tick labels of ``ax``'s ``axis`` that lie inside its view."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(ax.figure).draw()
    which = ax.xaxis if axis == "x" else ax.yaxis
    low, high = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    index = 0 if axis == "x" else 1
    return [
        label.get_text()
        for label in which.get_majorticklabels()
        if label.get_text() and low <= label.get_position()[index] <= high
    ]


def texts_on(ax: object) -> list[str]:
    """The free texts written on ``ax`` (notes such as "no trial solved")."""
    return [text.get_text() for text in ax.texts]


def whole_numbers(labels: list[str]) -> bool:
    """Whether every tick label is a whole number (matplotlib writes minus as U+2212)."""
    return all(
        label.replace(",", "").replace("\u2212", "-").lstrip("-").isdigit() for label in labels
    )


class MemoryLog:
    """A trial log in memory (``orlcli.sweep.TrialSink``): ``finished`` as opened, ``appended``
    since (key to result, in order) and the ``seconds`` each appended trial took."""

    def __init__(self, finished: dict | None = None) -> None:
        self._finished = dict(finished or {})
        self.appended: dict[str, object] = {}
        self.seconds: dict[str, float | None] = {}

    def finished(self) -> dict:
        return dict(self._finished)

    def append(self, key: str, result: object, seconds: float | None = None) -> None:
        self.appended[key] = result
        self.seconds[key] = seconds


#: Flags for Chromium as root in a closed network; Playwright adds a fresh --user-data-dir.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


# ----------------------------------------------------------------------------- the quick loop


#: The ``config.stash`` key of every test collected in this session, before ``-m`` or ``-k``
#: deselected any (``conftest.pytest_collection_modifyitems`` fills it in;
#: ``tests/test_quick_loop.py`` reads its markers).
COLLECTED = pytest.StashKey[list]()
