"""Render modes, the Gymnasium way: DoublePole-v0 draws ``rgb_array`` frames, RiverSwim ``ansi``.

Both declare their modes in ``metadata["render_modes"]`` and ``render_fps``; Gymnasium's
checker passes on each mode without a warning, and rendering changes no state.
"""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pytest
from framecheck import POLE_1, POLE_2, pole_angle
from gymnasium.utils.env_checker import check_env

from orlcli.envs import DOUBLEPOLE_ID, RIVERSWIM_ID
from orlcli.envs import doublepole as dp
from orlcli.envs.doublepole_env import DoublePoleEnv
from orlcli.envs.riverswim_env import RiverSwimEnv


def test_metadata_declares_the_modes_and_the_frame_rate() -> None:
    assert DoublePoleEnv.metadata == {"render_modes": ["rgb_array"], "render_fps": 50}
    assert DoublePoleEnv.metadata["render_fps"] == round(1 / (dp.SUBSTEPS * dp.TAU))
    assert RiverSwimEnv.metadata["render_modes"] == ["ansi"]


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(DOUBLEPOLE_ID, {"render_mode": "rgb_array"}), (RIVERSWIM_ID, {"render_mode": "ansi"})],
    ids=["DoublePole-rgb_array", "RiverSwim-ansi"],
)
def test_checker_passes_with_rendering_without_warnings(env_id: str, kwargs: dict) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gymnasium.make(env_id, **kwargs)
        check_env(env.unwrapped)
        env.close()
    assert [str(w.message) for w in caught] == []


def test_doublepole_rgb_array_frames_show_the_state() -> None:
    env = gymnasium.make(DOUBLEPOLE_ID, render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (200, 560, 3)
    assert frame.dtype == np.uint8
    assert pole_angle(frame, POLE_1) == pytest.approx(1.0, abs=0.5)  # the start: 1 degree
    theta = np.array(dp.THETA_STAR)
    info = {"state": np.array(dp.START_STATE)}
    for _ in range(40):
        _, _, terminated, _, info = env.step(np.array([dp.policy_output(theta, info["state"])]))
        assert not terminated
    frame = env.render()
    assert pole_angle(frame, POLE_1) == pytest.approx(math.degrees(info["state"][2]), abs=0.5)
    assert pole_angle(frame, POLE_2) == pytest.approx(math.degrees(info["state"][4]), abs=6)
    env.close()


def test_rendering_changes_no_state() -> None:
    plain, drawn = DoublePoleEnv(), DoublePoleEnv(render_mode="rgb_array")
    _, a = plain.reset()
    _, b = drawn.reset()
    theta = np.array(dp.THETA_STAR)
    for _ in range(25):
        action = np.array([dp.policy_output(theta, a["state"])])
        _, _, _, _, a = plain.step(action)
        drawn.render()
        _, _, _, _, b = drawn.step(action)
        np.testing.assert_array_equal(a["state"], b["state"])
    drawn.close()


def test_no_render_mode_renders_nothing_and_others_are_refused() -> None:
    env = DoublePoleEnv()
    env.reset()
    assert env.render() is None
    for bad in ("human", "ansi"):
        with pytest.raises(ValueError, match="rgb_array"):
            DoublePoleEnv(render_mode=bad)


def test_riverswim_ansi_shows_the_swimmer() -> None:
    env = gymnasium.make(RIVERSWIM_ID, n_states=4, render_mode="ansi")
    env.reset(seed=0)
    assert env.render().startswith("left bank [*][ ][ ][ ] right bank")
    env.close()
