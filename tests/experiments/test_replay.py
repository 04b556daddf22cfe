"""Replays: the animated episode is the kernel's, step for step; the replay commands end to end.

``orl neuroevo --evaluate FILE --render OUT`` and ``orl doublepole --replay THETA --render
OUT`` write an animation with exactly as many frames as the kernel's episode has steps
(fewer only under ``--max-frames``), a trajectory.csv and a summary.json.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from framecheck import POLE_1, POLE_2, pole_angle
from orltest import gymnasium_episode, load_summary

from orlcli.cli.app import app
from orlcli.envs import cartpole
from orlcli.envs import doublepole as dp
from orlcli.envs.doublepole_env import DoublePoleEnv
from orlcli.errors import ConfigError
from orlcli.experiments.replay import (
    LinearReplayConfig,
    PolicyReplayConfig,
    cartpole_episode,
    doublepole_episode,
    episode_of_rows,
    failure_of,
    replay_linear,
    trajectory_table,
)
from orlcli.output.writers import csv_text
from orlcli.policies.layout import policy_document

BALANCER = np.zeros(25)
BALANCER[0:4] = (0.05, 0.2, 1.0, 0.3)
BALANCER[20] = 1.0


def gif_info(path: Path) -> tuple[int, list[int]]:
    from PIL import Image

    image = Image.open(path)
    durations = []
    for k in range(image.n_frames):
        image.seek(k)
        durations.append(image.info["duration"])
    return image.n_frames, durations


def last_gif_frame(path: Path) -> np.ndarray:
    from PIL import Image

    image = Image.open(path)
    image.seek(image.n_frames - 1)
    return np.asarray(image.convert("RGB"))


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


# ----------------------------------------------------------------------------- the engine


@pytest.mark.parametrize("seed", [0, 7, 123, 2**32 - 1])
@pytest.mark.parametrize("policy", ["balancer", "zeros", "random"])
def test_cartpole_episode_is_the_kernels_and_gymnasiums(seed: int, policy: str) -> None:
    vector = {
        "balancer": BALANCER,
        "zeros": np.zeros(25),
        "random": np.random.default_rng(seed % 1000).normal(0, 1, 25),
    }[policy]
    episode = cartpole_episode(vector, False, seed)
    start = cartpole.reset_states([seed])
    assert episode.length == cartpole.rollout_policy(vector, False, start)[0]
    states, actions = cartpole.trace_mlp(vector, False, start[0])
    np.testing.assert_array_equal(episode.states, states)
    np.testing.assert_array_equal(episode.forces, np.where(actions == 1, 10.0, -10.0))
    gym = gymnasium_episode(vector, False, seed)  # the plain gymnasium loop, torch policy
    assert gym.steps == episode.length
    np.testing.assert_array_equal(gym.states, episode.states)
    assert (episode.failure is None) == (episode.length == 500)
    assert episode.time_step == 0.02
    assert episode.seconds == pytest.approx(0.02 * episode.length)


def thetas() -> list[np.ndarray]:
    rng = np.random.default_rng(8)
    star = np.array(dp.THETA_STAR)
    return [star, np.zeros(6), *(star + rng.normal(0, 0.5, (4, 6))), *rng.uniform(-50, 50, (4, 6))]


@pytest.mark.parametrize("index", range(10))
def test_doublepole_episode_is_the_kernels_and_the_envs(index: int) -> None:
    theta = thetas()[index]
    episode = doublepole_episode(theta)
    assert episode.length == dp.episode_length(theta)
    np.testing.assert_array_equal(episode.states, dp.trajectory(theta))
    env = DoublePoleEnv()
    _, info = env.reset()
    for k in range(episode.length):
        action = dp.policy_output(theta, info["state"])
        assert dp.force_of(action) == episode.forces[k]  # the force of step k + 1
        _obs, _, terminated, truncated, info = env.step(np.array([action]))
        np.testing.assert_array_equal(info["state"], episode.states[k + 1])
    assert terminated or truncated
    assert (episode.length == 1000) == (episode.failure is None or truncated)


def test_trajectory_csv_round_trips_exactly() -> None:
    for episode in (cartpole_episode(BALANCER, False, 5), doublepole_episode(np.zeros(6))):
        table = trajectory_table(episode)
        text = csv_text(table)
        read = list(csv.DictReader(io.StringIO(text)))
        assert len(read) == episode.length + 1
        assert read[0]["step"] == "0"
        assert read[0]["force"] == ""
        assert float(read[-1]["time_s"]) == pytest.approx(episode.seconds)
        back = episode_of_rows(episode.system, read, episode.max_steps)
        np.testing.assert_array_equal(back.states, episode.states)
        np.testing.assert_array_equal(back.forces, episode.forces)


def test_failure_names_the_limit() -> None:
    assert failure_of("cartpole", np.array([2.5, 0, 0, 0])) == "cart off the track (|x| > 2.4 m)"
    assert failure_of("cartpole", np.array([0, 0, -0.3, 0])) == "pole past 12 deg"
    assert failure_of("cartpole", np.array([2.4, 0, 0.2, 0])) is None
    assert failure_of("doublepole", np.array([0, 0, 0, 0, 0.7, 0])) == "pole 2 past 36 deg"
    assert failure_of("doublepole", np.array([0, 0, -0.7, 0, 0, 0])) == "pole 1 past 36 deg"
    assert failure_of("doublepole", np.array([np.nan, 0, 0, 0, 0, 0])).startswith("state not")


def test_configs_refuse_what_they_cannot_do() -> None:
    with pytest.raises(ConfigError, match="only beside --render") as caught:
        PolicyReplayConfig(file="p.json", start_seed=3)
    assert caught.value.option == "--start-seed"
    with pytest.raises(ConfigError, match="only beside --render"):
        LinearReplayConfig(max_frames=10)
    for bad in ({"render": "x.png"}, {"render": "x.gif", "max_frames": 0}):
        with pytest.raises(ConfigError):
            PolicyReplayConfig(file="p.json", **bad)
    with pytest.raises(ConfigError, match="2\\^32"):
        PolicyReplayConfig(file="p.json", render="x.gif", start_seed=2**32)
    for theta in ((1.0,) * 5, (1.0, 2.0, 3.0, 4.0, 5.0, math.inf)):
        with pytest.raises(ConfigError, match="six finite numbers") as caught:
            LinearReplayConfig(theta=theta)
        assert caught.value.option == "--replay"


def test_replay_linear_from_python() -> None:
    result = replay_linear(LinearReplayConfig())  # theta*, the default
    summary = result.results()
    assert summary["steps"] == 1000
    assert summary["balanced"]
    assert summary["failure"] is None
    assert summary["policy"]["theta_star"]
    assert summary["animation"] is None
    assert [t.file for t in result.tables()] == ["trajectory.csv"]


# ----------------------------------------------------------------------------- the commands


def write_policy(path: Path, vector: np.ndarray, solved_on: int | None) -> Path:
    path.write_text(json.dumps(policy_document(list(vector), False, solved_on)))
    return path


def test_evaluate_render_animates_the_recorded_seed(runner, tmp_path: Path) -> None:
    policy = write_policy(tmp_path / "p.json", BALANCER, 7)
    plain, rendered = tmp_path / "plain", tmp_path / "rendered"
    base = ["neuroevo", "--evaluate", str(policy), "--test-episodes", "5", "--seed", "3"]
    assert runner.invoke(app, [*base, "--out", str(plain)]).exit_code == 0
    gif = tmp_path / "pole.gif"
    argv = [*base, "--render", str(gif), "--max-frames", "40", "--out", str(rendered), "--json"]
    result = runner.invoke(app, argv)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    episode = summary["results"]["episode"]
    assert episode["start_seed"] == 7
    assert episode["start_from"] == "solved_on_reset_seed"
    assert episode["steps"] == 500
    assert episode["failure"] is None
    animation = episode["animation"]
    assert animation["frames"] == 40
    assert animation["file"] == str(gif.resolve())
    frames, durations = gif_info(gif)
    assert frames == 40
    assert set(durations) == {20}
    assert gif.stat().st_size == animation["bytes"]
    # --render adds the replay; the re-test is the same, to the byte
    assert (plain / "test_episodes.csv").read_bytes() == (
        rendered / "test_episodes.csv"
    ).read_bytes()
    plain_results = load_summary(plain)["results"]
    assert {k: v for k, v in summary["results"].items() if k != "episode"} == plain_results
    assert len(rows(rendered / "trajectory.csv")) == 501
    assert {"filmstrip.png", "trajectory.csv", "test_episodes.csv"} <= set(summary["files"])


def test_evaluate_render_a_failing_policy_from_start_seed(runner, tmp_path: Path) -> None:
    policy = write_policy(tmp_path / "p.json", np.zeros(25), None)
    gif = tmp_path / "fall.gif"
    out = tmp_path / "ev"
    argv = ["neuroevo", "--evaluate", str(policy), "--render", str(gif), "--start-seed", "1"]
    result = runner.invoke(app, [*argv, "--out", str(out), "--no-plots", "--quiet"])
    assert result.exit_code == 0, result.output
    episode = load_summary(out)["results"]["episode"]
    kernel = cartpole.rollout_policy(np.zeros(25), False, cartpole.reset_states([1]))[0]
    assert episode["steps"] == kernel == gif_info(gif)[0] == 10
    assert episode["failure"] == "pole past 12 deg"
    assert episode["start_from"] == "--start-seed"
    assert pole_angle(last_gif_frame(gif), POLE_1) > 12
    assert not (out / "filmstrip.png").exists()  # --no-plots


def test_evaluate_without_a_recorded_seed_replays_the_first_test_start(runner, tmp_path) -> None:
    policy = write_policy(tmp_path / "p.json", np.zeros(25), None)
    out = tmp_path / "ev"
    argv = ["neuroevo", "--evaluate", str(policy), "--render", str(tmp_path / "a.gif")]
    assert runner.invoke(app, [*argv, "--test-episodes", "3", "--out", str(out)]).exit_code == 0
    summary = load_summary(out)["results"]
    first = rows(out / "test_episodes.csv")[0]
    assert summary["episode"]["start_from"] == "first test start"
    assert summary["episode"]["start_seed"] == int(first["reset_seed"])
    assert summary["episode"]["steps"] == int(first["steps"])


def test_render_refusals_exit_2_and_write_nothing(runner, tmp_path: Path, monkeypatch) -> None:
    policy = write_policy(tmp_path / "p.json", BALANCER, 7)
    out = tmp_path / "never"
    evaluate = ["neuroevo", "--evaluate", str(policy), "--out", str(out)]
    (tmp_path / "old.gif").write_bytes(b"GIF89a")
    monkeypatch.setenv("PATH", str(tmp_path / "no-bin"))  # no ffmpeg
    cases = [
        ([*evaluate, "--render", str(tmp_path / "x.png")], "--render", ".gif or .mp4"),
        ([*evaluate, "--render", str(tmp_path / "x.mp4")], "--render", "ffmpeg"),
        ([*evaluate, "--render", str(tmp_path / "old.gif")], "--render", "--force"),
        ([*evaluate, "--start-seed", "4"], "--start-seed", "--render"),
        (
            [*evaluate, "--render", str(tmp_path / "a.gif"), "--trials", "2"],
            "--evaluate",
            "--trials",
        ),
        (["neuroevo", "--render", str(tmp_path / "a.gif")], "--evaluate", "policy FILE"),
        (["doublepole", "--replay", "theta*", "--trials", "2"], "--replay", "--trials"),
        (["doublepole", "--replay", "theta*", "--workers", "1"], "--replay", "--workers"),
        (["doublepole", "--replay", "1,2,3"], "--replay", "six"),
        (["doublepole", "--replay", "theta*", "--render", str(tmp_path / "x.mp4")], "", "ffmpeg"),
        (["doublepole", "--render", str(tmp_path / "x.gif")], "--render", "--replay"),
        (["doublepole", "--replay", "theta*", "--max-frames", "9"], "--max-frames", "--render"),
    ]
    for argv, option, needle in cases:
        result = runner.invoke(app, [*argv, "--out", str(out)] if argv[0] == "doublepole" else argv)
        assert result.exit_code == 2, (argv, result.output)
        line = result.stderr.strip()
        assert len(line.splitlines()) == 1, (argv, line)
        assert option in line, (argv, line)
        assert needle in line, (argv, line)
    assert not out.exists()
    assert not (tmp_path / "a.gif").exists()
    assert (tmp_path / "old.gif").read_bytes() == b"GIF89a"


def test_replay_theta_takes_the_shared_options(runner, tmp_path: Path) -> None:
    out = tmp_path / "dp"
    gif = tmp_path / "fall.gif"
    argv = ["doublepole", "--replay", "0,0,0,0,0,0", "--render", str(gif), "--seed", "5"]
    result = runner.invoke(app, [*argv, "--out", str(out), "--json", "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["seed"] == 5
    assert summary["config"]["theta"] == [0.0] * 6
    results = summary["results"]
    assert results["steps"] == dp.episode_length(np.zeros(6)) == gif_info(gif)[0] == 5
    assert not results["balanced"]
    assert results["failure"] == "pole 2 past 36 deg"
    assert pole_angle(last_gif_frame(gif), POLE_2) > 36
    assert summary["files"] == ["filmstrip.png", "trajectory.csv", "summary.json"]
    assert len(rows(out / "trajectory.csv")) == 6


def test_replay_numbers_may_start_with_a_minus(runner, tmp_path: Path) -> None:
    theta = ",".join(repr(v) for v in dp.THETA_STAR)  # "-4.19408,..."
    out = tmp_path / "dp"
    result = runner.invoke(app, ["doublepole", "--replay", theta, "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    results = json.loads(result.stdout)["results"]
    assert results["policy"]["theta_star"]
    assert results["steps"] == 1000
    assert results["balanced"]
    assert results["animation"] is None  # no --render: the trajectory and filmstrip only


@pytest.mark.slow
def test_done_when_a_trained_policy_and_theta_star_animate(runner, tmp_path: Path) -> None:
    """The commands of docs/animation.md: a saved nobias policy and theta*, as watchable GIFs."""
    from PIL import Image

    from orlcli.output.animation import MAX_BYTES

    run = tmp_path / "runs" / "x"
    train = ["neuroevo", "--no-bias", "--trials", "1", "--budget", "300", "--seed", "4"]
    result = runner.invoke(app, [*train, "--test-episodes", "5", "--no-plots", "--out", str(run)])
    assert result.exit_code == 0, result.output
    policy = run / "policies" / "nobias-1.json"
    solved_on = json.loads(policy.read_text())["solved_on_reset_seed"]
    assert solved_on is not None  # seed 4 solves
    pole, ev = tmp_path / "pole.gif", tmp_path / "ev"
    argv = ["neuroevo", "--evaluate", str(policy), "--render", str(pole), "--out", str(ev)]
    assert runner.invoke(app, argv).exit_code == 0
    gym = gymnasium_episode(*_vector_and_bias(policy), solved_on)
    frames, _ = gif_info(pole)
    assert frames == gym.steps == load_summary(ev)["results"]["episode"]["steps"] == 500
    assert pole.stat().st_size < MAX_BYTES
    dp_gif, dp_out = tmp_path / "dp.gif", tmp_path / "dpout"
    argv = ["doublepole", "--replay", "theta*", "--render", str(dp_gif), "--out", str(dp_out)]
    assert runner.invoke(app, argv).exit_code == 0
    frames, durations = gif_info(dp_gif)
    assert frames == dp.episode_length(np.array(dp.THETA_STAR)) == 1000
    assert set(durations) == {20}
    assert dp_gif.stat().st_size < MAX_BYTES
    image = Image.open(dp_gif)
    for k in (1, 250, 500):
        image.seek(k - 1)
        frame = np.asarray(image.convert("RGB"))
        assert abs(pole_angle(frame, POLE_1)) < 10
        assert abs(pole_angle(frame, POLE_2)) < 15


def _vector_and_bias(path: Path) -> tuple[np.ndarray, bool]:
    from orlcli.inputs import read_policy_file

    vector, bias, _ = read_policy_file(path)
    return vector, bias


@pytest.mark.slow
def test_best_policy_media_of_training_runs(runner, tmp_path: Path) -> None:
    """What ``orl report`` embeds: the best policy of a run, with the length training measured."""
    from PIL import Image

    from orlcli.output.animation import best_policy_media

    dp_run = tmp_path / "dp"
    argv = ["doublepole", "--optimizer", "random", "--theta-max", "1", "--trials", "3"]
    argv += ["--budget", "30", "--seed", "2", "--no-plots", "--out", str(dp_run)]
    assert runner.invoke(app, argv).exit_code == 0
    media = best_policy_media(dp_run, max_frames=50)
    best = max(int(r["best_steps"]) for r in rows(dp_run / "trials.csv"))
    assert media is not None
    assert media.steps == best
    assert media.frames == min(best, 50)
    assert Image.open(io.BytesIO(media.gif)).n_frames == media.frames
    assert Image.open(io.BytesIO(media.filmstrip)).format == "PNG"
    assert "trial" in media.caption
    assert f"{best} steps" in media.caption
    ne_run = tmp_path / "ne"
    argv = ["neuroevo", "--no-bias", "--trials", "2", "--budget", "100", "--seed", "4"]
    assert runner.invoke(app, [*argv, "--test-episodes", "4", "--out", str(ne_run)]).exit_code == 0
    media = best_policy_media(ne_run, max_frames=30)
    assert media is not None
    assert media.frames == min(media.steps, 30)
    assert "policies/nobias-" in media.caption
    assert best_policy_media(tmp_path) is None  # not a run directory


@pytest.mark.slow
def test_best_policy_media_of_replay_and_retest_runs(runner, tmp_path: Path) -> None:
    from PIL import Image

    from orlcli.output.animation import best_policy_media

    policy = write_policy(tmp_path / "p.json", np.zeros(25), None)
    plain, rendered, linear = tmp_path / "plain", tmp_path / "rendered", tmp_path / "linear"
    base = ["neuroevo", "--evaluate", str(policy), "--test-episodes", "3", "--seed", "2"]
    assert runner.invoke(app, [*base, "--out", str(plain)]).exit_code == 0
    gif = str(tmp_path / "a.gif")
    assert runner.invoke(app, [*base, "--render", gif, "--out", str(rendered)]).exit_code == 0
    argv = ["doublepole", "--replay", "0,0,0,0,0,0", "--out", str(linear)]
    assert runner.invoke(app, argv).exit_code == 0
    first = rows(plain / "test_episodes.csv")[0]
    for directory, steps in (
        (plain, int(first["steps"])),
        (rendered, int(first["steps"])),
        (linear, 5),
    ):
        media = best_policy_media(directory)
        assert media is not None, directory
        assert media.steps == media.frames == steps, directory
        assert Image.open(io.BytesIO(media.gif)).n_frames == steps
    assert "first test start" in best_policy_media(plain).caption
    (linear / "trajectory.csv").write_text("step,time_s\n0,0.0\n")  # cut short
    assert best_policy_media(linear) is None
