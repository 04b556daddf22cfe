"""The one path every command takes: check --out, run the engine, write, report.

A command builds its frozen engine config (which validates itself, so bad input
leaves nothing behind) and calls ``execute`` with ``run``, a function of the
``RunContext`` that calls ``run_<cmd>``. The result hands its tables, documents
and ``results()`` to the writers; ``figures`` (optional) turns it into PNGs, and
``show`` prints the human-readable tables to the console. This module owns the run
directory, the trial log of sweep commands, ``--resume``, summary.json, ``--json`` and
the exit code. A sweep command calls ``execute_sweep``, which hands its engine the run's
trial log, ``--workers`` and ``--dask`` the same way for every such command.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

from orlcli.cli.options import DASK_TIMEOUT_DEFAULT, CommonOptions, SweepOptions, invocation
from orlcli.errors import ConfigError
from orlcli.output import atomic
from orlcli.output.console import ConsoleProgress, stdout_console
from orlcli.output.rundir import RunDir, check_run_dir, default_run_dir
from orlcli.output.summary import build_summary, jsonable, utc_now
from orlcli.output.trial_log import LOG_NAME
from orlcli.output.writers import write_result

if TYPE_CHECKING:
    from rich.console import Console


class Outcome(Protocol):
    """What ``execute`` needs of an engine's result: the ``results`` of summary.json."""

    def results(self) -> dict[str, Any]: ...


#: The result of the command being run: what ``run`` returns and ``show`` prints.
R = TypeVar("R", bound=Outcome)


@dataclass
class RunContext:
    """What ``run`` may use: the run directory, the options, the progress bar, the trial log."""

    command: str
    run_dir: RunDir
    options: CommonOptions
    config: Any
    progress: ConsoleProgress
    resume_dir: Path | None = None
    log: Any = None  # the run's trial log, once opened: its trials' times go to summary.json
    part_logs: dict[str, Any] = field(default_factory=dict)  # each part's, by part name

    def trial_log(self) -> Any:
        """The run's trial log: the interrupted run's (``--resume``), or a new one."""
        from orlcli.output.trial_log import LOG_NAME, TrialLog

        header = TrialLog.header_of(self.command, self.config.seed, jsonable(self.config))
        header["arguments"] = invocation()
        if self.resume_dir is not None:
            log = TrialLog.resume(self.run_dir.path, header)
        else:
            log = TrialLog.start(self.run_dir.path, header)
        if LOG_NAME not in self.run_dir.files:
            self.run_dir.files.append(LOG_NAME)
        self.log = log
        return log

    def part_log(self, part: Any, config: Any) -> Any:
        """A new trial log for one part of a multi-part run, in the part's sub-directory."""
        from orlcli.output.trial_log import LOG_NAME, TrialLog

        header = TrialLog.header_of(part.command, config.seed, jsonable(config))
        path = self.run_dir.sub(part.name).reserve(LOG_NAME)
        self.part_logs[part.name] = TrialLog.start(path.parent, header)
        return self.part_logs[part.name]


def run_seed(common: CommonOptions, resume: Path | None = None) -> int:
    """The run's seed: the interrupted run's with ``--resume``, else ``--seed`` or a fresh one."""
    if resume is None:
        from orlcli.seeding import resolve_seed

        return resolve_seed(common.seed)
    from orlcli.output.trial_log import LOG_NAME, read_log

    if common.out is not None:
        raise ConfigError(
            "out", "nothing together with --resume (the run directory is DIR)", common.out
        )
    if not resume.is_dir():
        raise ConfigError("resume", "an existing run directory", str(resume))
    header, _ = read_log(resume / LOG_NAME)
    if header is None or not isinstance(header.get("seed"), int):
        raise ConfigError("resume", f"a run directory holding {LOG_NAME}", str(resume))
    if common.seed is not None and common.seed != header["seed"]:
        raise ConfigError(
            "resume", f"the interrupted run's seed {header['seed']}", f"--seed {common.seed}"
        )
    return int(header["seed"])


def check_dask(address: str | None, timeout_s: float = DASK_TIMEOUT_DEFAULT) -> None:
    """Refuse an unusable ``--dask`` before anything is written.

    ``timeout_s`` (``--dask-timeout``) bounds the wait for the scheduler's answer and,
    then, for a first worker: tasks sent to a scheduler without workers would wait forever.
    """
    if address is not None:
        from orlcli.parallel import DASK_TIMEOUT_S, check_dask_address

        check_dask_address(address, min(DASK_TIMEOUT_S, timeout_s), timeout_s)


def execute(
    command: str,
    common: CommonOptions,
    config: Any,
    run: Callable[[RunContext], R],
    *,
    figures: Callable[[R], Iterable[tuple[str, Any]]] | None = None,
    show: Callable[[Console, R], None] | None = None,
    exit_code_of: Callable[[R], int] | None = None,
    resume_dir: Path | None = None,
    draws: bool = True,
    kernel: dict[str, Any] | None = None,
) -> int:
    """Run one command end to end and return its exit code; summary.json is written last.

    ``draws``: the run draws random numbers, so a seed drawn for it is announced on
    stderr (with ``--quiet`` too: without it the run cannot be repeated). ``kernel``:
    the identity of the simulators the command runs (e.g. ``{"doublepole":
    orlcli.envs.doublepole.kernel_identity(...)}``), recorded as summary.json's
    ``environment.kernel``, beside the library versions and outside ``results``.
    """
    if resume_dir is not None:
        out, created = resume_dir, False
    elif common.out is not None:
        out, created = common.out, False
    else:
        out, created = default_run_dir(command), True
    check_run_dir(out, common.force, resume=resume_dir is not None)
    run_dir = RunDir(Path(out))
    started, started_at = time.perf_counter(), utc_now()
    run_dir.open(command, force=common.force, resume=resume_dir is not None, created=created)
    try:
        quiet = common.quiet or common.json
        if draws and common.seed is None and resume_dir is None:
            ConsoleProgress(enabled=True).note(
                f"seed {config.seed}, drawn; pass --seed {config.seed} to repeat"
            )
        try:
            with ConsoleProgress(enabled=not quiet) as progress:
                ctx = RunContext(command, run_dir, common, config, progress, resume_dir)
                result = run(ctx)
            write_result(run_dir, result, figures if common.plots else None)
            files = [*run_dir.files, "summary.json"]
            wall = time.perf_counter() - started
            summary = build_summary(
                command,
                config,
                config.seed,
                result.results(),
                files,
                wall,
                started=started_at,
                argv=["orl", command, *invocation()],
                tasks=None if ctx.log is None else ctx.log.seconds(),
            )
        except KeyboardInterrupt as interruption:  # Ctrl-C, SIGTERM, a lost Dask cluster
            if LOG_NAME in run_dir.files:  # a sweep: its finished trials are in the log
                # read back with getattr by orlcli.cli.app, which prints it: an ad hoc attribute
                interruption.resume_command = (  # type: ignore[attr-defined]
                    f"orl {command} --resume {run_dir.path}"
                )
            raise
        if kernel is not None:
            summary["environment"]["kernel"] = kernel
        if common.config is not None:  # --config: the file and the options it set
            summary["config_file"] = common.config.record()
        run_dir.commit(force=common.force)
        atomic.write_json(run_dir.path / "summary.json", summary)
    except BaseException:
        run_dir.abandon()
        raise
    finally:
        run_dir.close()
    if common.report:  # derived from the files just written, so not listed in summary.json
        from orlcli.report import write_report

        reports = write_report(run_dir.path, force=common.force)
    if common.json:
        print(atomic.json_text(summary), end="")
    else:
        if show is not None:
            show(stdout_console(), result)
        progress.note(f"wrote {len(files)} files to {run_dir.path}")
        if common.report:
            progress.note(f"wrote the report: {', '.join(p.name for p in reports)}")
    return 0 if exit_code_of is None else exit_code_of(result)


def execute_sweep(
    command: str,
    common: CommonOptions,
    config: Any,
    engine: Callable[..., R],
    sweep: SweepOptions,
    *,
    workers: int,
    logged: bool = True,
    figures: Callable[[R], Iterable[tuple[str, Any]]] | None = None,
    show: Callable[[Console, R], None] | None = None,
    exit_code_of: Callable[[R], int] | None = None,
    draws: bool = True,
    kernel: dict[str, Any] | None = None,
    **engine_options: Any,
) -> int:
    """``execute`` for a command whose engine runs a sweep (``orlcli.sweep.run_sweep``).

    The engine is called as ``engine(config, workers=, progress=, log=, dask_address=,
    **engine_options)``; ``log`` is the run's trial log, or None when not ``logged``, and
    ``--resume`` names the run directory.
    """

    def run(ctx: RunContext) -> R:
        return engine(
            config,
            workers=workers,
            progress=ctx.progress,
            log=ctx.trial_log() if logged else None,
            dask_address=sweep.dask,
            **engine_options,
        )

    return execute(
        command,
        common,
        config,
        run,
        figures=figures,
        show=show,
        exit_code_of=exit_code_of,
        resume_dir=sweep.resume,
        draws=draws,
        kernel=kernel,
    )
