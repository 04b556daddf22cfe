"""summary.json: what ran, with which options and versions, and what it found.

Keys: ``command``, ``version``, ``config`` (every resolved option), ``seed``,
``results``, ``files`` (relative paths), ``environment`` and ``timing``. Only
``timing`` (and ``environment`` across machines) may differ between two runs
with the same seed and options. A command's own summary also records, for its
report's title page, ``environment.argv`` (the command line as typed) and
``timing.started`` (ISO-8601 UTC).

``timing`` is the run's clock, kept out of ``results`` and the CSVs: ``started`` (a
command's own run), ``wall_seconds`` (the whole run) and, for a run with a trial log,
``tasks``: the wall-clock seconds of each finished trial by its key in trials.jsonl (a
batch of the batched CMA-ES engine is one task), measured where it ran, in the order
they finished (those of an interrupted run first, with ``--resume``).
"""

from __future__ import annotations

import platform
from collections.abc import Mapping
from importlib import metadata
from typing import Any

from orlcli import __version__
from orlcli.records import to_json

_PACKAGES = ("numpy", "scipy", "torch", "gymnasium", "cma", "numba")


def environment_info() -> dict[str, Any]:
    """Python, library versions and platform, read from package metadata (no heavy imports)."""
    info: dict[str, Any] = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            info[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            info[name] = None
    info["platform"] = platform.platform()
    return info


def jsonable(value: Any) -> Any:
    """Plain JSON values from configs (with their ``RESOLVED`` values), enums, paths and numpy."""
    return to_json(value, resolved=True)


def build_summary(
    command: str,
    config: Any,
    seed: int | None,
    results: Any,
    files: list[str],
    wall_seconds: float,
    *,
    started: str | None = None,
    argv: list[str] | None = None,
    tasks: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """summary.json of a run; ``tasks``: its trials' seconds by key (``TrialLog.seconds``)."""
    environment = environment_info()
    if argv is not None:
        environment["argv"] = list(argv)
    timing: dict[str, Any] = {} if started is None else {"started": started}
    timing["wall_seconds"] = round(wall_seconds, 3)
    if tasks is not None:
        timing["tasks"] = {key: round(seconds, 3) for key, seconds in tasks.items()}
    return {
        "command": command,
        "version": __version__,
        "config": jsonable(config),
        "seed": seed,
        "results": jsonable(results),
        "files": list(files),
        "environment": environment,
        "timing": timing,
    }


def utc_now() -> str:
    """The current time as ISO-8601 UTC to the second, e.g. ``2025-01-31T12:00:00Z``."""
    import datetime

    now = datetime.datetime.now(datetime.UTC).replace(microsecond=0)
    return now.isoformat().replace("+00:00", "Z")
