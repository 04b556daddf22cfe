"""One sweep runner for every trial-based command: trial specs in, trial results out.

``run_sweep`` owns the three things a sweep needs beyond its trial function:
- the executor: serial, local processes or a Dask scheduler (``orlcli.parallel``);
- the trial log: each finished result is appended to it at once (``TrialLog``);
- resume: results already in the log are decoded with ``orlcli.records.from_json``
  and not run again, so an interrupted sweep finishes with the same results;
- timing: each trial's wall-clock seconds, measured where it runs, go to the log beside
  its result, never into it, so results are the same in every run.

A spec is any picklable object with a ``key`` (unique within the sweep); the trial
function is a module-level function of one spec. Results come back in spec order
whatever the number of workers, so outputs do not depend on it.

Every sweep engine takes how its trials run as ``**sweep: Unpack[SweepSettings]``
and hands them on to ``run_sweep``, whose defaults are theirs.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypedDict, TypeVar

from orlcli.progress import SILENT, Progress
from orlcli.records import from_json, to_json

S = TypeVar("S", bound="Keyed")
R = TypeVar("R")


class Keyed(Protocol):
    @property
    def key(self) -> str: ...


class TrialSink(Protocol):
    """Where finished trials go and come back from: ``orlcli.output.trial_log.TrialLog``."""

    def finished(self) -> dict[str, Any]: ...

    def append(self, key: str, result: Any, seconds: float | None = None) -> None: ...


class SweepSettings(TypedDict, total=False):
    """How a sweep's trials run, not what they compute (the keywords of ``run_sweep``)."""

    workers: int  # local processes (1: serially in this process)
    progress: Progress
    log: TrialSink | None  # the trial log: finished trials are appended and reused
    dask_address: str | None  # a Dask scheduler to run the trials on instead


def _timed(run_trial: Callable[[S], R], spec: S) -> tuple[R, float]:
    """``run_trial(spec)`` and its wall-clock seconds (module-level, so workers can run it)."""
    started = time.perf_counter()
    result = run_trial(spec)
    return result, time.perf_counter() - started


def run_sweep(
    run_trial: Callable[[S], R],
    specs: Sequence[S],
    result_type: object,
    *,
    workers: int = 1,
    progress: Progress = SILENT,
    log: TrialSink | None = None,
    dask_address: str | None = None,
    description: str = "trials",
    unit: str | None = None,
) -> list[R]:
    """``run_trial`` of every spec not finished in ``log``; all results in spec order.

    ``description`` labels the progress bar; ``unit`` names one spec in the resume note
    ("6 of 8 runs already finished"), ``description`` itself by default. ``result_type`` is
    what ``run_trial`` returns, a record type or a union of them (``TrialResult | BatchResult``),
    for ``from_json`` to decode the results found in ``log``.
    """
    from orlcli.parallel import run_tasks

    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError("trial keys must be unique within a sweep")
    done: dict[str, R] = {}
    if log is not None:
        for key, raw in log.finished().items():
            if key not in keys:
                continue
            try:
                done[key] = from_json(result_type, raw)
            except (KeyError, TypeError, ValueError):
                continue  # a damaged entry: run that trial again
    todo = [s for s in specs if s.key not in done]
    progress.start(description, len(specs))
    if done:
        progress.note(
            f"resuming: {len(done)} of {len(specs)} {unit or description} already finished"
        )
        progress.advance(len(done))

    def on_result(index: int, timed_result: tuple[R, float]) -> None:
        result, seconds = timed_result
        if log is not None:
            log.append(todo[index].key, to_json(result), seconds)
        progress.advance(1)

    # named after run_trial, which names the tasks on a Dask scheduler
    timed = functools.update_wrapper(functools.partial(_timed, run_trial), run_trial)
    fresh = run_tasks(timed, todo, workers, on_result=on_result, dask_address=dask_address)
    done.update({s.key: r for s, (r, _) in zip(todo, fresh, strict=True)})
    return [done[k] for k in keys]
