"""Finite MDPs read from JSON files (``orl shape --mdp FILE``), validated entry by entry.

File format (an object; only these keys)::

    {
      "P": [[[p(s'|s,a) for s'] for a] for s],   # S x A x S, required
      "R": [[r(s,a) for a] for s],               # S x A mean rewards, required
      "states": ["name", ...],                   # optional, S names
      "actions": ["name", ...],                  # optional, A names
      "description": "free text"                 # optional
    }

Positions in the file are 0-based (``P[2][1]`` is the third state, second action).
Rules: P and R are lists of numbers of the right nesting and lengths; every
probability is in [0, 1]; every row P[s][a] sums to 1 within 1e-9; rewards are
finite and at most ``MAX_REWARD`` (1e12) in absolute value, so V* cannot overflow;
the JSON may nest at most about 1000 levels (Python's decoder). Every violation is a
``ConfigError('mdp', ...)`` naming the state and the action (by position and, when
given, by name). The discount comes from ``--gamma``, not from the file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from orlcli.errors import ConfigError
from orlcli.mdp.finite import ROW_SUM_TOLERANCE

_KEYS = ("P", "R", "states", "actions", "description")
#: Refuse absurd files before building arrays from them.
MAX_STATES = 5000
MAX_ACTIONS = 100
#: Largest |R(s, a)| accepted: V* is up to max|R| / (1 - gamma), so a bigger reward can
#: overflow (1e308 makes V* NaN) or leave no precision for the checks.
MAX_REWARD = 1e12


@dataclass(frozen=True)
class MDPFile:
    """A validated MDP from a file: arrays plus the names used in tables and errors."""

    P: np.ndarray  # S x A x S transition probabilities
    R: np.ndarray  # S x A mean rewards
    state_names: tuple[str, ...] | None  # None: states are shown by number
    action_names: tuple[str, ...]  # the file's names, or "0", "1", ...
    description: str


def _fail(path: Path, accepts: str, detail: str) -> ConfigError:
    return ConfigError("mdp", f"a JSON MDP file with {accepts}", f"{path}: {detail}")


def _number(value: Any) -> float | None:
    """The value as a finite float, or None (booleans, text, NaN, inf, huge integers)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


class _Namer:
    def __init__(self, states: list[str] | None, actions: list[str] | None) -> None:
        self.states = states
        self.actions = actions

    def state(self, s: int) -> str:
        name = f" {self.states[s]!r}" if self.states and s < len(self.states) else ""
        return f"state {s}{name}"

    def action(self, a: int) -> str:
        name = f" {self.actions[a]!r}" if self.actions and a < len(self.actions) else ""
        return f"action {a}{name}"

    def both(self, s: int, a: int) -> str:
        return f"{self.state(s)}, {self.action(a)}"


def _names(path: Path, data: dict[str, Any], key: str) -> list[str] | None:
    names = data.get(key)
    if names is None:
        return None
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
        raise _fail(
            path, f"'{key}' a list of non-empty names", f"'{key}' is {type(names).__name__}"
        )
    if len(set(names)) != len(names):
        raise _fail(path, f"distinct '{key}' names", f"'{key}' repeats a name")
    return names


def load_mdp(path: Path) -> MDPFile:
    """Read and validate an MDP file; raise ``ConfigError('mdp', ...)`` on the first problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError("mdp", "a readable JSON file", f"{path}: {error.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError("mdp", "a UTF-8 JSON file", str(path)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise _fail(path, "valid JSON", f"{error.msg} at line {error.lineno}") from None
    except RecursionError:  # the decoder recurses once per nesting level
        raise _fail(
            path, "JSON nested at most about 1000 levels deep", "nesting too deep"
        ) from None
    return mdp_from_dict(data, path)


def mdp_from_dict(data: Any, path: Path = Path("<mdp>")) -> MDPFile:
    """Validate an already-parsed MDP document (the part of ``load_mdp`` after JSON)."""
    if not isinstance(data, dict):
        raise _fail(path, "a top-level object with keys P and R", type(data).__name__)
    unknown = [k for k in data if k not in _KEYS]
    if unknown:
        raise _fail(path, f"only the keys {', '.join(_KEYS)}", f"unknown key {unknown[0]!r}")
    for key in ("P", "R"):
        if key not in data:
            raise _fail(path, f"a '{key}' entry", f"no '{key}'")
    states = _names(path, data, "states")
    actions = _names(path, data, "actions")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _fail(path, "a text 'description'", type(description).__name__)
    names = _Namer(states, actions)
    P_raw, R_raw = data["P"], data["R"]
    if not isinstance(P_raw, list) or not P_raw:
        raise _fail(path, "P a non-empty S x A x S list", "P is not a non-empty list")
    S = len(P_raw)
    if S > MAX_STATES:
        raise _fail(path, f"at most {MAX_STATES} states", f"{S} states")
    if not isinstance(P_raw[0], list) or not P_raw[0]:
        raise _fail(path, "P[s] a non-empty list of actions", f"P[0] ({names.state(0)}) is empty")
    A = len(P_raw[0])
    if A > MAX_ACTIONS:
        raise _fail(path, f"at most {MAX_ACTIONS} actions", f"{A} actions")
    if states is not None and len(states) != S:
        raise _fail(path, f"{S} state names (P has {S} states)", f"{len(states)} names")
    if actions is not None and len(actions) != A:
        raise _fail(path, f"{A} action names (P has {A} actions)", f"{len(actions)} names")
    P = np.zeros((S, A, S))
    for s, per_state in enumerate(P_raw):
        if not isinstance(per_state, list) or len(per_state) != A:
            got = len(per_state) if isinstance(per_state, list) else type(per_state).__name__
            raise _fail(path, f"{A} actions in every P[s]", f"P[{s}] ({names.state(s)}) has {got}")
        for a, row in enumerate(per_state):
            where = f"P[{s}][{a}] ({names.both(s, a)})"
            if not isinstance(row, list) or len(row) != S:
                got = len(row) if isinstance(row, list) else type(row).__name__
                raise _fail(path, f"{S} probabilities in every P[s][a]", f"{where} has {got}")
            for j, raw in enumerate(row):
                p = _number(raw)
                entry = f"P[{s}][{a}][{j}] ({names.both(s, a)}, next {names.state(j)})"
                if p is None:
                    raise _fail(path, "finite numbers in P", f"{entry} is {raw!r}")
                if not 0.0 <= p <= 1.0:
                    raise _fail(path, "probabilities in [0, 1]", f"{entry} is {raw!r}")
                P[s, a, j] = p
            total = math.fsum(P[s, a])
            if abs(total - 1.0) > ROW_SUM_TOLERANCE:
                raise _fail(
                    path,
                    f"rows of P summing to 1 within {ROW_SUM_TOLERANCE:g}",
                    f"{where} sums to {total!r}",
                )
    if not isinstance(R_raw, list) or len(R_raw) != S:
        got = len(R_raw) if isinstance(R_raw, list) else type(R_raw).__name__
        raise _fail(path, f"R with {S} rows (one per state of P)", f"R has {got}")
    R = np.zeros((S, A))
    for s, per_state in enumerate(R_raw):
        if not isinstance(per_state, list) or len(per_state) != A:
            got = len(per_state) if isinstance(per_state, list) else type(per_state).__name__
            raise _fail(path, f"{A} rewards in every R[s]", f"R[{s}] ({names.state(s)}) has {got}")
        for a, raw in enumerate(per_state):
            r = _number(raw)
            where = f"R[{s}][{a}] ({names.both(s, a)})"
            if r is None:
                raise _fail(path, "finite numbers in R", f"{where} is {raw!r}")
            if abs(r) > MAX_REWARD:
                raise _fail(path, "rewards with |R| <= 1e12", f"{where} is {raw!r}")
            R[s, a] = r
    action_names = tuple(actions) if actions else tuple(str(a) for a in range(A))
    return MDPFile(P, R, tuple(states) if states else None, action_names, description)
