"""Animations: frames drawn from the kernels' states, read back from their pixels; GIF, MP4, size.

Angles are measured in the frames' pixels (``framecheck``), not taken from the drawing
code: a pole that balances is upright in frames 1, 250 and 500, and the last frame of a
failed episode shows it past the failure angle.
"""

from __future__ import annotations

import io
import math
import os
import stat
import sys
from pathlib import Path

import numpy as np
import pytest
from framecheck import POLE_1, POLE_2, pole_angle

from orlcli.envs import cartpole
from orlcli.envs import doublepole as dp
from orlcli.errors import ConfigError
from orlcli.experiments.replay import cartpole_episode, doublepole_episode
from orlcli.output import animation as an

#: A bias-free 4-5-1 network that balances CartPole-v1 from every start tried: one hidden
#: unit pushes towards the side the pole leans to (a PD law on x, x_dot, theta, theta_dot).
BALANCER = np.zeros(25)
BALANCER[0:4] = (0.05, 0.2, 1.0, 0.3)
BALANCER[20] = 1.0
CARTPOLE_LIMIT = math.degrees(cartpole.THETA_THRESHOLD)  # 12
DOUBLE_LIMIT = math.degrees(dp.ANGLE_LIMIT)  # 36


def gif_frames(data: bytes, wanted: list[int]) -> dict[int, np.ndarray]:
    """Frames ``wanted`` (1-based) of a GIF, as RGB arrays, and the frame count under key 0."""
    from PIL import Image

    image = Image.open(io.BytesIO(data))
    out = {0: image.n_frames}
    for k in wanted:
        image.seek(k - 1)
        out[k] = np.asarray(image.convert("RGB"))
    return out


@pytest.fixture(scope="module")
def balanced_cartpole():
    episode = cartpole_episode(BALANCER, False, 7)
    assert episode.length == 500
    assert episode.failure is None
    return episode


@pytest.fixture(scope="module")
def theta_star():
    episode = doublepole_episode(np.array(dp.THETA_STAR))
    assert episode.length == 1000
    assert episode.failure is None
    return episode


def test_cartpole_frames_1_250_500_show_the_pole_upright(balanced_cartpole) -> None:
    stage = an.Stage("cartpole")
    for k in (1, 250, 500):
        frame = stage.frame(balanced_cartpole, k)
        assert frame.shape == (an.HEIGHT, an.WIDTH, 3)
        assert frame.dtype == np.uint8
        measured = pole_angle(frame, POLE_1)
        assert measured == pytest.approx(math.degrees(balanced_cartpole.states[k][2]), abs=0.5)
        assert abs(measured) < CARTPOLE_LIMIT - 1


def test_cartpole_last_frame_of_a_failed_episode_is_past_12_degrees() -> None:
    episode = cartpole_episode(np.zeros(25), False, 1)  # always pushes left: the pole falls right
    assert (
        episode.length
        == cartpole.rollout_policy(np.zeros(25), False, cartpole.reset_states([1]))[0]
    )
    assert episode.failure == "pole past 12 deg"
    frame = an.Stage("cartpole").frame(episode, episode.length)
    assert pole_angle(frame, POLE_1) > CARTPOLE_LIMIT
    assert pole_angle(an.Stage("cartpole").frame(episode, 1), POLE_1) < CARTPOLE_LIMIT


def test_double_pole_frames_1_250_500_show_both_poles_upright(theta_star) -> None:
    stage = an.Stage("doublepole", width=1120)  # twice the default: the short pole is 0.1 m
    for k in (1, 250, 500):
        frame = stage.frame(theta_star, k)
        long_pole, short_pole = (pole_angle(frame, c) for c in (POLE_1, POLE_2))
        assert long_pole == pytest.approx(math.degrees(theta_star.states[k][2]), abs=0.5)
        assert short_pole == pytest.approx(math.degrees(theta_star.states[k][4]), abs=5)
        assert abs(long_pole) < 10
        assert abs(short_pole) < 10


def test_double_pole_last_frame_of_a_failed_episode_is_past_36_degrees() -> None:
    episode = doublepole_episode(np.zeros(6))
    assert episode.length == dp.episode_length(np.zeros(6)) == 5
    assert episode.failure == "pole 2 past 36 deg"
    frame = an.Stage("doublepole").frame(episode, episode.length)
    assert pole_angle(frame, POLE_2) > DOUBLE_LIMIT
    assert abs(pole_angle(frame, POLE_1)) < DOUBLE_LIMIT


def test_drawn_poles_are_to_scale() -> None:
    state = np.array([0.3, 0.0, 0.2, 0.0, -0.4, 0.0])
    long_pole, short_pole = an.poles_of("doublepole", state)
    for pole, length in ((long_pole, 2 * dp.LENGTH_1), (short_pole, 2 * dp.LENGTH_2)):
        assert math.dist(pole.hinge, pole.tip) == pytest.approx(length)
    assert long_pole.tip[0] > long_pole.hinge[0]
    assert short_pole.tip[0] < short_pole.hinge[0]
    (pole,) = an.poles_of("cartpole", np.array([-1.0, 0.0, 0.1, 0.0]))
    assert math.dist(pole.hinge, pole.tip) == pytest.approx(2 * cartpole.LENGTH)


def test_frame_steps_caps_and_drops_frames_keeping_the_last() -> None:
    assert an.frame_steps(5) == [1, 2, 3, 4, 5]
    assert an.frame_steps(500, max_frames=3) == [1, 2, 3]
    assert an.frame_steps(10, stride=4) == [4, 8, 10]
    assert an.frame_steps(3, max_frames=10) == [1, 2, 3]


def test_overlay_numbers_fill_the_gaps_of_the_labels() -> None:
    labels, numbers, ends = an.overlay_line(250, 500, 5.0, -10.0)
    assert labels == "step    /500  t =       s  F =         N"
    assert numbers == ["250", "5.00", "-10.0"]
    line = list(labels)
    for number, end in zip(numbers, ends, strict=True):
        line[end - len(number) : end] = number
    assert "".join(line) == "step 250/500  t =  5.00 s  F =   -10.0 N"


def test_short_gif_has_one_frame_per_step_and_real_time_delays() -> None:
    from PIL import Image

    episode = doublepole_episode(np.zeros(6))
    data, info = an.animation_bytes(episode)
    image = Image.open(io.BytesIO(data))
    assert image.format == "GIF"
    assert image.n_frames == info.frames == episode.length
    assert image.info["duration"] == 20
    assert image.info["loop"] == 0
    assert (info.stride, info.fps, info.width, info.height) == (1, 50.0, 560, 200)
    assert info.bytes == len(data)
    image.seek(episode.length - 1)
    assert pole_angle(np.asarray(image.convert("RGB")), POLE_2) > DOUBLE_LIMIT


def test_frames_are_dropped_to_keep_a_file_small_and_real_time() -> None:
    episode = cartpole_episode(BALANCER, False, 3)
    _, full = an.animation_bytes(episode, max_frames=60)
    data, small = an.animation_bytes(episode, max_frames=60, max_bytes=full.bytes // 2)
    assert small.bytes == len(data) <= full.bytes // 2
    assert small.stride >= 2
    assert small.fps == pytest.approx(50 / small.stride)
    assert small.frames == len(an.frame_steps(60, None, small.stride))


def test_filmstrip_is_four_frames_two_to_a_row_the_text_column_wide(theta_star) -> None:
    from PIL import Image

    from orlcli.output.plotting import PRINT_WIDTH_IN

    png = an.filmstrip_png(theta_star)
    image = Image.open(io.BytesIO(png))
    assert image.format == "PNG"
    assert an.FILMSTRIP_FRAMES == 4
    dpi = image.info["dpi"][0]
    assert dpi == pytest.approx(an.FILMSTRIP_DPI, rel=1e-3)
    assert image.size[0] / dpi == pytest.approx(PRINT_WIDTH_IN, abs=0.01)  # prints at 100%
    width = an.filmstrip_frame_width()
    assert 2 * width > 0.95 * image.size[0]  # two frames fill a row
    pixels = np.asarray(image.convert("RGB"))
    rows, cols = pixels.shape[:2]
    last = pixels[rows // 2 :, cols // 2 :]  # frame 4: step 1000
    assert pole_angle(last, POLE_1) == pytest.approx(math.degrees(theta_star.states[-1][2]), abs=1)
    assert an.filmstrip_steps(theta_star.length) == [1, 334, 667, 1000]


def test_filmstrip_frames_are_the_stage_drawn_without_words(theta_star) -> None:
    figure = an.filmstrip_figure(theta_star)
    titles = [ax.get_title(loc="left") for ax in figure.axes]
    assert titles[0].startswith("step 1/1000")
    assert titles[-1].startswith("step 1000/1000")
    (image,) = figure.axes[0].get_images()
    frame = next(an.frames(theta_star, [1], width=an.filmstrip_frame_width(), labelled=False))
    assert np.array_equal(image.get_array(), frame)
    stage = an.Stage("doublepole", labelled=False)
    assert not any(text.get_visible() for text in stage.axes.texts)


def test_state_frame_draws_gymnasium_cartpole_without_pygame() -> None:
    import gymnasium

    env = gymnasium.make("CartPole-v1")
    env.reset(seed=11)
    for _ in range(6):
        assert not env.step(0)[2]
    state = np.array(env.unwrapped.state)
    frame = an.state_frame("cartpole", state, step=6)
    assert frame.shape == (200, 560, 3)
    assert frame.dtype == np.uint8
    assert pole_angle(frame, POLE_1) == pytest.approx(math.degrees(state[2]), abs=0.5)
    env.close()


# ----------------------------------------------------------------------------- files


def test_check_animation_path_refuses_what_it_cannot_write(tmp_path: Path, monkeypatch) -> None:
    for bad in ("out.png", "out", "out.gif.txt"):
        with pytest.raises(ConfigError, match=r"gif or \.mp4") as caught:
            an.check_animation_path(tmp_path / bad)
        assert caught.value.option == "--render"
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(ConfigError, match="ffmpeg"):
        an.check_animation_path(tmp_path / "out.mp4")
    existing = tmp_path / "old.gif"
    existing.write_bytes(b"GIF89a")
    with pytest.raises(ConfigError, match="--force"):
        an.check_animation_path(existing)
    assert an.check_animation_path(existing, force=True) == existing
    (tmp_path / "dir.gif").mkdir()
    with pytest.raises(ConfigError, match="directory"):
        an.check_animation_path(tmp_path / "dir.gif")


def test_check_animation_path_refuses_a_directory_it_cannot_write_in(tmp_path: Path) -> None:
    regular = tmp_path / "file"
    regular.write_text("x")
    cases = [
        (regular / "x.gif", "file is not a directory"),  # the parent is a regular file
        (regular / "a" / "b" / "x.gif", "file is not a directory"),  # and would be made
    ]
    if os.path.isdir("/proc/self"):  # root passes os.access there, but nothing is created
        cases.append((Path("/proc/x.gif"), "/proc: "))
    for bad, needle in cases:
        with pytest.raises(ConfigError, match=needle) as caught:
            an.check_animation_path(bad)
        message = caught.value.message()
        assert message.startswith("--render accepts a .gif or .mp4 file in a directory")
        assert str(bad) in message
        assert "\n" not in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_check_animation_path_refuses_a_read_only_directory(tmp_path: Path, monkeypatch) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path, mode, **kwargs):  # what a user who is not root is told
        if Path(path) == locked and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(an.os, "access", access)
    for bad in (locked / "x.gif", locked / "new" / "x.mp4"):
        if bad.suffix == ".mp4":
            fake_ffmpeg(tmp_path)
            monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")
        with pytest.raises(ConfigError, match="directory orl can write") as caught:
            an.check_animation_path(bad)
        assert f"({locked}: Permission denied)" in caught.value.message()


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes read-only directories"
)
def test_check_animation_path_refuses_a_chmod_read_only_directory(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        with pytest.raises(ConfigError, match="directory orl can write"):
            an.check_animation_path(locked / "x.gif")
    finally:
        locked.chmod(0o755)


def test_check_animation_path_accepts_a_directory_to_be_made(tmp_path: Path) -> None:
    """A missing parent is fine if it can be created; the check creates nothing."""
    target = tmp_path / "new" / "deeper" / "x.gif"
    assert an.check_animation_path(target) == target
    assert an.check_animation_path(Path("relative-x.gif")) == Path("relative-x.gif")
    assert list(tmp_path.iterdir()) == []  # neither the directories nor a probe file remain


#: The first box of an MP4 file: its size, then ``ftyp`` and the brand.
MP4_HEAD = b"\x00\x00\x00\x18ftypisom"


def fake_ffmpeg(directory: Path) -> Path:
    """An ``ffmpeg`` that checks the raw frames it is piped and writes its arguments as output."""
    script = directory / "ffmpeg"
    script.write_text(
        f"#!{sys.executable}\n"
        "import sys, json\n"
        "args = sys.argv[1:]\n"
        "w, h = map(int, args[args.index('-s') + 1].split('x'))\n"
        "data = sys.stdin.buffer.read()\n"
        "assert len(data) % (w * h * 3) == 0, len(data)\n"
        "frames = len(data) // (w * h * 3)\n"
        "body = json.dumps({'args': args, 'frames': frames}).encode()\n"
        f"open(args[-1], 'wb').write({MP4_HEAD!r} + body)\n"
    )
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


def test_mp4_goes_through_ffmpeg_at_the_episode_frame_rate(tmp_path: Path, monkeypatch) -> None:
    import json

    fake_ffmpeg(tmp_path)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")
    episode = doublepole_episode(np.zeros(6))
    info = an.write_animation(tmp_path / "fall.mp4", episode)
    data = (tmp_path / "fall.mp4").read_bytes()
    assert data.startswith(MP4_HEAD)
    assert an.is_mp4(data)
    written = json.loads(data[len(MP4_HEAD) :])
    assert written["frames"] == info.frames == episode.length
    args = written["args"]
    assert args[args.index("-r") + 1] == "50"
    assert args[args.index("-s") + 1] == "560x200"
    assert "libx264" in args
    assert info.file == str((tmp_path / "fall.mp4").resolve())


@pytest.mark.slow
@pytest.mark.skipif(an.ffmpeg_binary() is None, reason="no ffmpeg binary on PATH")
def test_real_ffmpeg_writes_an_mp4(tmp_path: Path, theta_star) -> None:
    info = an.write_animation(tmp_path / "dp.mp4", theta_star, max_frames=100)
    head = (tmp_path / "dp.mp4").read_bytes()[:12]
    assert head[4:8] == b"ftyp"
    assert info.frames == 100
    assert info.bytes < an.MAX_BYTES


@pytest.mark.slow
def test_full_cartpole_gif_500_frames_under_5_mb(balanced_cartpole, tmp_path: Path) -> None:
    info = an.write_animation(tmp_path / "pole.gif", balanced_cartpole)
    data = (tmp_path / "pole.gif").read_bytes()
    frames = gif_frames(data, [1, 250, 500])
    assert frames[0] == info.frames == balanced_cartpole.length == 500
    assert info.stride == 1
    assert len(data) == info.bytes < an.MAX_BYTES
    for k in (1, 250, 500):
        measured = pole_angle(frames[k], POLE_1)
        assert measured == pytest.approx(math.degrees(balanced_cartpole.states[k][2]), abs=0.5)


@pytest.mark.slow
def test_full_double_pole_gif_1000_frames_under_5_mb(theta_star, tmp_path: Path) -> None:
    info = an.write_animation(tmp_path / "dp.gif", theta_star)
    data = (tmp_path / "dp.gif").read_bytes()
    frames = gif_frames(data, [1, 250, 500, 1000])
    assert frames[0] == info.frames == theta_star.length == 1000
    assert info.stride == 1
    assert len(data) == info.bytes < an.MAX_BYTES
    for k in (1, 250, 500, 1000):
        long_pole, short_pole = (pole_angle(frames[k], c) for c in (POLE_1, POLE_2))
        assert long_pole == pytest.approx(math.degrees(theta_star.states[k][2]), abs=0.5)
        assert short_pole == pytest.approx(math.degrees(theta_star.states[k][4]), abs=6)
        assert abs(long_pole) < DOUBLE_LIMIT
        assert abs(short_pole) < DOUBLE_LIMIT


def doc_snippets() -> list[str]:
    text = (Path(__file__).resolve().parents[2] / "docs" / "animation.md").read_text()
    return [block.split("```", 1)[0] for block in text.split("```python\n")[1:]]


def test_the_docs_python_snippets_run(tmp_path: Path, monkeypatch, capsys) -> None:
    from PIL import Image

    monkeypatch.chdir(tmp_path)
    gym_snippet, _signature, from_python = doc_snippets()
    namespace: dict = {}
    exec(gym_snippet, namespace)
    assert namespace["frame"].shape == (200, 560, 3)
    exec(from_python, {})
    assert capsys.readouterr().out == "1000 100\n"
    assert Image.open(tmp_path / "dp.gif").n_frames == 100


# ----------------------------------------------------------------------------- ffmpeg failures


def bad_ffmpeg(directory: Path, body: str, monkeypatch) -> Path:
    """An ``ffmpeg`` on PATH that runs the shell ``body`` (its output file is ``$out``)."""
    script = directory / "ffmpeg"
    script.write_text(f"#!/bin/sh\nfor out; do :; done\n{body}\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{directory}{os.pathsep}{os.environ['PATH']}")
    return script


@pytest.fixture(scope="module")
def short_episode():
    episode = doublepole_episode(np.zeros(6))  # falls after 5 steps: 5 frames
    assert episode.length == 5
    return episode


def test_ffmpeg_timeout_scales_with_the_frames_within_a_floor_and_a_ceiling() -> None:
    assert an.ffmpeg_timeout(1) == an.FFMPEG_MIN_SECONDS == 30
    assert an.ffmpeg_timeout(1000) == pytest.approx(1000 * an.FFMPEG_SECONDS_PER_FRAME) == 100
    assert an.ffmpeg_timeout(10**6) == an.FFMPEG_MAX_SECONDS == 600
    assert an.ffmpeg_timeout(2000) > an.ffmpeg_timeout(1000)


def process_gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie, waiting for a reaper, has ended too)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads /proc")
def test_an_ffmpeg_that_never_exits_is_killed_with_what_it_started(
    tmp_path: Path, monkeypatch, short_episode
) -> None:
    import time

    from orlcli.errors import RunError

    pids = tmp_path / "pids"
    # A child that would hold the pipes open after the shell itself is killed.
    bad_ffmpeg(tmp_path, f"sleep 1000 &\necho $! > {pids}\nwait", monkeypatch)
    monkeypatch.setattr(an, "FFMPEG_MIN_SECONDS", 0.5)
    monkeypatch.setattr(an, "FFMPEG_MAX_SECONDS", 0.5)
    started = time.monotonic()
    with pytest.raises(RunError, match=r"did not finish encoding 5 frames in 0\.5 s") as caught:
        an.write_animation(tmp_path / "x.mp4", short_episode)
    assert time.monotonic() - started < 10
    assert "\n" not in str(caught.value)
    assert "no MP4 written" in str(caught.value)
    assert not (tmp_path / "x.mp4").exists()
    sleeper = int(pids.read_text())
    deadline = time.monotonic() + 5
    while not process_gone(sleeper) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert process_gone(sleeper)


def test_mp4_bytes_takes_an_explicit_timeout(tmp_path: Path, monkeypatch, short_episode) -> None:
    from orlcli.errors import RunError

    bad_ffmpeg(tmp_path, "exec sleep 1000", monkeypatch)
    images = [an.Stage("doublepole").frame(short_episode, 1)]
    with pytest.raises(RunError, match=r"in 0\.2 s"):
        an.mp4_bytes(images, 50.0, timeout=0.2)


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("cat > /dev/null; exit 0", "exited 0 but wrote no file"),
        (': > "$out"', "exited 0 but wrote an empty file"),
        ('cat > /dev/null; echo "junk, not a video" > "$out"', "exited 0 but wrote not an MP4"),
        ('printf "line one\\nUnknown encoder libx264\\n" >&2; exit 3', "exit code 3: Unknown"),
    ],
    ids=["nothing", "empty", "junk", "fails"],
)
def test_an_ffmpeg_that_writes_no_mp4_is_a_run_error(
    tmp_path: Path, monkeypatch, short_episode, body: str, needle: str
) -> None:
    from orlcli.errors import RunError

    bad_ffmpeg(tmp_path, body, monkeypatch)
    with pytest.raises(RunError, match=needle) as caught:
        an.write_animation(tmp_path / "x.mp4", short_episode)
    assert "\n" not in str(caught.value)
    assert not (tmp_path / "x.mp4").exists()


def test_an_unwritable_render_file_at_write_time_is_a_run_error(
    tmp_path: Path, short_episode
) -> None:
    from orlcli.errors import RunError

    blocker = tmp_path / "blocker"
    blocker.write_text("a file where the directory was to be")
    with pytest.raises(RunError, match="could not write the --render file"):
        an.write_animation(blocker / "x.gif", short_episode)
