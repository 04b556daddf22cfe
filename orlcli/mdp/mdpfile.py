"""Finite MDPs from JSON files (``orl shape --mdp FILE``), validated entry by entry.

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
names are distinct, non-empty and printable (no control characters: a name is shown
in the terminal, the CSVs and the figures, where ESC or a newline would act instead of
being read). Every violation is a ``ConfigError('mdp', ...)`` naming the state and the
action (by position and, when given, by name). The discount comes from ``--gamma``.

Limits, checked before the work they bound: a regular file (a FIFO would block, a device
such as /dev/zero never ends) of at most ``MAX_FILE_BYTES``, checked before reading (the
file is read by ``orlcli.inputs.load_mdp``; this module only parses its bytes);
S <= ``MAX_STATES``, A <= ``MAX_ACTIONS`` and S * A * S <= ``MAX_ENTRIES``, checked before
any number is converted; ``states``, ``actions`` and ``description`` at most
``MAX_TEXT_BYTES`` each. At the limits a file validates in a few seconds and the exact
solve of M and M' (dense S x S linear solves, O(S^3)) stays well under half a minute.

P and R are never turned into Python lists (a list of 8 million floats needs about
400 MB): the file stays bytes, the structure of each array is scanned bracket by
bracket, its syntax is checked by byte-table look-ups (``bytes.translate``) in chunks, and
its numbers are converted in one call to ``numpy.fromstring``. Only the small values
(names, description) go through ``json``.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from orlcli.errors import ConfigError
from orlcli.mdp.finite import ROW_SUM_TOLERANCE

_KEYS = ("P", "R", "states", "actions", "description")
#: Largest file ``orlcli.inputs.load_mdp`` reads; its size is checked before reading.
MAX_FILE_BYTES = 200 * 2**20
#: Refuse models whose exact solve (O(S^3) per step) or arrays would not fit the bounds
#: above; 1000 states is also the largest RiverSwim of ``orl shape --states``.
MAX_STATES = 1000
MAX_ACTIONS = 100
MAX_ENTRIES = 8_000_000  # S * A * S: 64 MB of float64 (S = 1000 with A = 8)
#: Largest JSON text of ``states``, ``actions`` or ``description``.
MAX_TEXT_BYTES = 2**20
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


def parse_mdp(data: bytes, path: Path | str) -> MDPFile:
    """Validate the bytes of an MDP file; raise ``ConfigError('mdp', ...)`` on the first problem.

    ``path`` only names the file in the errors: the bytes come from ``orlcli.inputs.load_mdp``,
    which reads the file (a regular file of at most ``MAX_FILE_BYTES``).
    """
    return _Document(Path(path), data).mdp()


def _fail(path: Path, accepts: str, detail: str) -> ConfigError:
    return ConfigError("mdp", f"a JSON MDP file with {accepts}", f"{path}: {detail}")


# ----------------------------------------------------------------------------- byte tables

_SPACE = re.compile(rb"[ \t\n\r]*")
_NON_SPACE = re.compile(rb"[^ \t\n\r]")
#: First byte that cannot be part of an array of numbers (a string, literal, object...).
_NOT_NUMERIC = re.compile(rb"[^0-9eE.+\-\[\], \t\n\r]")
_BRACKET = re.compile(rb"[\[\]]")
#: What the pair table cannot see: a second '.' or an 'e' followed by '.' or 'e'.
_MALFORMED_NUMBER = re.compile(rb"\.[0-9eE+\-]*\.|[eE][0-9+\-.]*[.eE]")
_BRACKETS_TO_SPACES = bytes.maketrans(b"[]", b"  ")
_DECODER = json.JSONDecoder()

# Byte classes of the syntax table (whitespace is dropped before it applies). Every look-up
# is a bytes.translate, which runs at memory speed; numpy fancy indexing is ten times slower.
_OPEN, _CLOSE, _COMMA, _DIGIT, _DOT, _EXP, _PLUS, _MINUS, _OTHER = range(9)
_NUMBER_CLASSES = (_DIGIT, _DOT, _EXP, _PLUS, _MINUS)
_classes = bytearray([_OTHER]) * 256
for _chars, _kind in (
    (b"[", _OPEN),
    (b"]", _CLOSE),
    (b",", _COMMA),
    (b"0123456789", _DIGIT),
    (b".", _DOT),
    (b"eE", _EXP),
    (b"+", _PLUS),
    (b"-", _MINUS),
):
    for _byte in _chars:
        _classes[_byte] = _kind
_CLASS = bytes(_classes)
_WHITESPACE = b" \t\n\r"
_KEPT = bytes(0 if byte in _WHITESPACE else 1 for byte in range(256))
_NUMERIC = bytes(1 if kind in _NUMBER_CLASSES else 0 for kind in range(256))
_OPENER = bytes(1 if kind in (_OPEN, _COMMA) else 0 for kind in range(256))
#: byte a * 9 + b is 1 when class b may follow class a in an array of JSON numbers
_FOLLOWERS = {
    _OPEN: (_OPEN, _CLOSE, _DIGIT, _MINUS),
    _CLOSE: (_CLOSE, _COMMA),
    _COMMA: (_OPEN, _DIGIT, _MINUS),
    _DIGIT: (_CLOSE, _COMMA, _DIGIT, _DOT, _EXP),
    _DOT: (_DIGIT,),
    _EXP: (_DIGIT, _PLUS, _MINUS),
    _PLUS: (_DIGIT,),
    _MINUS: (_DIGIT,),
}
_ALLOWED = bytes(
    1 if code < 81 and code % 9 in _FOLLOWERS.get(code // 9, ()) else 0 for code in range(256)
)
_CHUNK = 1 << 22  # bytes per step of the syntax check: bounds its temporary arrays


def _table(values: np.ndarray, table: bytes) -> np.ndarray:
    return np.frombuffer(values.tobytes().translate(table), dtype=np.uint8)


def _syntax_fault(data: bytes, start: int, stop: int) -> int | None:
    """Position of the first byte in ``data[start:stop]`` (an array of numbers, brackets and
    commas only) that breaks JSON syntax, or None.

    The pair table covers order (``[,``, ``,,``, ``][``, ``1[``, ``+1``, ``.5``, ``1.``,
    ``1e``...), plus two rules of their own: no whitespace inside a number (``1 2``) and no
    leading zero (``01``). A second '.' or 'e' is left to the number conversion.
    """
    carry = 3  # the last three kept bytes of the previous chunk
    chars = np.frombuffer(b"[[[", dtype=np.uint8)
    where = np.arange(start - carry, start, dtype=np.int64)
    for low in range(start, stop, _CHUNK):
        piece = data[low : min(low + _CHUNK, stop)]
        kept = np.flatnonzero(np.frombuffer(piece.translate(_KEPT), dtype=np.uint8))
        chars = np.concatenate(
            (chars[-carry:], np.frombuffer(piece.translate(None, _WHITESPACE), dtype=np.uint8))
        )
        where = np.concatenate((where[-carry:], kept + low))
        kind = _table(chars, _CLASS)
        before, after = kind[carry - 1 : -1], kind[carry:]  # the pairs ending at a new byte
        bad = _table(before * 9 + after, _ALLOWED) == 0
        numeric = _table(kind, _NUMERIC).astype(bool)
        gap = np.diff(where[carry - 1 :]) > 1
        bad |= numeric[carry - 1 : -1] & numeric[carry:] & gap
        # a leading zero: '0' opening an integer part (after '[', ',' or a sign) then a digit
        zero = (chars[carry - 1 : -1] == ord("0")) & (after == _DIGIT)
        sign = (kind[carry - 2 : -2] == _MINUS) & (kind[carry - 3 : -3] != _EXP)
        bad |= zero & (_table(kind[carry - 2 : -2], _OPENER).astype(bool) | sign)
        found = np.flatnonzero(bad)
        if found.size:
            return int(where[carry + found[0]])
    return None


# ----------------------------------------------------------------------------- the document


@dataclass
class _Array:
    """A scanned JSON array of numbers nested ``depth`` deep: its extent and shape."""

    start: int  # position of '['
    end: int  # just past the closing ']'
    counts: list[list[int]]  # counts[d]: element counts of the arrays d + 1 deep, in order
    rows: list[tuple[int, int]]  # (open, close) positions of the innermost arrays


@dataclass
class _NotArray:
    type_name: str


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

    def entry(self, key: str, path: list[int]) -> str:
        """``P[1][0][1] (state 1 'b', action 0, next state 1 'b')``; shorter paths likewise."""
        text = key + "".join(f"[{i}]" for i in path)
        parts = [self.state(path[0])] if path else []
        if len(path) > 1:
            parts.append(self.action(path[1]))
        if len(path) > 2:
            parts.append(f"next {self.state(path[2])}")
        return f"{text} ({', '.join(parts)})" if parts else text


class _Document:
    """One pass over the file's bytes: the top-level object, then the checks of P and R."""

    def __init__(self, path: Path, data: bytes) -> None:
        self.path = path
        self.data = data
        self.values: dict[str, Any] = {}
        self.names = _Namer(None, None)

    # ---------------------------------------------------------------- JSON syntax

    def _line(self, position: int) -> int:
        return self.data.count(b"\n", 0, position) + 1

    def _syntax(self, message: str, position: int) -> ConfigError:
        return _fail(self.path, "valid JSON", f"{message} at line {self._line(position)}")

    def _space(self, i: int) -> int:
        match = _SPACE.match(self.data, i)
        assert match is not None  # the pattern matches the empty string too
        return match.end()

    def _at(self, i: int) -> bytes:
        return self.data[i : i + 1]

    def _small_value(self, i: int, what: str) -> tuple[Any, int]:
        """Decode the (small) JSON value at ``i`` with ``json``: (value, end position)."""
        chunk = self.data[i : i + MAX_TEXT_BYTES]
        text = chunk.decode("utf-8", "surrogateescape")  # invalid bytes: checked below
        try:
            value, end = _DECODER.raw_decode(text)
        except json.JSONDecodeError as error:
            cut = i + len(chunk) < len(self.data)  # the value may go on past the cap
            if cut and (error.pos >= len(text) - 1 or error.msg.startswith("Unterminated")):
                raise _fail(
                    self.path, f"{what} of at most {MAX_TEXT_BYTES:,} bytes", "longer"
                ) from None
            line = self._line(i) + error.lineno - 1
            message = error.msg.removesuffix(" at")  # "Invalid control character at"
            raise _fail(self.path, "valid JSON", f"{message} at line {line}") from None
        except RecursionError:  # the decoder recurses once per nesting level
            raise _fail(
                self.path, "JSON nested at most about 1000 levels deep", "nesting too deep"
            ) from None
        except ValueError:  # an integer longer than Python converts (4300 digits)
            raise _fail(
                self.path, "numbers that fit a float", f"{what} holds a number too long to read"
            ) from None
        consumed = text[:end]
        if re.search("[\udc80-\udcff]", consumed):
            raise ConfigError("mdp", "a UTF-8 JSON file", str(self.path))
        return value, i + len(consumed.encode("utf-8", "surrogateescape"))

    # ---------------------------------------------------------------- top level

    def mdp(self) -> MDPFile:
        self._top_level()
        values = self.values
        for key in ("P", "R"):
            if key not in values:
                raise _fail(self.path, f"a '{key}' entry", f"no '{key}'")
        P = self._transitions(values["P"])
        R = self._rewards(values["R"], *P.shape[:2])
        actions = values.get("actions")
        states = values.get("states")
        action_names = tuple(actions) if actions else tuple(str(a) for a in range(P.shape[1]))
        return MDPFile(
            P, R, tuple(states) if states else None, action_names, values.get("description", "")
        )

    def _top_level(self) -> None:
        data, i = self.data, self._space(0)
        if i == len(data):
            raise self._syntax("Expecting value", i)
        if data[i] != ord("{"):
            got = "not an object"
            if len(data) - i <= MAX_TEXT_BYTES:  # small enough to say what it is
                got = type(self._small_value(i, "the document")[0]).__name__
            raise _fail(self.path, "a top-level object with keys P and R", got)
        i = self._space(i + 1)
        if self._at(i) == b"}":
            i += 1
        else:
            while True:
                if self._at(i) != b'"':
                    raise self._syntax("Expecting property name enclosed in double quotes", i)
                key, end = self._small_value(i, "a key")
                if key not in _KEYS:
                    allowed = ", ".join(_KEYS)
                    raise _fail(self.path, f"only the keys {allowed}", f"unknown key {key!r}")
                if key in self.values:
                    raise _fail(self.path, "each key once", f"'{key}' appears twice")
                i = self._space(end)
                if self._at(i) != b":":
                    raise self._syntax("Expecting ':' delimiter", i)
                i = self._value(key, self._space(i + 1))
                i = self._space(i)
                if self._at(i) == b",":
                    i = self._space(i + 1)
                    continue
                if self._at(i) == b"}":
                    i += 1
                    break
                raise self._syntax("Expecting ',' delimiter", i)
        if self._space(i) != len(data):
            raise self._syntax("Extra data", self._space(i))

    def _value(self, key: str, i: int) -> int:
        """Read the value of ``key`` at ``i`` into ``self.values``; return its end."""
        if key in ("P", "R") and self._at(i) == b"[":
            array = self._scan(key, i, 3 if key == "P" else 2)
            self.values[key] = array
            return array.end
        value, end = self._small_value(i, f"'{key}'")
        if key in ("P", "R"):
            self.values[key] = _NotArray(type(value).__name__)
        elif key == "description":
            if not isinstance(value, str):
                raise _fail(self.path, "a text 'description'", type(value).__name__)
            self.values[key] = value
        else:
            self.values[key] = self._names(key, value)
            self.names = _Namer(self.values.get("states"), self.values.get("actions"))
        return end

    def _names(self, key: str, names: Any) -> list[str] | None:
        if names is None:
            return None
        if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
            raise _fail(
                self.path,
                f"'{key}' a list of non-empty names",
                f"'{key}' is {type(names).__name__}",
            )
        for index, name in enumerate(names):
            if not name.isprintable():  # ESC, newline, tab, bidi overrides, ...
                k, char = next((k, c) for k, c in enumerate(name) if not c.isprintable())
                raise _fail(
                    self.path,
                    f"'{key}' names of printable characters (no control characters)",
                    f"{key}[{index}] {name!r} has {char!r} at index {k}",
                )
        if len(set(names)) != len(names):
            raise _fail(self.path, f"distinct '{key}' names", f"'{key}' repeats a name")
        return names

    # ---------------------------------------------------------------- arrays of numbers

    def _scan(self, key: str, start: int, depth: int) -> _Array:
        """Walk the brackets of the array at ``start``: its extent and the length of every
        sub-array, without converting a number. Stops at the first element of the wrong kind
        (a string, a list too deep, a number where a list belongs) and beyond ``MAX_STATES``
        states or ``MAX_ACTIONS`` actions, so the loop runs at most about
        MAX_STATES * (MAX_ACTIONS + 2) times whatever the file holds."""
        data = self.data
        odd = _NOT_NUMERIC.search(data, start)
        limit = odd.start() if odd else len(data)
        caps = {1: ("states", MAX_STATES), 2: ("actions", MAX_ACTIONS)}
        stack: list[int] = []  # elements so far of each open array, outermost first
        counts: list[list[int]] = [[] for _ in range(depth)]
        rows: list[tuple[int, int]] = []
        row_open = previous = start
        for match in _BRACKET.finditer(data, start, limit):
            position = match.start()
            level = len(stack)
            if 0 < level < depth:
                self._no_numbers_between(key, depth, start, previous, position, stack)
            if data[position] == ord("["):
                if level == depth:
                    path = [*_path(stack), data.count(b",", row_open, position)]
                    self._check_syntax(start, position)
                    raise self._wrong(
                        key,
                        path,
                        f"{key} nested {depth} levels deep ({_SHAPE[depth]})",
                        "is a list: nesting too deep",
                    )
                if level:
                    stack[-1] += 1
                    what, cap = caps[level] if level < depth else ("", 0)
                    if what and stack[-1] > cap:
                        self._check_syntax(start, position)
                        where = key if level == 1 else self.names.entry(key, [stack[0] - 1])
                        raise _fail(
                            self.path, f"at most {cap} {what}", f"{where} has more than {cap}"
                        )
                stack.append(0)
                row_open = position
            else:
                if level == depth:
                    filled = _NON_SPACE.search(data, row_open + 1, position) is not None
                    stack[-1] = data.count(b",", row_open + 1, position) + filled
                    rows.append((row_open, position))
                counts[level - 1].append(stack.pop())
                if not stack:
                    self._check_syntax(start, position + 1)
                    return _Array(start, position + 1, counts, rows)
            previous = position + 1
        if odd is None:
            self._check_syntax(start, len(data))
            raise self._syntax("Expecting ',' delimiter", len(data))
        # an element that is neither a number nor a list: name it by its position
        token = odd.start()
        while _CLASS[data[token - 1]] in _NUMBER_CLASSES:
            token -= 1  # '-Infinity' starts at its sign
        if len(stack) < depth:
            self._no_numbers_between(key, depth, start, previous, token, stack)
            path = [*_path(stack), stack[-1]]
            accepts = f"{key} an {_SHAPE[depth]} list of numbers"
        else:
            path = [*_path(stack), data.count(b",", row_open, token)]
            accepts = f"finite numbers in {key}"
        self._check_syntax(start, token)
        value, _ = self._small_value(token, f"an element of {key}")
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        raise self._wrong(key, path, accepts, f"is {shown}")

    def _no_numbers_between(
        self, key: str, depth: int, start: int, low: int, high: int, stack: list[int]
    ) -> None:
        """Between the brackets of an outer array only commas may stand, not numbers."""
        number = _NOT_SPACE_OR_COMMA.search(self.data, low, high)
        if number is not None:
            self._check_syntax(start, number.start())
            path = [*_path(stack), stack[-1]]
            accepts = f"{key} an {_SHAPE[depth]} list of numbers"
            raise self._wrong(key, path, accepts, "is a number, not a list")

    def _check_syntax(self, start: int, stop: int) -> None:
        """Invalid JSON is reported before anything else, as ``json`` would."""
        fault = _syntax_fault(self.data, start, stop)
        if fault is not None:
            raise self._syntax("Invalid JSON number or delimiter", fault)

    def _wrong(self, key: str, path: list[int], accepts: str, detail: str) -> ConfigError:
        return _fail(self.path, accepts, f"{self.names.entry(key, path)} {detail}")

    def _numbers(self, array: _Array, count: int, key: str) -> np.ndarray:
        """Every number of the array in document order, as float64 (one C-level conversion)."""
        text = self.data[array.start : array.end].translate(_BRACKETS_TO_SPACES)
        values = None
        with warnings.catch_warnings():
            # older numpy stops at a malformed number with a warning instead of an error
            warnings.simplefilter("error", DeprecationWarning)
            with contextlib.suppress(ValueError, DeprecationWarning):
                values = np.fromstring(text, dtype=float, sep=",")
        del text
        if values is None or values.size != count:
            bad = _MALFORMED_NUMBER.search(self.data, array.start, array.end)
            position = bad.start() if bad else array.start
            raise self._syntax(f"Invalid JSON number in {key}", position)
        return values

    def _token(self, array: _Array, row: int, j: int) -> str:
        """The text of element j of innermost array ``row``, as written in the file."""
        low, high = array.rows[row]
        token = self.data[low + 1 : high].split(b",")[j].strip().decode("ascii")
        return token if len(token) <= 40 else f"{token[:20]}... ({len(token)} characters)"

    # ---------------------------------------------------------------- P and R

    def _transitions(self, value: _Array | _NotArray) -> np.ndarray:
        path, names = self.path, self.names
        if isinstance(value, _NotArray) or not value.counts[0][0]:
            raise _fail(path, "P a non-empty S x A x S list", "P is not a non-empty list")
        S = value.counts[0][0]  # at most MAX_STATES, and A at most MAX_ACTIONS: see _scan
        per_state = np.array(value.counts[1])
        A = int(per_state[0])
        if not A:
            raise _fail(
                path, "P[s] a non-empty list of actions", f"P[0] ({names.state(0)}) is empty"
            )
        for key, n, what in (("states", S, "state"), ("actions", A, "action")):
            given = self.values.get(key)
            if given is not None and len(given) != n:
                raise _fail(path, f"{n} {what} names (P has {n} {key})", f"{len(given)} names")
        per_row = np.array(value.counts[2])
        bad_state = _first(per_state != A)
        bad_row = _first(per_row != S)
        if bad_state is not None and (bad_row is None or bad_state <= bad_row // A):
            got = int(per_state[bad_state])
            where = f"P[{bad_state}] ({names.state(bad_state)})"
            raise _fail(path, f"{A} actions in every P[s]", f"{where} has {got}")
        if bad_row is not None:
            s, a = divmod(bad_row, A)
            where = f"P[{s}][{a}] ({names.both(s, a)})"
            raise _fail(
                path, f"{S} probabilities in every P[s][a]", f"{where} has {per_row[bad_row]}"
            )
        if S * A * S > MAX_ENTRIES:
            raise _fail(
                path,
                f"at most {MAX_ENTRIES:,} probabilities (S x A x S)",
                f"{S} x {A} x {S} = {S * A * S:,}",
            )
        rows = self._numbers(value, S * A * S, "P").reshape(S * A, S)
        outside = _first((~((rows >= 0.0) & (rows <= 1.0))).ravel())
        bad_sum = None
        sums = rows.sum(axis=1)  # pairwise: within ~1e-15 of the exact sum, decided by fsum
        for row in np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOLERANCE / 2):
            if outside is not None and row > outside // S:
                break
            total = math.fsum(rows[row])
            if abs(total - 1.0) > ROW_SUM_TOLERANCE:
                bad_sum = (int(row), total)
                break
        if outside is not None and (bad_sum is None or outside // S <= bad_sum[0]):
            r, j = divmod(outside, S)
            s, a = divmod(r, A)
            entry = f"P[{s}][{a}][{j}] ({names.both(s, a)}, next {names.state(j)})"
            finite = math.isfinite(rows[r, j])
            accepts = "probabilities in [0, 1]" if finite else "finite numbers in P"
            raise _fail(path, accepts, f"{entry} is {self._token(value, r, j)}")
        if bad_sum is not None:
            s, a = divmod(bad_sum[0], A)
            raise _fail(
                path,
                f"rows of P summing to 1 within {ROW_SUM_TOLERANCE:g}",
                f"P[{s}][{a}] ({names.both(s, a)}) sums to {bad_sum[1]!r}",
            )
        return rows.reshape(S, A, S)

    def _rewards(self, value: _Array | _NotArray, S: int, A: int) -> np.ndarray:
        path, names = self.path, self.names
        if isinstance(value, _NotArray) or value.counts[0][0] != S:
            got = value.type_name if isinstance(value, _NotArray) else value.counts[0][0]
            raise _fail(path, f"R with {S} rows (one per state of P)", f"R has {got}")
        per_state = np.array(value.counts[1])
        bad_state = _first(per_state != A)
        if bad_state is not None:
            where = f"R[{bad_state}] ({names.state(bad_state)})"
            raise _fail(path, f"{A} rewards in every R[s]", f"{where} has {per_state[bad_state]}")
        R = self._numbers(value, S * A, "R").reshape(S, A)
        bad = _first((~np.isfinite(R) | (np.abs(R) > MAX_REWARD)).ravel())
        if bad is not None:
            s, a = divmod(bad, A)
            where = f"R[{s}][{a}] ({names.both(s, a)})"
            accepts = (
                "finite numbers in R" if not math.isfinite(R[s, a]) else "rewards with |R| <= 1e12"
            )
            raise _fail(path, accepts, f"{where} is {self._token(value, s, a)}")
        return R


_NOT_SPACE_OR_COMMA = re.compile(rb"[^ \t\n\r,]")
_SHAPE = {2: "S x A", 3: "S x A x S"}


def _path(stack: list[int]) -> list[int]:
    """Indices of the elements being read in every open array but the innermost."""
    return [n - 1 for n in stack[:-1]]


def _first(mask: np.ndarray) -> int | None:
    found = np.flatnonzero(mask)
    return int(found[0]) if found.size else None
