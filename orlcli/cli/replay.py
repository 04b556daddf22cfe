"""Replay modes of ``orl neuroevo --evaluate FILE --render OUT`` and ``orl doublepole --replay``.

Both replay one policy's episode (nothing is trained) and write it into a run directory
like any command: trajectory.csv (every state, the start first), filmstrip.png (4
frames, with ``--plots``) and summary.json (the episode's length and the animation's
file, frames, frame rate and size). The animation itself goes where ``--render`` says,
a path relative to the working directory like ``--out``, not into the run directory.
The engine is ``orlcli.experiments.replay``; the drawing ``orlcli.output.animation``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeAlias, TypeVar

import typer

from orlcli.cli.options import (
    CommonOptions,
    parse_count,
    parse_path,
    parse_seed,
    unset_opt,
)
from orlcli.errors import ConfigError

if TYPE_CHECKING:
    from rich.console import Console

    from orlcli.cli.common import RunContext
    from orlcli.experiments.neuroevo import PolicyRetest, RetestConfig
    from orlcli.experiments.replay import LinearReplay, PolicyReplay

#: A replayed episode: a saved CartPole policy's, or a linear double-pole policy's.
Replay = TypeVar("Replay", "PolicyReplay", "LinearReplay")

RenderOption: TypeAlias = Annotated[
    Path | None,
    unset_opt(
        "Write an animation of the replayed episode to this .gif (or .mp4, with ffmpeg "
        "on PATH); real time, 50 frames per second.",
        parser=parse_path,
        metavar="<file>",
    ),
]
StartSeedOption: TypeAlias = Annotated[
    int | None,
    unset_opt(
        "With --render: replay from env.reset(seed=N) (default: the reset seed the "
        "policy file records, else the re-test's first start).",
        parser=parse_seed,
    ),
]
MaxFramesOption: TypeAlias = Annotated[
    int | None,
    unset_opt(
        "With --render: animate at most the first N steps of the episode.", parser=parse_count
    ),
]
ReplayOption: TypeAlias = Annotated[
    str | None,
    unset_opt(
        "Train nothing: replay the linear policy THETA (six comma-separated numbers, "
        "or theta*, the paper's optimum) and write trajectory.csv; see --render.",
        metavar="THETA",
    ),
]
#: The options of ``--replay``, beside the shared ones.
REPLAY_OPTIONS = ("replay", "render", "max_frames")


def given_options(ctx: typer.Context, allowed: tuple[str, ...]) -> list[str]:
    """The options given on the command line that are not in ``allowed``, as spelled there."""
    allowed = (*allowed, *(f.name for f in dataclasses.fields(CommonOptions)))
    # compared by name: typer ships its own copy of click, whose ParameterSource this is
    return [
        "/".join([*param.opts, *param.secondary_opts])
        for param in ctx.command.params
        if param.name not in allowed
        and getattr(ctx.get_parameter_source(param.name), "name", "DEFAULT")
        not in ("DEFAULT", "DEFAULT_MAP")
    ]


def read_policy(path: Path | None) -> tuple[Any, bool, int | None]:
    """The policy file of ``--evaluate``: (vector, bias, solved_on_reset_seed)."""
    from orlcli.inputs import read_policy_file

    if path is None:
        raise ConfigError("evaluate", "a policy FILE, to use --render", "no --evaluate")
    try:
        return read_policy_file(path)
    except ValueError as error:
        accepts = f"a policy JSON file written by orl neuroevo ({error})"
        raise ConfigError("evaluate", accepts, str(path)) from None


def parse_theta(text: str) -> tuple[float, ...]:
    """``theta*`` (the paper's optimum) or six comma-separated numbers."""
    from orlcli.envs import doublepole as dp

    if text.strip().lower() in ("theta*", "theta_star", "thetastar"):
        return dp.THETA_STAR
    try:
        values = tuple(float(p) for p in text.split(","))
    except ValueError:
        values = ()
    if len(values) != dp.N_STATE:
        raise ConfigError("replay", "six comma-separated numbers, or theta*", text)
    return values


def _animate(
    ctx: RunContext, result: Replay, render: str | None, max_frames: int | None, title: str
) -> Replay:
    """Write the animation (at ``render``) and the filmstrip (in the run directory)."""
    from orlcli.output.animation import filmstrip_png, write_animation

    animation = None
    if render is not None:
        animation = write_animation(
            render, result.episode, max_frames=max_frames, title=title, progress=ctx.progress
        )
    if ctx.options.plots:
        ctx.run_dir.write_bytes("filmstrip.png", filmstrip_png(result.episode, title=title))
    return dataclasses.replace(result, animation=animation)


def _print_episode(console: Console, result: PolicyReplay | LinearReplay) -> None:
    episode = result.episode
    ending = "balanced to the end" if episode.failure is None else episode.failure
    line = f"Episode: {episode.length} steps ({episode.seconds:g} s), {ending}."
    if (a := result.animation) is not None:
        line += f" Animation: {a.file} ({a.frames} frames at {a.fps:g} fps, {a.bytes:,} bytes)."
    console.print(line, highlight=False)


def render_policy(
    command: str,
    common: CommonOptions,
    retest: RetestConfig,
    rendering: tuple[Path | None, int | None, int | None],
    policy: tuple[Any, bool, int | None],
    show_retest: Callable[[Console, PolicyRetest], None],
) -> int:
    """``--evaluate FILE --render OUT``: the re-test (``retest``) as without it, then the replay."""
    from orlcli.cli.common import execute
    from orlcli.experiments.replay import PolicyReplayConfig, replay_policy
    from orlcli.output.animation import check_animation_path

    out, start_seed, max_frames = rendering
    config = PolicyReplayConfig(
        file=retest.file,
        test_episodes=retest.test_episodes,
        start_seed=start_seed,
        max_frames=max_frames,
        render=None if out is None else str(out),
        seed=retest.seed,
    )
    if config.render is not None:  # the config refused --start-seed, --max-frames without it
        check_animation_path(config.render, common.force)
    vector, bias, solved_seed = policy

    def run(ctx: RunContext) -> PolicyReplay:
        result = replay_policy(config, vector, bias, solved_seed, progress=ctx.progress)
        title = f"CartPole-v1\nreset seed {result.start_seed}"
        return _animate(ctx, result, config.render, config.max_frames, title)

    def show(console: Console, result: PolicyReplay) -> None:
        show_retest(console, result.retest)
        _print_episode(console, result)

    return execute(command, common, config, run, show=show)


def exit_if_replay(
    ctx: typer.Context,
    replay: str | None,
    render: Path | None,
    max_frames: int | None,
    common: CommonOptions,
) -> None:
    """Run ``orl doublepole --replay THETA [--render OUT]`` and exit; without those, return."""
    from orlcli.cli.common import execute, run_seed
    from orlcli.envs import doublepole as dp
    from orlcli.experiments.replay import LinearReplayConfig, replay_linear
    from orlcli.output.animation import check_animation_path

    if (replay, render, max_frames) == (None, None, None):
        return
    if replay is None:
        option = "render" if render is not None else "max_frames"
        raise ConfigError(option, "a value only beside --replay THETA", "no --replay")
    given = given_options(ctx, REPLAY_OPTIONS)
    if given:
        accepts = "only --render, --max-frames and the shared options beside it (it trains nothing)"
        raise ConfigError("replay", accepts, ", ".join(given))
    out = None if render is None else str(render)
    config = LinearReplayConfig(theta=parse_theta(replay), max_frames=max_frames, render=out)
    if out is not None:
        check_animation_path(out, common.force)
    config = dataclasses.replace(config, seed=run_seed(common))  # bad input drew no seed
    title = "double pole\ntheta*" if config.is_theta_star else "double pole\nlinear theta"

    def run(ctx: RunContext) -> LinearReplay:
        result = replay_linear(config, progress=ctx.progress)
        return _animate(ctx, result, config.render, config.max_frames, title)

    def show(console: Console, result: LinearReplay) -> None:
        theta = ", ".join(f"{v:g}" for v in result.config.theta)
        console.print(f"Policy theta = ({theta})", highlight=False)
        _print_episode(console, result)

    # the replay of a deterministic policy from the paper's start draws nothing
    kernel = {"doublepole": dp.kernel_identity(dp.SCALAR)}  # trajectory: one episode, scalar
    raise typer.Exit(
        execute("doublepole", common, config, run, show=show, draws=False, kernel=kernel)
    )
