"""JSON MDP files: a valid file loads exactly; each violation names the state and action."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from orlcli.errors import ConfigError
from orlcli.mdp.mdpfile import load_mdp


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
    assert info.value.field == "mdp" and message.startswith("--mdp accepts ")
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
    assert message.startswith("--mdp accepts ") and "nesting too deep" in message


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
