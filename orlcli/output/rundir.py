"""The run directory: one run at a time, files committed only when the run succeeds.

``--out DIR`` (default ``runs/<command>-<timestamp>``) must be absent or empty
unless ``--force``; its nearest existing ancestor must be writable. ``check_run_dir``
checks without creating, so bad input leaves no directory behind.

While a run lives, ``RunDir``:

- holds an exclusive lock (``fcntl.flock`` on ``.orl.lock``, which names the holder),
  so a second run into the same directory is refused and says who holds it;
- writes every output into a private staging directory (``.orl-staging``); only
  ``commit`` moves the files into place, after checking that every one can be, so a
  failed or interrupted run leaves the directory as it was. The trial log of a sweep
  is the one exception: it is written in place, where ``--resume`` finds it;
- with ``--force``, removes at commit the files the previous run listed as its
  outputs in its ``summary.json``, and only those: a user's other files stay.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError, RunError
from orlcli.output import atomic

LOCK_NAME = ".orl.lock"
#: How often a run tries to lock when the lock file keeps being replaced under it.
LOCK_ATTEMPTS = 20
STAGING_NAME = ".orl-staging"
#: Entries of a run directory that do not make it "non-empty".
PRIVATE_NAMES = frozenset({LOCK_NAME, STAGING_NAME})


def default_run_dir(command: str, root: Path = Path("runs")) -> Path:
    """A new directory ``runs/<command>-<timestamp>[-N]``, created here so no two runs share it."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    root.mkdir(parents=True, exist_ok=True)
    for n in range(1, 10_000):
        candidate = root / (f"{command}-{stamp}" if n == 1 else f"{command}-{stamp}-{n}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise RunError(f"no free run directory name under {root}")


def _visible_entries(out: Path) -> list[Path]:
    return [p for p in out.iterdir() if p.name not in PRIVATE_NAMES]


def check_run_dir(out: Path, force: bool, resume: bool = False) -> None:
    """Refuse an unusable ``--out`` with a ``ConfigError``; create nothing."""
    if out.exists():
        if not out.is_dir():
            raise ConfigError("out", "a directory path (this path is a file)", str(out))
        if not resume and _visible_entries(out) and not force:
            raise ConfigError(
                "out", "an empty or new directory, or an existing one with --force", str(out)
            )
        if not os.access(out, os.W_OK | os.X_OK):
            raise ConfigError("out", "a writable directory", str(out))
        return
    ancestor = out.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError("out", "a path inside a writable directory", str(out))


def previous_outputs(out: Path) -> list[str]:
    """The files an earlier orl run in ``out`` listed as its outputs (none if unreadable)."""
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return []
    files = summary.get("files") if isinstance(summary, dict) else None
    if not isinstance(files, list):
        return []
    return [f for f in files if isinstance(f, str) and _is_inside(f)]


def _is_inside(relative: str) -> bool:
    parts = Path(relative).parts
    return bool(parts) and not Path(relative).is_absolute() and ".." not in parts


@dataclass
class RunDir:
    """A run directory and the relative paths of the files written into it, in order.

    Files go to ``staging`` until ``commit``; ``open`` takes the lock and makes the
    staging area. ``prefix`` makes a view on a sub-directory (``sub``), sharing both.
    """

    path: Path
    files: list[str] = field(default_factory=list)
    staging: Path | None = None
    prefix: str = ""
    _lock: Any = None
    _created: bool = False

    # ------------------------------------------------------------------ life cycle

    def open(
        self, command: str, force: bool = False, resume: bool = False, created: bool = False
    ) -> None:
        """Create the directory if needed, lock it, re-check it, and make the staging area.

        ``created``: the caller made the directory for this run (``default_run_dir``).
        """
        self._created = created or not self.path.exists()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(
                "out", "a directory that can be created", f"{self.path}: {error.strerror}"
            ) from None
        self._take_lock(command)
        if not resume and not force and _visible_entries(self.path) and not self._created:
            # another run filled it between the check and the lock
            self.close()
            raise ConfigError(
                "out", "an empty or new directory, or an existing one with --force", str(self.path)
            )
        self.staging = self.path / STAGING_NAME
        # left by a killed run (we hold the lock), or not a directory at all
        if self.staging.is_symlink() or self.staging.is_file():
            self.staging.unlink()
        shutil.rmtree(self.staging, ignore_errors=True)
        self.staging.mkdir()

    def _take_lock(self, command: str) -> None:
        # The holder removes the lock file when it is done (``close``), so a run may open
        # the file just before it goes and then lock a file no longer in the directory.
        # Holding the lock counts only if the locked file is still the one at the path;
        # otherwise the run tries again on the new file.
        path = self.path / LOCK_NAME
        for _ in range(LOCK_ATTEMPTS):
            try:
                handle = open(path, "a+", encoding="utf-8")  # noqa: SIM115
            except OSError as error:  # e.g. a directory of that name
                raise ConfigError(
                    "out", f"a directory whose {LOCK_NAME} orl can lock", f"{self.path}: {error}"
                ) from None
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "another orl run"
                handle.close()
                raise ConfigError(
                    "out", "a directory no other orl run is writing to", f"{self.path}: {holder}"
                ) from None
            if _same_file(handle, path):
                break
            handle.close()  # the last holder removed it meanwhile: lock the new one
        else:
            raise ConfigError("out", "a directory whose lock file stays put", str(self.path))
        handle.seek(0)
        handle.truncate()
        handle.write(f"in use by orl {command} (pid {os.getpid()})\n")
        handle.flush()
        self._lock = handle

    def commit(self, force: bool = False) -> None:
        """Move every staged file into place (after removing the last run's, with ``force``)."""
        assert self.staging is not None, "open() the run directory first"
        staged = [r for r in self.files if (self.staging / r).is_file()]
        for relative in staged:
            target = self.path / relative
            if target.is_dir() or any(p.is_file() for p in _parents_below(target, self.path)):
                raise RunError(
                    f"cannot write {relative} in {self.path}: a directory or file is in the way; "
                    "nothing was changed"
                )
        if force:
            for relative in previous_outputs(self.path):
                old = self.path / relative
                if old.is_file() and relative not in self.files:
                    old.unlink()
                    _remove_empty_parents(old.parent, self.path)
        for relative in staged:
            target = self.path / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.staging / relative, target)
        shutil.rmtree(self.staging, ignore_errors=True)
        self.staging = None

    def abandon(self) -> None:
        """Drop what a failed run staged; a directory this run created goes if nothing is left."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        if self._created and not _visible_entries(self.path):
            self.close()
            try:
                (self.path / LOCK_NAME).unlink(missing_ok=True)
                self.path.rmdir()
            except OSError:
                pass

    def close(self) -> None:
        """Release the lock and remove the lock file, so a finished run leaves none behind.

        The file is removed while the lock is still held; a run that opened it just before
        sees that the file it locked is gone and locks the new one (``_take_lock``).
        """
        if self._lock is not None:
            try:
                if _same_file(self._lock, self.path / LOCK_NAME):
                    (self.path / LOCK_NAME).unlink()
            except OSError:
                self._lock.truncate(0)  # cannot remove it: at least name no holder
                self._lock.flush()
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    # ------------------------------------------------------------------ writing

    def sub(self, directory: str) -> RunDir:
        """A view on ``directory`` inside this run: its files are this run's files too."""
        view = RunDir(self.path / directory, self.files, self.staging, f"{self.prefix}{directory}/")
        return view

    def reserve(self, relative: str) -> Path:
        """Where to write ``relative`` (staged until commit); it is listed as a file of the run."""
        return self._target(relative)

    def _target(self, relative: str) -> Path:
        relative = self.prefix + relative
        if relative not in self.files:
            self.files.append(relative)
        root = self.staging if self.staging is not None else self.path
        return root / relative

    def create(self) -> None:
        """For use without ``open`` (a library caller writing a result): just the directory."""
        self.path.mkdir(parents=True, exist_ok=True)

    def write_csv(self, relative: str, header: list[str], rows: Any) -> Path:
        return atomic.write_csv(self._target(relative), header, rows)

    def write_json(self, relative: str, obj: Any) -> Path:
        return atomic.write_json(self._target(relative), obj)

    def write_bytes(self, relative: str, data: bytes) -> Path:
        return atomic.write_bytes(self._target(relative), data)

    def save_figure(self, relative: str, figure: Any) -> Path:
        """Render a matplotlib figure to PNG in memory (``plotting.png_bytes``), then write it
        atomically."""
        from orlcli.output.plotting import png_bytes

        return self.write_bytes(relative, png_bytes(figure))


def _parents_below(target: Path, root: Path) -> list[Path]:
    parents = []
    for parent in target.parents:
        if parent == root:
            break
        parents.append(parent)
    return parents


def _remove_empty_parents(directory: Path, root: Path) -> None:
    while directory != root and directory.is_dir() and not any(directory.iterdir()):
        directory.rmdir()
        directory = directory.parent


def _same_file(handle: Any, path: Path) -> bool:
    """Whether the open file ``handle`` is the file at ``path`` now (same device and inode)."""
    try:
        mine, there = os.fstat(handle.fileno()), os.stat(path)
    except OSError:
        return False
    return (mine.st_dev, mine.st_ino) == (there.st_dev, there.st_ino)
