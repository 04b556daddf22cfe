"""JSON MDP files: a valid file loads exactly; each violation names the state and action;
devices, FIFOs and oversize files are refused unread; a model at the limits validates."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orlcli.errors import ConfigError
from orlcli.inputs import load_mdp
from orlcli.mdp import mdpfile
from orlcli.mdp.mdpfile import (
    MAX_ACTIONS,
    MAX_ENTRIES,
    MAX_FILE_BYTES,
    MAX_STATES,
)


def valid_doc() -> dict:
    return {
        "description": "two states, two actions",
        "states": ["home", "away"],
        "actions": ["stay", "go"],
        "P": [[[1.0, 0.0], [0.25, 0.75]], [[0.0, 1.0], [1.0, 0.0]]],
        "R": [[0.0, 1.0], [2.0, -0.5]],
    }


def write(tmp_path: Path, doc) -> Path:
    path = tmp_path / "m.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def test_valid_file_loads_exactly(tmp_path: Path) -> None:
    mdp = load_mdp(write(tmp_path, valid_doc()))
    np.testing.assert_array_equal(mdp.P[0, 1], [0.25, 0.75])
    np.testing.assert_array_equal(mdp.R, [[0.0, 1.0], [2.0, -0.5]])
    assert mdp.state_names == ("home", "away")
    assert mdp.action_names == ("stay", "go")
    assert mdp.description == "two states, two actions"


def test_names_are_optional(tmp_path: Path) -> None:
    doc = valid_doc()
    del doc["states"], doc["actions"], doc["description"]
    mdp = load_mdp(write(tmp_path, doc))
    assert mdp.state_names is None
    assert mdp.action_names == ("0", "1")


def test_row_sum_within_1e9_is_accepted(tmp_path: Path) -> None:
    doc = valid_doc()
    doc["P"][0][1] = [0.25, 0.75 + 5e-10]
    load_mdp(write(tmp_path, doc))


def _mutate(doc: dict, how: str) -> dict:
    if how == "row_sum":
        doc["P"][1][0] = [0.0, 0.9]
    elif how == "row_sum_tiny":
        doc["P"][1][0] = [2e-9, 1.0]
    elif how == "negative":
        doc["P"][0][1] = [-0.25, 1.25]
    elif how == "above_one":
        doc["P"][1][1] = [1.5, 0.0]
    elif how == "text_prob":
        doc["P"][1][1] = ["1", 0.0]
    elif how == "nan_prob":
        doc["P"][0][0] = [float("nan"), 1.0]
    elif how == "short_row":
        doc["P"][1][1] = [1.0]
    elif how == "missing_action":
        doc["P"][1] = [[0.0, 1.0]]
    elif how == "R_rows":
        doc["R"] = [[0.0, 1.0]]
    elif how == "R_cols":
        doc["R"][1] = [2.0]
    elif how == "R_text":
        doc["R"][1][0] = "two"
    elif how == "R_bool":
        doc["R"][0][1] = True
    elif how == "state_names":
        doc["states"] = ["only one"]
    elif how == "action_names":
        doc["actions"] = ["stay", "go", "fly"]
    elif how == "unknown_key":
        doc["gamma"] = 0.9
    elif how == "no_P":
        del doc["P"]
    return doc


# (mutation, fragments the one-line message must contain)
BAD = [
    ("row_sum", ["P[1][0]", "state 1 'away'", "action 0 'stay'", "sums to 0.9", "1e-09"]),
    ("row_sum_tiny", ["P[1][0]", "state 1 'away'", "action 0 'stay'", "sums to"]),
    ("negative", ["P[0][1][0]", "state 0 'home'", "action 1 'go'", "[0, 1]", "-0.25"]),
    ("above_one", ["P[1][1][0]", "state 1 'away'", "action 1 'go'", "next state 0", "1.5"]),
    ("text_prob", ["P[1][1][0]", "state 1 'away'", "action 1 'go'", "'1'"]),
    ("nan_prob", ["P[0][0][0]", "state 0 'home'", "action 0 'stay'"]),
    ("short_row", ["P[1][1]", "state 1 'away'", "action 1 'go'", "has 1"]),
    ("missing_action", ["P[1]", "state 1 'away'", "has 1"]),
    ("R_rows", ["R with 2 rows", "R has 1"]),
    ("R_cols", ["R[1]", "state 1 'away'", "has 1"]),
    ("R_text", ["R[1][0]", "state 1 'away'", "action 0 'stay'", "'two'"]),
    ("R_bool", ["R[0][1]", "state 0 'home'", "action 1 'go'"]),
    ("state_names", ["2 state names", "1 names"]),
    ("action_names", ["2 action names", "3 names"]),
    ("unknown_key", ["unknown key 'gamma'"]),
    ("no_P", ["no 'P'"]),
]


@pytest.mark.parametrize(("how", "fragments"), BAD, ids=[b[0] for b in BAD])
def test_violations_name_state_and_action(tmp_path: Path, how: str, fragments) -> None:
    path = write(tmp_path, _mutate(valid_doc(), how))
    with pytest.raises(ConfigError) as info:
        load_mdp(path)
    message = info.value.message()
    assert info.value.field == "mdp"
    assert message.startswith("--mdp accepts ")
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, message


def test_unnamed_states_are_named_by_position(tmp_path: Path) -> None:
    doc = valid_doc()
    del doc["states"], doc["actions"]
    doc["P"][1][0] = [0.5, 0.4]
    with pytest.raises(ConfigError, match=r"P\[1\]\[0\] \(state 1, action 0\) sums to 0.9"):
        load_mdp(write(tmp_path, doc))


@pytest.mark.parametrize(
    ("content", "fragment"),
    [("{not json", "valid JSON"), ("[1, 2]", "top-level object"), ("", "valid JSON")],
)
def test_malformed_files(tmp_path: Path, content: str, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        load_mdp(write(tmp_path, content))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="a readable JSON file"):
        load_mdp(tmp_path / "absent.json")


@pytest.mark.parametrize("depth", [2_000, 100_000])
def test_deeply_nested_json_is_a_config_error(tmp_path: Path, depth: int) -> None:
    # the JSON decoder recurses per level; a RecursionError used to escape (exit 1)
    path = write(tmp_path, '{"P": ' + "[" * depth + "]" * depth + ', "R": []}')
    with pytest.raises(ConfigError) as info:
        load_mdp(path)
    message = info.value.message()
    assert message.startswith("--mdp accepts ")
    assert "nesting too deep" in message


@pytest.mark.parametrize("reward", [1e308, -1e13, 10**400])
def test_huge_rewards_are_refused_naming_state_and_action(tmp_path: Path, reward) -> None:
    # R = 1e308 overflowed V* to NaN; |R| is capped at 1e12 (10**400 is not even a float)
    doc = json.dumps(valid_doc()).replace("-0.5", str(reward))
    with pytest.raises(ConfigError) as info:
        load_mdp(write(tmp_path, doc))
    message = info.value.message()
    assert "R[1][1] (state 1 'away', action 1 'go')" in message, message


def test_reward_at_the_cap_is_accepted(tmp_path: Path) -> None:
    doc = valid_doc()
    doc["R"][0][0] = -1e12
    assert load_mdp(write(tmp_path, doc)).R[0, 0] == -1e12
    doc["R"][0][0] = 1.0000001e12
    with pytest.raises(ConfigError, match=r"rewards with \|R\| <= 1e12"):
        load_mdp(write(tmp_path, doc))


# ----------------------------------------------------------------------------- what is read


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path: Path) -> None:
    # opening a FIFO for reading blocks until a writer comes: the load used to hang forever
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []
    worker = threading.Thread(target=lambda: _catch(outcome, fifo), daemon=True)
    start = time.monotonic()
    worker.start()
    worker.join(timeout=5)
    try:
        assert not worker.is_alive(), "load_mdp blocked on a FIFO"
        assert time.monotonic() - start < 1.0
        assert isinstance(outcome[0], ConfigError)
        assert "a regular file" in outcome[0].message()
    finally:
        if worker.is_alive():  # release the blocked open, so the thread ends
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))


def _catch(outcome: list[BaseException], path: Path) -> None:
    try:
        load_mdp(path)
    except BaseException as error:
        outcome.append(error)


@pytest.mark.parametrize("device", ["/dev/null", "/dev/zero"])
def test_devices_are_refused_as_not_a_regular_file(device: str) -> None:
    if not Path(device).exists():
        pytest.skip(f"no {device}")
    start = time.monotonic()
    with pytest.raises(ConfigError, match="a regular file"):
        load_mdp(Path(device))
    assert time.monotonic() - start < 1.0


@pytest.mark.slow
def test_dev_zero_is_refused_at_once_in_a_memory_limited_process() -> None:
    # /dev/zero used to be read into memory (4 GB in 10 s); the child may use at most 1 GB
    code = (
        "import resource, sys, time\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))\n"
        "from orlcli.errors import ConfigError\n"
        "from orlcli.inputs import load_mdp\n"
        "start = time.monotonic()\n"
        "try:\n"
        "    load_mdp('/dev/zero')\n"
        "except ConfigError as error:\n"
        "    print(round(time.monotonic() - start, 3), error.message())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    seconds, message = done.stdout.split(" ", 1)
    assert float(seconds) < 1.0
    assert "a regular file" in message


def test_an_oversize_file_is_refused_before_reading(tmp_path: Path) -> None:
    path = tmp_path / "huge.json"
    with open(path, "wb") as handle:
        handle.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk space, no time
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError) as info:
            load_mdp(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert f"at most {MAX_FILE_BYTES:,} bytes" in info.value.message()
    assert peak < 10 * 2**20  # nothing of the file was read


def test_a_file_of_exactly_the_size_limit_is_read(tmp_path: Path, monkeypatch) -> None:
    path = write(tmp_path, valid_doc())
    size = path.stat().st_size
    monkeypatch.setattr(mdpfile, "MAX_FILE_BYTES", size)
    assert load_mdp(path).P.shape == (2, 2, 2)
    monkeypatch.setattr(mdpfile, "MAX_FILE_BYTES", size - 1)
    with pytest.raises(ConfigError, match=f"at most {size - 1:,} bytes"):
        load_mdp(path)


@pytest.mark.parametrize("where", ["R", "P", "description", "states"])
def test_integers_too_large_for_a_float_are_config_errors(tmp_path: Path, where: str) -> None:
    # a 5000-digit literal made json raise ValueError (Python's 4300-digit limit): exit 70
    big = "1" * 5000
    doc = json.dumps(valid_doc())
    if where == "R":
        doc = doc.replace("-0.5", big)
    elif where == "P":
        doc = doc.replace("0.75", big)
    elif where == "description":
        doc = doc.replace('"two states, two actions"', big)
    else:
        doc = doc.replace('"away"', big)
    with pytest.raises(ConfigError) as info:
        load_mdp(write(tmp_path, doc))
    message = info.value.message()
    assert message.startswith("--mdp accepts ")
    assert "\n" not in message
    assert len(message) < 400  # the literal is shortened, not echoed
    if where in ("R", "P"):
        assert "R[1][1]" in message or "P[0][1][1]" in message


# ----------------------------------------------------------------------------- names are text

CONTROL = ["\x1b[31m", "\n", "\r", "\t", "\x00", "\x7f", "\x9b", "\u202e", "\u2028"]


@pytest.mark.parametrize("char", CONTROL, ids=[repr(c) for c in CONTROL])
@pytest.mark.parametrize("key", ["states", "actions"])
def test_control_characters_in_names_are_refused(tmp_path: Path, key: str, char: str) -> None:
    doc = valid_doc()
    doc[key][1] = f"x{char}y"
    with pytest.raises(ConfigError) as info:
        load_mdp(write(tmp_path, json.dumps(doc)))
    message = info.value.message()
    assert message.isprintable(), repr(message)  # shown escaped, never raw
    assert f"{key}[1]" in message
    assert "index 1" in message
    assert "printable" in message


def test_printable_unicode_names_are_kept(tmp_path: Path) -> None:
    doc = valid_doc()
    doc["states"] = ["état", "状态 2"]
    assert load_mdp(write(tmp_path, json.dumps(doc, ensure_ascii=False))).state_names == (
        "état",
        "状态 2",
    )


# ----------------------------------------------------------------------------- the byte parser


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('{"P": [[[1 0]]], "R": [[0]]}', "valid JSON"),  # no comma
        ('{"P": [[[01]]], "R": [[0]]}', "valid JSON"),  # leading zero
        ('{"P": [[[.5, .5]]], "R": [[0]]}', "valid JSON"),
        ('{"P": [[[1.]]], "R": [[0]]}', "valid JSON"),
        ('{"P": [[[+1]]], "R": [[0]]}', "valid JSON"),
        ('{"P": [[[1.0.0]]], "R": [[0]]}', "valid JSON"),
        ('{"P": [[[1,]]], "R": [[0]]}', "valid JSON"),
        ('{"P": [[[1]] [[1]]], "R": [[0], [0]]}', "valid JSON"),
        ('{"P": [[[1]]], "R": [[0]]} x', "Extra data"),
        ('{"P": [[[1]]]', "valid JSON"),
        ('{"P": [[[1]]], "P": [[[1]]], "R": [[0]]}', "'P' appears twice"),
        ('{"P": [[[1]], 5], "R": [[0], [0]]}', "P[1] (state 1) is a number, not a list"),
        ('{"P": [["x"]], "R": [[0]]}', "P[0][0] (state 0, action 0) is 'x'"),
        ('{"P": [[[-Infinity]]], "R": [[0]]}', "is -inf"),
        ('{"P": [[[1]]], "R": [[null]]}', "R[0][0] (state 0, action 0) is None"),
        ('{"P": [[[1]]], "R": [[[0]]]}', "R[0][0] (state 0, action 0) is a list"),
    ],
)
def test_syntax_and_kinds_of_elements(tmp_path: Path, text: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_mdp(write(tmp_path, text))
    assert fragment in info.value.message(), info.value.message()


def test_pretty_printed_files_in_any_key_order_load_the_same(tmp_path: Path) -> None:
    doc = valid_doc()
    compact = load_mdp(write(tmp_path, json.dumps(doc, separators=(",", ":"))))
    reordered = {key: doc[key] for key in ("R", "actions", "P", "states", "description")}
    pretty = load_mdp(write(tmp_path, json.dumps(reordered, indent=4)))
    np.testing.assert_array_equal(compact.P, pretty.P)
    np.testing.assert_array_equal(compact.R, pretty.R)
    assert compact.state_names == pretty.state_names


def _reference(text: str) -> tuple[np.ndarray, np.ndarray] | None:
    """What a file means by json and the rules, entry by entry (None: refused)."""
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        return None
    if not isinstance(doc, dict) or set(doc) - {"P", "R", "states", "actions", "description"}:
        return None

    def numbers(value, depth):
        if depth == 0:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            return ok and np.isfinite(float(value))
        return isinstance(value, list) and all(numbers(v, depth - 1) for v in value)

    P, R = doc.get("P"), doc.get("R")
    if not (numbers(P, 3) and numbers(R, 2)) or not P or not P[0]:
        return None
    S, A = len(P), len(P[0])
    if any(len(p) != A or any(len(row) != S for row in p) for p in P):
        return None
    if len(R) != S or any(len(r) != A for r in R):
        return None
    P, R = np.array(P, dtype=float), np.array(R, dtype=float)
    if np.any((P < 0) | (P > 1)) or np.any(np.abs(R) > 1e12):
        return None
    if any(abs(sum(sorted(row)) - 1.0) > 1e-9 for row in P.reshape(-1, S)):
        return None
    for key, n in (("states", S), ("actions", A)):
        names = doc.get(key)
        if names is not None and (
            not isinstance(names, list)
            or len(names) != n
            or not all(isinstance(x, str) and x and x.isprintable() for x in names)
            or len(set(names)) != len(names)
        ):
            return None
    if not isinstance(doc.get("description", ""), str):
        return None
    return P, R


def _mutations(seed: int, count: int):
    rng = random.Random(seed)
    alphabet = list('[]{},:" \n0123456789.eE+-xtrunlfaNI\\')
    for _ in range(count):
        S, A = rng.randint(1, 3), rng.randint(1, 3)
        P = [
            [[rng.choice([0, 0.25, 0.5, 1]) for _ in range(S)] for _ in range(A)] for _ in range(S)
        ]
        P = [[[x / (sum(row) or 1) for x in row] for row in p] for p in P]
        doc = {"P": P, "R": [[rng.choice([0, -2.5, 1e13, 3]) for _ in range(A)] for _ in range(S)]}
        if rng.random() < 0.5:
            doc["states"] = [f"s{i}" for i in range(S)]
        keys = list(doc)
        rng.shuffle(keys)
        text = list(json.dumps({k: doc[k] for k in keys}, indent=rng.choice([None, 1])))
        for _ in range(rng.randint(0, 3)):
            i = rng.randrange(len(text))
            if rng.random() < 0.5:
                del text[i]
            else:
                text.insert(i, rng.choice(alphabet))
        yield "".join(text)


def test_the_byte_parser_accepts_exactly_what_json_and_the_rules_accept(tmp_path: Path) -> None:
    # random edits of valid files (syntax breaks, wrong kinds, shapes, numbers): the parser
    # without Python lists agrees with json.loads plus the rules, and loads the same numbers
    path = tmp_path / "m.json"
    for text in _mutations(seed=3, count=500):
        path.write_text(text)
        expected = _reference(text)
        try:
            got = load_mdp(path)
        except ConfigError:
            assert expected is None, text
            continue
        assert expected is not None, text
        np.testing.assert_array_equal(got.P, expected[0])
        np.testing.assert_array_equal(got.R, expected[1])


# ----------------------------------------------------------------------------- the limits


def test_models_beyond_the_limits_are_refused_before_conversion(
    tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setattr(mdpfile, "MAX_ENTRIES", 7)
    with pytest.raises(ConfigError, match=r"at most 7 probabilities \(S x A x S\)") as info:
        load_mdp(write(tmp_path, valid_doc()))  # 2 x 2 x 2 = 8
    assert "2 x 2 x 2 = 8" in info.value.message()
    monkeypatch.setattr(mdpfile, "MAX_STATES", 1)
    with pytest.raises(ConfigError, match="at most 1 states"):
        load_mdp(write(tmp_path, valid_doc()))
    monkeypatch.setattr(mdpfile, "MAX_STATES", 2)
    monkeypatch.setattr(mdpfile, "MAX_ACTIONS", 1)
    with pytest.raises(ConfigError, match=r"at most 1 actions .*P\[0\] \(state 0 'home'\)"):
        load_mdp(write(tmp_path, valid_doc()))


def limit_model(path: Path, S: int = MAX_STATES, A: int = MAX_ENTRIES // MAX_STATES**2) -> Path:
    """A legal S x A x S model at the documented limits, written compactly: from each state,
    action a moves to state (s + a + 1) mod S w.p. 0.75 and stays w.p. 0.25."""
    with open(path, "wb") as handle:
        handle.write(b'{"description": "at the limits", "P": [')
        for s in range(S):
            rows = []
            for a in range(A):
                row = [b"0"] * S
                row[s] = b"0.25"
                row[(s + a + 1) % S] = b"0.75" if (s + a + 1) % S != s else b"1"
                rows.append(b"[" + b",".join(row) + b"]")
            handle.write(b"[" + b",".join(rows) + b"]" + (b"," if s < S - 1 else b""))
        rewards = b",".join(b"[" + b",".join([b"%d" % (s % 7)] * A) + b"]" for s in range(S))
        handle.write(b'], "R": [' + rewards + b"]}")
    return path


@pytest.mark.slow
def test_a_model_at_the_documented_limits_validates(tmp_path: Path) -> None:
    S, A = MAX_STATES, MAX_ENTRIES // MAX_STATES**2
    assert S * A * S <= MAX_ENTRIES
    assert A <= MAX_ACTIONS
    path = limit_model(tmp_path / "limit.json")
    assert path.stat().st_size <= MAX_FILE_BYTES
    start = time.monotonic()
    mdp = load_mdp(path)
    seconds = time.monotonic() - start
    assert mdp.P.shape == (S, A, S)
    assert mdp.R.shape == (S, A)
    assert mdp.P[3, 1, 3] == 0.25
    assert mdp.P[3, 1, 5] == 0.75
    assert mdp.P[3, 1].sum() == 1.0
    assert mdp.R[9, 0] == 2.0
    assert seconds < 30, seconds  # a few seconds normally; the bound of the documentation
