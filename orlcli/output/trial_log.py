"""An append-only JSON-lines log of finished trials in a run directory, for ``--resume DIR``.

Line 1 is a header ``{"kind": "header", "command": ..., "seed": ..., "config": ...}``;
every further line is ``{"kind": "trial", "key": ..., "result": ..., "wall_s": ...}``,
appended (and fsynced) as soon as a trial finishes. An interruption therefore loses at
most the trials still running; a torn last line is ignored on reading. ``wall_s``, the
trial's wall-clock seconds, sits beside its result, not in it: a result is the same in
every run, a time is not. The run's summary.json lists the times (``timing.tasks``).

Resuming checks that the header matches the new run's command, seed and config,
so finished trials are reused only for the same experiment. Any sweep whose units
are independent and keyed (trials, grid cells) can use this log.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError
from orlcli.output import atomic

LOG_NAME = "trials.jsonl"


def _line(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def read_log(path: Path) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """The header (None if absent) and the finished results by key (last one wins).

    A log that is not a regular UTF-8 file is refused (``ConfigError`` on ``resume``);
    a line that is not JSON (a torn append, or nested too deeply to parse) is skipped.
    """
    header, done, _ = _read_entries(path)
    return header, done


def _read_entries(
    path: Path,
) -> tuple[dict[str, Any] | None, dict[str, Any], dict[str, float]]:
    """``read_log``'s header and results, and the seconds each logged trial took, by key."""
    header: dict[str, Any] | None = None
    done: dict[str, Any] = {}
    seconds: dict[str, float] = {}
    if not path.exists():
        return header, done, seconds
    if not path.is_file():
        raise ConfigError("resume", f"a run directory whose {path.name} is a file", str(path))
    try:
        with open(path, encoding="utf-8") as handle:
            lines = handle.readlines()
    except UnicodeDecodeError:
        raise ConfigError(
            "resume", f"a run directory whose {path.name} is UTF-8", str(path)
        ) from None
    except OSError as error:
        raise ConfigError(
            "resume", f"a readable {path.name}", f"{path}: {error.strerror}"
        ) from None
    for raw in lines:
        raw = raw.strip()
        if not raw:
            continue
        try:
            entry = json.loads(raw)
        except (json.JSONDecodeError, RecursionError, ValueError):
            continue  # a torn line from an interrupted append, or not a log line at all
        if not isinstance(entry, dict):
            continue
        if entry.get("kind") == "header" and header is None:
            header = entry
        elif entry.get("kind") == "trial" and isinstance(entry.get("key"), str):
            done[entry["key"]] = entry.get("result")
            wall = entry.get("wall_s")
            if isinstance(wall, (int, float)) and not isinstance(wall, bool):
                seconds[entry["key"]] = float(wall)
    return header, done, seconds


class TrialLog:
    """The log of one run directory: open it with ``start`` (new run) or ``resume``."""

    def __init__(
        self,
        path: Path,
        finished: dict[str, Any] | None = None,
        seconds: dict[str, float] | None = None,
    ) -> None:
        self.path = Path(path)
        self._finished = dict(finished or {})
        self._seconds = dict(seconds or {})

    def finished(self) -> dict[str, Any]:
        """The results the log held when it was opened, by key (raw JSON values)."""
        return dict(self._finished)

    def seconds(self) -> dict[str, float]:
        """The wall-clock seconds of every trial in the log, by key: those it held when it
        was opened, then those appended since, in the order they finished."""
        return dict(self._seconds)

    @staticmethod
    def header_of(command: str, seed: int | None, config: Any) -> dict[str, Any]:
        return {"kind": "header", "command": command, "seed": seed, "config": config}

    @classmethod
    def start(cls, directory: Path, header: dict[str, Any], name: str = LOG_NAME) -> TrialLog:
        """A fresh log (any old one in the directory is replaced)."""
        log = cls(Path(directory) / name)
        atomic.write_text(log.path, _line(header) + "\n")
        return log

    @classmethod
    def resume(cls, directory: Path, header: dict[str, Any], name: str = LOG_NAME) -> TrialLog:
        """The existing log of ``directory``, with its finished results; refuses a different run."""
        path = Path(directory) / name
        old, done, seconds = _read_entries(path)
        if old is None:
            raise ConfigError(
                "resume", f"a run directory holding {name} from an earlier run", str(directory)
            )
        if old.get("command") != header.get("command"):
            raise ConfigError(
                "resume",
                f"a run directory of orl {header.get('command')} (this one is a run of "
                f"orl {old.get('command')}: resume it with orl {old.get('command')} --resume)",
                str(directory),
            )
        for key in ("seed", "config"):
            if old.get(key) != header.get(key):
                differing = _differences(old.get(key), header.get(key), key)
                raise ConfigError(
                    "resume",
                    f"the options of the interrupted run ({differing} differs)",
                    str(directory),
                )
        log = cls(path, done, seconds)
        log._end_torn_line()
        return log

    def _end_torn_line(self) -> None:
        # An append cut short leaves no final newline; end that line so the next
        # append starts a line of its own (the torn one stays unreadable and is skipped).
        with open(self.path, "rb") as handle:
            handle.seek(0, 2)
            if handle.tell() == 0:
                return
            handle.seek(-1, 2)
            last = handle.read(1)
        if last != b"\n":
            with open(self.path, "a", encoding="utf-8") as handle:
                handle.write("\n")

    def append(self, key: str, result: Any, seconds: float | None = None) -> None:
        """Log one finished trial: its result (JSON values) and the seconds it took."""
        entry: dict[str, Any] = {"kind": "trial", "key": key, "result": result}
        if seconds is not None:
            entry["wall_s"] = round(seconds, 3)
            self._seconds.pop(key, None)  # a trial run again: its new time, in finishing order
            self._seconds[key] = entry["wall_s"]
        atomic.append_line(self.path, _line(entry))


def _differences(old: Any, new: Any, key: str) -> str:
    if isinstance(old, dict) and isinstance(new, dict):
        names = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        if names:
            return ", ".join(names)
    return key
