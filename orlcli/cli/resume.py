"""``--resume DIR`` for sweep commands: the log header, the interrupted run's seed, its trials.

A sweep logs each finished trial to ``trials.jsonl`` (``orlcli.output.trial_log``).
Resuming reads the seed from that log (so ``--seed`` may be omitted), refuses a
log written with different options, and rebuilds the finished trials with the
command's own ``from_json``; an unreadable entry is simply run again.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError


def log_header(command: str, config: Any) -> dict:
    """The trial log's header for a run of ``command`` with ``config``."""
    from orlcli.output.summary import jsonable
    from orlcli.output.trial_log import TrialLog

    return TrialLog.header_of(command, config.seed, jsonable(config))


def resume_seed(directory: Path, seed: int | None, out: Path | None = None) -> int:
    """The interrupted run's seed; a different ``--seed``, or any ``--out``, is refused."""
    from orlcli.output.trial_log import LOG_NAME, read_log

    if out is not None:
        raise ConfigError("out", "nothing together with --resume (the run directory is DIR)", out)
    if not directory.is_dir():
        raise ConfigError("resume", "an existing run directory", str(directory))
    header, _ = read_log(directory / LOG_NAME)
    if header is None or not isinstance(header.get("seed"), int):
        raise ConfigError("resume", f"a run directory holding {LOG_NAME}", str(directory))
    if seed is not None and seed != header["seed"]:
        raise ConfigError(
            "resume", f"the interrupted run's seed {header['seed']}", f"--seed {seed}"
        )
    return int(header["seed"])


def open_resume(
    directory: Path, command: str, config: Any, from_json: Callable[[Any], Any]
) -> tuple[dict[str, Any], Any]:
    """The finished trials of ``directory`` by key, and its log opened for appending."""
    from orlcli.output.trial_log import TrialLog

    log, raw = TrialLog.resume(directory, log_header(command, config))
    done = {}
    for key, value in raw.items():
        try:
            done[key] = from_json(value)
        except (KeyError, TypeError, ValueError):
            continue
    return done, log


def start_log(ctx: Any, command: str, log: Any) -> Any:
    """The run's log: the resumed one, or a new one in the run directory (listed in its files)."""
    from orlcli.output.trial_log import LOG_NAME, TrialLog

    if log is None:
        log = TrialLog.start(ctx.run_dir.path, log_header(command, ctx.config))
    if LOG_NAME not in ctx.run_dir.files:
        ctx.run_dir.files.append(LOG_NAME)
    return log
