"""Animations of CartPole and double-pole episodes, without pygame: matplotlib's Agg and Pillow.

A ``Stage`` is one matplotlib ``Figure`` (no pyplot) on an Agg canvas. The still parts
(the track, its +-2.4 m limits, the caption) are drawn once and kept as a bitmap; each
frame restores that bitmap and draws only the moving artists (cart, poles, the failure
angles around the hinge, the force arrow, the overlay with step, time and force), then
reads the canvas's RGBA buffer. Frame ``k`` (1..T) shows the state after step ``k``, so
an episode of T steps has T frames and the last one shows the state that ended it.

The GIF is written by Pillow (which matplotlib depends on) with one shared palette;
an MP4 needs an ``ffmpeg`` binary on PATH, run with a timeout (``ffmpeg_timeout``) and
trusted only once its output starts like an MP4 (``RunError`` otherwise). Playback is
real time: one frame per ``time_step`` (0.02 s, 50 fps, for both systems). A file that
would exceed ``MAX_BYTES`` is re-encoded drawing every 2nd (3rd, ...) step, at a frame
rate that keeps real time; at the default size no CartPole or double-pole episode needs
that.

Geometry is to scale: 100 pixels per metre at the default 560 x 200 pixels. The
CartPole pole is 1 m long (twice gymnasium's half-length 0.5); the double pole's poles
are 1 m and 0.1 m. The two poles share one hinge in the model; they are drawn 0.12 m
apart so the short one is not hidden behind the long one.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from orlcli.envs import cartpole
from orlcli.envs import doublepole as dp
from orlcli.errors import ConfigError, RunError
from orlcli.experiments.replay import (
    ANIMATION_SUFFIXES,
    CARTPOLE,
    DOUBLEPOLE,
    AnimationFile,
    Episode,
    failure_of,
)
from orlcli.progress import SILENT, Progress

#: The largest animation file written, in bytes.
MAX_BYTES = 5_000_000
#: Default frame size in pixels (even, as H.264 needs) and the world it shows, in metres.
WIDTH, HEIGHT = 560, 200
WORLD_WIDTH, WORLD_BOTTOM = 5.6, -0.35
DPI = 100
CART_WIDTH, CART_HEIGHT = 0.5, 0.25
#: Frames of a filmstrip (the PDF report's stand-in for the animation), and frames per row:
#: two frames to a row of the report's text column are 3.1 in wide, poles and all visible.
FILMSTRIP_FRAMES = 4
FILMSTRIP_COLUMNS = 2
#: Resolution of the filmstrip PNG (written into it): at it the PNG is the text column wide,
#: so it prints at its natural size with every word at its point size.
FILMSTRIP_DPI = 200
#: Pixels between two frames of a filmstrip, and on its left and right.
FILMSTRIP_GAP, FILMSTRIP_MARGIN = 20, 3  # so the PNG stays under 6.3 in (pHYs rounds)

_TRACK = "#555555"
_LIMIT = "#c0392b"
_CART = "#2c3e50"
_POLE_1 = "#cc9966"  # gymnasium's pole colour
_POLE_2 = "#2e86de"
_WEDGE = "#e6a19a"
_FORCE = "#27ae60"
#: Pole widths (m), thick enough that the pole's colour survives antialiasing.
_POLE_WIDTH_1, _POLE_WIDTH_2 = 0.07, 0.045


@dataclass(frozen=True)
class Pole:
    """A pole as drawn: hinge and tip in metres (world coordinates), and its colour."""

    hinge: tuple[float, float]
    tip: tuple[float, float]
    color: str


def _system(system: str) -> dict[str, Any]:
    if system == CARTPOLE:
        return {
            "poles": ((2 * cartpole.LENGTH, 0.0, _POLE_1, _POLE_WIDTH_1),),
            "angles": (2,),
            "limit": cartpole.THETA_THRESHOLD,
            "track": cartpole.X_THRESHOLD,
            "name": "CartPole-v1",
        }
    if system == DOUBLEPOLE:
        return {
            "poles": (
                (2 * dp.LENGTH_1, -0.06, _POLE_1, _POLE_WIDTH_1),
                (2 * dp.LENGTH_2, 0.06, _POLE_2, _POLE_WIDTH_2),
            ),
            "angles": (2, 4),
            "limit": dp.ANGLE_LIMIT,
            "track": dp.X_LIMIT,
            "name": "double pole",
        }
    raise ValueError(f"system must be {CARTPOLE!r} or {DOUBLEPOLE!r}, got {system!r}")


def poles_of(system: str, state: np.ndarray) -> list[Pole]:
    """Where the poles of ``state`` are drawn (angles from vertical, positive to the right)."""
    spec = _system(system)
    x = float(state[0])
    out = []
    for (length, offset, color, _), index in zip(spec["poles"], spec["angles"], strict=True):
        theta = float(state[index])
        hinge = (x + offset, CART_HEIGHT)
        tip = (hinge[0] + length * math.sin(theta), hinge[1] + length * math.cos(theta))
        out.append(Pole(hinge, tip, color))
    return out


def frame_height(width: int) -> int:
    """The (even) height of a frame ``width`` pixels wide, at the stage's aspect ratio."""
    return 2 * round(width * HEIGHT / WIDTH / 2)


class Stage:
    """One figure on an Agg canvas whose moving artists are redrawn for each frame.

    ``labelled=False`` draws the scene without any words (limits, caption, overlay): the
    filmstrip writes them around its frames, at sizes that read on paper.
    """

    def __init__(
        self, system: str, *, width: int = WIDTH, title: str = "", labelled: bool = True
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        if not 160 <= width <= 4000:
            raise ValueError(f"width must be from 160 to 4000 pixels, got {width}")
        self.system = system
        self.spec = _system(system)
        self.width, self.height = int(width), frame_height(width)
        self.figure = Figure(figsize=(self.width / DPI, self.height / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.figure.add_axes((0.0, 0.0, 1.0, 1.0))
        metres = WORLD_WIDTH / self.width  # per pixel, both axes
        ax.set_xlim(-WORLD_WIDTH / 2, WORLD_WIDTH / 2)
        ax.set_ylim(WORLD_BOTTOM, WORLD_BOTTOM + self.height * metres)
        ax.set_axis_off()
        self.axes = ax
        points = 72.0 / DPI / metres  # line width in points of one metre
        font = max(6.0, 9.0 * self.width / WIDTH)
        track = self.spec["track"]
        ax.plot([-track - 0.3, track + 0.3], [0, 0], color=_TRACK, lw=2, solid_capstyle="butt")
        for side in (-1, 1):
            ax.plot([side * track] * 2, [-0.12, 0.18], color=_LIMIT, lw=2.5)
            label = f"{side * track:+.1f} m"
            ax.text(side * track, -0.16, label, color=_LIMIT, ha="center", va="top", fontsize=font)
        ax.text(0.99, 0.97, title or self.spec["name"], transform=ax.transAxes, ha="right",
                va="top", fontsize=font, color="#333333", linespacing=1.3)  # fmt: skip
        self.cart = Rectangle((0, 0), CART_WIDTH, CART_HEIGHT, color=_CART, animated=True)
        ax.add_patch(self.cart)
        self.wedge = Line2D([], [], color=_WEDGE, lw=1.2, ls=(0, (4, 3)), animated=True)
        self.force = Line2D([], [], color=_FORCE, lw=2.5, markevery=[1], ms=7, animated=True)
        self.poles = [
            Line2D([], [], color=c, lw=w * points, solid_capstyle="butt", animated=True)
            for _, _, c, w in self.spec["poles"]
        ]
        for artist in (self.wedge, self.force, *self.poles):
            ax.add_line(artist)
        degrees = round(math.degrees(self.spec["limit"]))
        legend = f"dashed: the \u00b1{degrees}\u00b0 failure angles"
        ax.text(0.0, -0.16, legend, ha="center", va="top", fontsize=0.85 * font, color=_WEDGE)
        style: dict[str, Any] = {"fontsize": font, "family": "DejaVu Sans Mono", "va": "top"}
        # The overlay's labels are still (drawn once); only its numbers are drawn per frame.
        self.labels = ax.text(0.01, 0.97, "", transform=ax.transAxes, **style)
        self.numbers = [
            ax.text(0.01, 0.97, "", transform=ax.transAxes, ha="right", animated=True, **style)
            for _ in range(3)
        ]
        self.verdict = ax.text(0.01, 0.84, "", transform=ax.transAxes, color=_LIMIT,
                               animated=True, **style)  # fmt: skip
        if not labelled:
            for text in ax.texts:
                text.set_visible(False)
        self._background: Any = None
        self._steps: int | None = None

    def _still(self, steps: int) -> None:
        """Draw the still parts for episodes of ``steps`` steps, and keep them as a bitmap."""
        if self._steps != steps:
            labels, _, ends = overlay_line(0, steps, 0.0, None)
            self.labels.set_text(labels)
            # Each number ends at its column: a monospace character is one fixed advance.
            renderer = self.canvas.get_renderer()
            advance = (
                renderer.get_text_width_height_descent(
                    "0" * 40, self.labels.get_fontproperties(), ismath=False
                )[0]
                / 40
            )
            for text, column in zip(self.numbers, ends, strict=True):
                text.set_x(0.01 + column * advance / self.width)
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.figure.bbox)
            self._steps = steps

    def draw(
        self, state: np.ndarray, *, step: int, steps: int, time_s: float, force: float | None
    ) -> np.ndarray:
        """The frame of ``state`` after ``step`` of ``steps``: an (H, W, 3) uint8 array."""
        x = float(state[0])
        self.cart.set_xy((x - CART_WIDTH / 2, 0.0))
        limit, reach = self.spec["limit"], 1.15 * self.spec["poles"][0][0]
        dx, dy = reach * math.sin(limit), CART_HEIGHT + reach * math.cos(limit)
        self.wedge.set_data([x - dx, x, x + dx], [dy, CART_HEIGHT, dy])
        for line, pole in zip(self.poles, poles_of(self.system, state), strict=True):
            line.set_data([pole.hinge[0], pole.tip[0]], [pole.hinge[1], pole.tip[1]])
        if force:
            sign = 1.0 if force > 0 else -1.0
            start = x + sign * CART_WIDTH / 2
            end = start + sign * 0.5 * min(abs(force), 20.0) / 20.0
            self.force.set_data([start, end], [CART_HEIGHT / 2] * 2)
            self.force.set_marker(">" if force > 0 else "<")
        else:
            self.force.set_data([], [])
        _, numbers, _ = overlay_line(step, steps, time_s, force)
        for text, number in zip(self.numbers, numbers, strict=True):
            text.set_text(number)
        failure = failure_of(self.system, state)
        self.verdict.set_text("" if failure is None else f"failed: {failure}")
        self._still(steps)
        self.canvas.restore_region(self._background)
        for artist in (self.wedge, self.cart, self.force, *self.poles, *self.numbers):
            self.figure.draw_artist(artist)
        if failure is not None:
            self.figure.draw_artist(self.verdict)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def frame(self, episode: Episode, step: int) -> np.ndarray:
        """Frame ``step`` (1..T) of ``episode``: the state after that step."""
        if not 1 <= step <= episode.length:
            raise ValueError(f"step must be from 1 to {episode.length}, got {step}")
        return self.draw(
            episode.states[step],
            step=step,
            steps=episode.length,
            time_s=step * episode.time_step,
            force=float(episode.forces[step - 1]),
        )


def overlay_line(
    step: int, steps: int, time_s: float, force: float | None
) -> tuple[str, list[str], list[int]]:
    """The overlay line: its labels (drawn once), its numbers, and the column each number ends.

    In a monospace font each number, right-aligned at its column, fills its gap exactly.
    """
    numbers = [str(step), f"{time_s:.2f}", "-" if force is None else f"{force:+.1f}"]
    widths = (len(str(steps)), 5, 7)
    text, ends = "", []
    for label, width in zip(("step ", f"/{steps}  t = ", " s  F = "), widths, strict=True):
        text += label + " " * width
        ends.append(len(text))
    return text + " N", numbers, ends


def state_frame(system: str, state: Sequence[float], *, step: int = 0, width: int = WIDTH):
    """One frame of a bare state, as (H, W, 3) uint8: ``DoublePoleEnv.render``'s picture.

    It draws a state of gymnasium's own ``CartPole-v1`` too (``env.unwrapped.state``),
    whose ``render()`` needs pygame.
    """
    steps = cartpole.MAX_STEPS if system == CARTPOLE else dp.MAX_STEPS
    time_s = step * (cartpole.TAU if system == CARTPOLE else dp.SUBSTEPS * dp.TAU)
    array = np.asarray(state, dtype=np.float64)
    return Stage(system, width=width).draw(array, step=step, steps=steps, time_s=time_s, force=None)


def frame_steps(length: int, max_frames: int | None = None, stride: int = 1) -> list[int]:
    """The steps drawn: every ``stride``-th of the first ``max_frames``, the last one always."""
    last = length if max_frames is None else min(length, max_frames)
    steps = list(range(stride, last + 1, stride))
    if last >= 1 and (not steps or steps[-1] != last):
        steps.append(last)
    return steps


def frames(
    episode: Episode,
    steps: Sequence[int],
    *,
    width: int = WIDTH,
    title: str = "",
    labelled: bool = True,
    progress: Progress = SILENT,
) -> Iterator[np.ndarray]:
    """The frames of ``steps`` (from ``frame_steps``), drawn on one ``Stage``."""
    stage = Stage(episode.system, width=width, title=title, labelled=labelled)
    progress.start("frames", len(steps))
    for step in steps:
        yield stage.frame(episode, step)
        progress.advance(1)


# ----------------------------------------------------------------------------- encoders


#: Colours the palette holds exactly, whatever the median cut picks: a pole of a few
#: pixels (the short one) would otherwise be merged into a neighbour's colour.
_KEY_COLOURS = ("#ffffff", "#000000", "#333333", _TRACK, _LIMIT, _CART, _POLE_1, _POLE_2, _WEDGE,
                _FORCE)  # fmt: skip


def _palette(sample: Sequence[np.ndarray]) -> Any:
    """One palette for every frame: the key colours, then a median cut of a few frames."""
    from PIL import Image, ImageColor

    strip = np.concatenate(list(sample), axis=1)
    cut = Image.fromarray(strip).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    keys = [c for colour in _KEY_COLOURS for c in ImageColor.getrgb(colour)]
    adaptive = cut.getpalette()
    assert adaptive is not None  # a quantized image has a palette
    adaptive = adaptive[: 3 * 64]
    palette = Image.new("P", (1, 1))
    palette.putpalette(keys + adaptive)
    return palette


def gif_bytes(images: Sequence[np.ndarray], delay_s: float) -> bytes:
    """An endlessly looping GIF of ``images`` with ``delay_s`` seconds per frame."""
    from PIL import Image

    if not images:
        raise ValueError("a GIF needs at least one frame")
    palette = _palette([images[0], images[len(images) // 2], images[-1]])
    quantized = [
        Image.fromarray(im).quantize(palette=palette, dither=Image.Dither.NONE) for im in images
    ]
    buffer = io.BytesIO()
    quantized[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=quantized[1:],
        duration=round(delay_s * 1000),
        loop=0,
    )
    return buffer.getvalue()


def ffmpeg_binary() -> str | None:
    """The ``ffmpeg`` on PATH, or None."""
    return shutil.which("ffmpeg")


#: How long ffmpeg may take to encode an MP4, in seconds: ``FFMPEG_SECONDS_PER_FRAME`` per
#: frame (a hundred times what libx264 needs at 560 x 200), kept within
#: [``FFMPEG_MIN_SECONDS``, ``FFMPEG_MAX_SECONDS``]. One that takes longer is killed.
FFMPEG_SECONDS_PER_FRAME = 0.1
FFMPEG_MIN_SECONDS = 30.0
FFMPEG_MAX_SECONDS = 600.0


def ffmpeg_timeout(frames: int) -> float:
    """The seconds ffmpeg is given to encode ``frames`` frames."""
    scaled = FFMPEG_SECONDS_PER_FRAME * frames
    return min(max(scaled, FFMPEG_MIN_SECONDS), FFMPEG_MAX_SECONDS)


def _last_line(stderr: bytes) -> str:
    """The last non-empty line ffmpeg wrote to stderr, cut short, for a one-line error."""
    lines = [line.strip() for line in stderr.decode(errors="replace").splitlines()]
    last = next((line for line in reversed(lines) if line), "")
    return last if len(last) <= 200 else last[:197] + "..."


def _kill_group(process: subprocess.Popen) -> None:
    """Kill ``process`` and whatever it started (it leads its own session), and reap it."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        process.kill()
    try:
        process.communicate(timeout=5)
    except subprocess.TimeoutExpired:  # a descendant that left the group holds the pipes
        for pipe in (process.stdin, process.stdout, process.stderr):
            if pipe is not None:
                with contextlib.suppress(OSError):
                    pipe.close()
        process.wait()


def is_mp4(data: bytes) -> bool:
    """Whether ``data`` starts like an MP4 (ISO base media): a box size, then ``ftyp``."""
    return len(data) > 8 and data[4:8] == b"ftyp"


def mp4_bytes(images: Sequence[np.ndarray], fps: float, *, timeout: float | None = None) -> bytes:
    """An H.264 MP4 of ``images`` at ``fps``, encoded by the ffmpeg binary on PATH.

    ffmpeg gets ``timeout`` seconds (default ``ffmpeg_timeout(len(images))``); one that
    runs longer is killed, with anything it started. A failure of ffmpeg (killed, an
    exit code other than 0, or no MP4 written although it exited 0) is a ``RunError``.
    """
    binary = ffmpeg_binary()
    if binary is None:
        raise ConfigError("render", "a .gif file name (an .mp4 needs ffmpeg on PATH)", "no ffmpeg")
    seconds = ffmpeg_timeout(len(images)) if timeout is None else timeout
    height, width = images[0].shape[:2]
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out.mp4"
        command = [binary, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"]
        command += ["-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-", "-an"]
        command += ["-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(out)]
        raw = b"".join(im.tobytes() for im in images)
        try:
            process = subprocess.Popen(
                command,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                start_new_session=True,  # its own process group, killed as a whole
            )
        except OSError as error:
            raise RunError(
                f"could not start ffmpeg ({binary}): {error.strerror or error}"
            ) from None
        try:
            _, stderr = process.communicate(raw, timeout=seconds)
        except subprocess.TimeoutExpired:
            _kill_group(process)
            raise RunError(
                f"ffmpeg ({binary}) did not finish encoding {len(images)} frames in "
                f"{seconds:g} s and was stopped; no MP4 written"
            ) from None
        except BaseException:  # Ctrl-C: ffmpeg, in its own session, would not see it
            _kill_group(process)
            raise
        if process.returncode != 0:
            said = _last_line(stderr)
            raise RunError(
                f"ffmpeg ({binary}) failed with exit code {process.returncode}"
                + (f": {said}" if said else "")
            )
        data = out.read_bytes() if out.is_file() else b""
        if not is_mp4(data):
            what = "no file" if not out.exists() else "an empty file" if not data else "not an MP4"
            raise RunError(
                f"ffmpeg ({binary}) exited 0 but wrote {what} (an MP4 starts with an ftyp box); "
                "no MP4 written"
            )
        return data


def _nearest_existing(directory: Path) -> Path:
    """``directory`` itself if it exists (as anything), else its nearest existing ancestor."""
    while not os.path.lexists(directory) and directory != directory.parent:
        directory = directory.parent
    return directory


def _unwritable(directory: Path) -> str | None:
    """Why a file cannot be created in the existing directory ``directory``, or None.

    ``os.access`` first; then a probe file, created and removed at once, because
    ``os.access`` says yes to root everywhere (also in /proc, where nothing is created).
    """
    if not os.access(directory, os.W_OK | os.X_OK):
        return "Permission denied"
    try:
        fd, probe = tempfile.mkstemp(prefix=".orl-render-", suffix=".probe", dir=directory)
    except OSError as error:
        return error.strerror or str(error)
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return None


def check_animation_path(path: str | Path, force: bool = False) -> Path:
    """Refuse, before anything runs, an animation file ``--render`` cannot write (exit 2).

    The name must end in .gif or .mp4 (.mp4 only with ffmpeg on PATH); the path must not
    be a directory, nor an existing file without ``force``; its directory must exist or
    be creatable (the nearest existing ancestor is a directory), and be writable.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise ConfigError("render", "a file name ending in .gif or .mp4", str(path))
    if suffix == ".mp4" and ffmpeg_binary() is None:
        raise ConfigError(
            "render",
            "an .mp4 only when an ffmpeg binary is on PATH (none found: install ffmpeg, "
            "or write a .gif, which needs nothing)",
            str(path),
        )
    # os.path's tests, not Path's: they answer False where stat fails (EACCES too).
    if os.path.isdir(path):
        raise ConfigError("render", "a file name, not a directory", str(path))
    existing = _nearest_existing(path.parent)
    if not os.path.isdir(existing):
        accepts = f"a .gif or .mp4 file in a directory ({existing} is not a directory)"
        raise ConfigError("render", accepts, str(path))
    why = _unwritable(existing)
    if why is not None:
        accepts = f"a .gif or .mp4 file in a directory orl can write ({existing}: {why})"
        raise ConfigError("render", accepts, str(path))
    if os.path.lexists(path) and not force:
        raise ConfigError("render", "a new file, or an existing one with --force", str(path))
    return path


def animation_bytes(
    episode: Episode,
    suffix: str = ".gif",
    *,
    max_frames: int | None = None,
    width: int = WIDTH,
    title: str = "",
    max_bytes: int = MAX_BYTES,
    progress: Progress = SILENT,
) -> tuple[bytes, AnimationFile]:
    """The encoded animation and its description (``file`` left empty).

    Frames are dropped (every 2nd, 3rd, ... step drawn) only if the file would exceed
    ``max_bytes``; the frame rate follows, so playback stays real time.
    """
    steps = frame_steps(episode.length, max_frames)
    images = list(frames(episode, steps, width=width, title=title, progress=progress))
    stride = 1
    while True:
        chosen = (
            images
            if stride == 1
            else [images[k - 1] for k in frame_steps(len(steps), None, stride)]
        )
        fps = 1.0 / (episode.time_step * stride)
        data = mp4_bytes(chosen, fps) if suffix == ".mp4" else gif_bytes(chosen, 1.0 / fps)
        if len(data) <= max_bytes or len(chosen) == 1:
            break
        stride = max(stride + 1, math.ceil(stride * len(data) / max_bytes * 1.05))
    height, width_px = images[0].shape[:2]
    info = AnimationFile("", len(chosen), stride, round(fps, 6), width_px, height, len(data))
    return data, info


def write_animation(
    path: str | Path,
    episode: Episode,
    *,
    max_frames: int | None = None,
    title: str = "",
    progress: Progress = SILENT,
) -> AnimationFile:
    """Write the animation of ``episode`` to ``path`` (.gif or .mp4) atomically."""
    from orlcli.output import atomic

    path = Path(path)
    suffix = path.suffix.lower()
    data, info = animation_bytes(
        episode, suffix, max_frames=max_frames, title=title, progress=progress
    )
    try:
        atomic.write_bytes(path, data)
    except OSError as error:  # checked before the run (check_animation_path), changed since
        raise RunError(
            f"could not write the --render file {path}: {error.strerror or error}"
        ) from None
    return replace(info, file=os.fspath(path.resolve()))


def filmstrip_steps(length: int, count: int = FILMSTRIP_FRAMES) -> list[int]:
    """The steps a filmstrip of an episode of ``length`` steps shows: first to last, spread."""
    return sorted({round(s) for s in np.linspace(1, length, count)})


def filmstrip_frame_width(columns: int = FILMSTRIP_COLUMNS) -> int:
    """The (even) width in pixels of a filmstrip frame: ``columns`` fill the text column."""
    from orlcli.output.plotting import FIGURE_WIDTH_IN

    total = round(FIGURE_WIDTH_IN * FILMSTRIP_DPI) - 2 * FILMSTRIP_MARGIN
    return 2 * ((total - (columns - 1) * FILMSTRIP_GAP) // columns // 2)


def filmstrip_figure(episode: Episode, count: int = FILMSTRIP_FRAMES, *, title: str = "") -> Any:
    """``count`` frames from the first step to the last, ``FILMSTRIP_COLUMNS`` to a row.

    A matplotlib ``Figure`` (no pyplot) laid out in pixels at ``FILMSTRIP_DPI``: each frame
    (drawn by a ``Stage`` without words) fills its axes pixel for pixel; the words are the
    figure's, sized in points: the title on top, each frame's step, time and force above
    it, a failure in red on the frame, and what the marks mean below.
    """
    from matplotlib.figure import Figure

    steps = filmstrip_steps(episode.length, count)
    width = filmstrip_frame_width()
    images = list(frames(episode, steps, width=width, labelled=False))
    columns = min(FILMSTRIP_COLUMNS, len(images))
    rows = math.ceil(len(images) / columns)
    dpi, gap, margin = FILMSTRIP_DPI, FILMSTRIP_GAP, FILMSTRIP_MARGIN
    h, w = images[0].shape[:2]
    # a single frame is too narrow for the key on one line: it takes two
    key_lines = 1 if columns > 1 else 2
    top, label, bottom = round(0.3 * dpi), round(0.22 * dpi), round((0.14 + 0.14 * key_lines) * dpi)
    sheet_w = columns * w + (columns - 1) * gap + 2 * margin
    sheet_h = top + rows * (label + h) + (rows - 1) * gap + bottom
    fig = Figure(figsize=(sheet_w / dpi, sheet_h / dpi), dpi=dpi)
    for i, (step, image) in enumerate(zip(steps, images, strict=True)):
        row, col = divmod(i, columns)
        x = margin + col * (w + gap)
        y = sheet_h - top - row * (label + h + gap) - label - h  # from the bottom, in pixels
        ax = fig.add_axes((x / sheet_w, y / sheet_h, w / sheet_w, h / sheet_h))
        ax.imshow(image, interpolation="none", aspect="auto")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_color("#bbbbbb")
        force = float(episode.forces[step - 1])
        ax.set_title(
            f"step {step}/{episode.length}   t = {step * episode.time_step:.2f} s   "
            f"F = {force:+.1f} N",
            fontsize=8,
            loc="left",
            pad=3,
        )
        failure = failure_of(episode.system, episode.states[step])
        if failure is not None:
            ax.text(0.01, 0.95, f"failed: {failure}", transform=ax.transAxes, ha="left",
                    va="top", fontsize=8, color=_LIMIT)  # fmt: skip
    spec = _system(episode.system)
    name = " · ".join(line for line in (title or spec["name"]).splitlines() if line.strip())
    shown = f"{len(steps)} of {episode.length} step{'s' if episode.length != 1 else ''}"
    fig.text(0.5, 1 - 0.05 / (sheet_h / dpi), f"{name}: {shown}", ha="center", va="top",
             fontsize=10)  # fmt: skip
    degrees = round(math.degrees(spec["limit"]))
    between = " " if key_lines == 1 else "\n"
    fig.text(
        0.5,
        0.08 / (sheet_h / dpi),
        f"red: the track's ±{spec['track']:.1f} m limits;{between}"
        f"dashed: the ±{degrees}° failure angles; green arrow: the force",
        ha="center",
        va="bottom",
        fontsize=7.5,
        color="#333333",
    )
    return fig


def filmstrip_png(episode: Episode, count: int = FILMSTRIP_FRAMES, *, title: str = "") -> bytes:
    """The filmstrip (``filmstrip_figure``) as a PNG of ``FILMSTRIP_DPI`` (written into it):
    at most the report's text column wide, so it prints at its natural size."""
    buffer = io.BytesIO()
    filmstrip_figure(episode, count, title=title).savefig(
        buffer, format="png", dpi=FILMSTRIP_DPI, metadata={"Software": None}
    )
    return buffer.getvalue()


# ----------------------------------------------------------------------------- reports


@dataclass(frozen=True)
class PolicyMedia:
    """The best policy of a run, animated: what ``orl report`` embeds."""

    gif: bytes  # the animation (HTML)
    filmstrip: bytes  # PNG: FILMSTRIP_FRAMES frames, 2 to a row (the PDF's stand-in)
    caption: str  # which policy, from which start, and how the episode ended
    steps: int  # the episode's length
    frames: int  # frames in the GIF


def _rows(path: Path) -> list[dict[str, str]]:
    import csv

    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _ending(episode: Episode) -> str:
    ending = "balanced to the end" if episode.failure is None else episode.failure
    return f"{episode.length} steps ({episode.seconds:g} s), {ending}"


def _best_cartpole(directory: Path, results: dict[str, Any]) -> tuple[Episode, str, str] | None:
    """The trial with the best held-out mean (solved, then fewer evaluations, on ties).

    A re-test run (``--evaluate FILE`` without ``--render``) shows its policy file, when
    that file is still where the run found it.
    """
    from orlcli.experiments.replay import cartpole_episode
    from orlcli.inputs import read_policy_file

    trials = _rows(directory / "trials.csv")
    tests = _rows(directory / "test_episodes.csv")
    if trials:
        best = max(
            trials,
            key=lambda r: (
                float(r["test_mean_steps"]),
                r["solved"] == "true",
                -int(r["evaluations"]),
            ),
        )
        policy, name = directory / best["policy_file"], best["policy_file"]
        tests = [
            r
            for r in tests
            if (r["architecture"], r["trial"]) == (best["architecture"], best["trial"])
        ]
        mean = float(best["test_mean_steps"])
        label = f"the best policy of the run, {name} (held-out mean {mean:g} steps)"
    else:
        policy = Path(str(results.get("file", "")))
        name = str(policy)
        label = f"the re-tested policy, {name}"
    if not policy.is_file():
        return None
    vector, bias, seed = read_policy_file(policy)
    where = "the reset seed it solved on"
    if seed is None:
        if not tests:
            return None
        seed, where = int(tests[0]["reset_seed"]), "its first test start"
    episode = cartpole_episode(vector, bias, seed)
    caption = f"{label[0].upper()}{label[1:]}, from {where} ({seed}): {_ending(episode)}."
    return episode, caption, f"CartPole-v1\n{Path(name).stem}"


def _best_linear(directory: Path) -> tuple[Episode, str, str] | None:
    """The trial with the longest best episode (the first such trial)."""
    from orlcli.experiments.doublepole import PARAMETER
    from orlcli.experiments.replay import doublepole_episode

    trials = _rows(directory / "trials.csv")
    if not trials:
        return None
    top = max(int(r["best_steps"]) for r in trials)
    best = next(r for r in trials if int(r["best_steps"]) == top)
    theta = np.array([float(best[f"theta_{i}"]) for i in range(1, dp.N_STATE + 1)])
    episode = doublepole_episode(theta)
    setting = f"{best['optimizer']} {PARAMETER.get(best['optimizer'], 'value')}={best['value']}"
    shown = ", ".join(f"{v:.4g}" for v in theta)
    caption = (
        f"The best policy of the run, trial {best['trial']} of {setting}, theta = ({shown}): "
        f"{_ending(episode)}."
    )
    return episode, caption, f"double pole\ntrial {best['trial']}, {setting}"


def _replayed(
    directory: Path, system: str, results: dict[str, Any]
) -> tuple[Episode, str, str] | None:
    """The episode a replay run (``--render``, ``--replay``) wrote to trajectory.csv."""
    from orlcli.experiments.replay import episode_of_rows

    rows = _rows(directory / "trajectory.csv")
    if not rows:
        return None
    replay = results.get("episode", results)
    limit = int(
        replay.get("max_steps") or (cartpole.MAX_STEPS if system == CARTPOLE else dp.MAX_STEPS)
    )
    episode = episode_of_rows(system, rows, limit)
    if system == CARTPOLE:
        start = f" from reset seed {replay['start_seed']}" if "start_seed" in replay else ""
        policy = results.get("file", "a policy file")
        caption = f"The replayed policy, {policy}{start}: {_ending(episode)}."
    else:
        theta = ", ".join(f"{v:.6g}" for v in results.get("policy", {}).get("theta", []))
        caption = f"The replayed policy, theta = ({theta}): {_ending(episode)}."
    return episode, caption, "CartPole-v1\nreplay" if system == CARTPOLE else "double pole\nreplay"


def best_policy_media(
    run_dir: str | Path, *, max_frames: int | None = None, width: int = WIDTH
) -> PolicyMedia | None:
    """The best policy of a neuroevo or doublepole run directory, animated; else None.

    A training run's best policy: neuroevo's best held-out mean (replayed from the reset
    seed it solved on, else its first test start), doublepole's longest best episode
    (from the paper's start state). A replay run (``--evaluate FILE --render``,
    ``--replay THETA``) shows its trajectory.csv. None for any other directory, or one
    whose files are missing. ``max_frames`` caps the GIF at the first steps.
    """
    import json

    directory = Path(run_dir)
    try:
        summary = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("command") not in ("neuroevo", "doublepole"):
        return None
    system = CARTPOLE if summary["command"] == "neuroevo" else DOUBLEPOLE
    results = summary.get("results") or {}
    try:
        found = _replayed(directory, system, results)
        if found is None and system == CARTPOLE:
            found = _best_cartpole(directory, results)
        elif found is None:
            found = _best_linear(directory)
    except (KeyError, ValueError):  # a file of the run edited or cut short
        return None
    if found is None:
        return None
    episode, caption, title = found
    gif, info = animation_bytes(episode, ".gif", max_frames=max_frames, width=width, title=title)
    strip = filmstrip_png(episode, title=title)
    return PolicyMedia(gif, strip, caption, episode.length, info.frames)
