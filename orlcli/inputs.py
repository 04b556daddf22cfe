"""The user's input files, read for the command line: an ``--mdp`` file and a saved policy.

The engines open no file, so what a user hands ``orl`` by name is read here, and the
engines get the parsed values: ``load_mdp`` gives ``orl shape --mdp`` its model
(``orlcli.mdp.mdpfile``), ``read_policy_file`` gives ``orl neuroevo --evaluate`` and
``orl replay`` a policy (``orlcli.policies.layout``). Only a regular file of bounded
size is read (a FIFO would block, a device such as /dev/zero never ends), and it is read
once, so what is checked is what is parsed.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np

from orlcli.errors import ConfigError
from orlcli.mdp import mdpfile
from orlcli.mdp.mdpfile import MDPFile, parse_mdp
from orlcli.policies import layout
from orlcli.policies.layout import parse_policy_document


def load_mdp(path: Path | str) -> MDPFile:
    """Read and validate an MDP file; raise ``ConfigError('mdp', ...)`` on the first problem.

    The file is a regular file of at most ``orlcli.mdp.mdpfile.MAX_FILE_BYTES``, both
    checked before a byte is read.
    """
    path = Path(path)
    return parse_mdp(_mdp_bytes(path), path)


def _mdp_bytes(path: Path) -> bytes:
    """The file's bytes, if it is a regular file of at most ``MAX_FILE_BYTES``."""
    limit = mdpfile.MAX_FILE_BYTES
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        # non-blocking: a FIFO opens at once (then is refused) instead of waiting for a writer
        fd = os.open(path, flags)
    except OSError as error:
        raise ConfigError("mdp", "a readable JSON file", f"{path}: {error.strerror}") from None
    try:
        info = os.fstat(fd)  # of the file opened, so it cannot be swapped after the check
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError("mdp", "a regular file (not a FIFO, device or directory)", str(path))
        if info.st_size > limit:
            raise _too_big(path, info.st_size, limit)
        with os.fdopen(os.dup(fd), "rb") as handle:
            data = handle.read(limit + 1)  # it may have grown since fstat
    except OSError as error:
        raise ConfigError("mdp", "a readable JSON file", f"{path}: {error.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise _too_big(path, len(data), limit)
    return data


def _too_big(path: Path, size: int, limit: int) -> ConfigError:
    return ConfigError("mdp", f"a file of at most {limit:,} bytes", f"{path}: {size:,} bytes")


def _policy_text(path: Path) -> str:
    # stat before opening: opening a FIFO would block, and /dev/zero never ends
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise ValueError("not a regular file")
    with open(path, "rb") as handle:
        data = handle.read(layout.MAX_POLICY_BYTES + 1)
    if len(data) > layout.MAX_POLICY_BYTES:
        raise ValueError(f"larger than {layout.MAX_POLICY_BYTES:,} bytes")
    return data.decode("utf-8")


def read_policy_file(path: Path | str) -> tuple[np.ndarray, bool, int | None]:
    """Read and validate a policy file: (vector, bias, solved_on_reset_seed).

    Only a regular file of at most ``orlcli.policies.layout.MAX_POLICY_BYTES`` is read.
    Raises ``ValueError`` saying what is wrong (unreadable, not UTF-8, not JSON, not the
    schema), never another exception for a bad file.
    """
    try:
        text = _policy_text(Path(path))
    except UnicodeDecodeError:
        raise ValueError("cannot read it: not UTF-8 text") from None
    except OSError as error:
        raise ValueError(f"cannot read it: {type(error).__name__}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"not JSON: {error.msg} at line {error.lineno}") from None
    except RecursionError:
        raise ValueError("not JSON: nested too deeply") from None
    except ValueError as error:  # e.g. an integer longer than Python's digit limit
        raise ValueError(f"not JSON: {error}") from None
    try:
        return parse_policy_document(doc)
    except (ValueError, RecursionError, OverflowError) as error:
        raise ValueError(str(error) or type(error).__name__) from None
