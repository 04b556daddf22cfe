"""Records: columns from the fields, one CSV writer, and the typed JSON round trip."""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from orlcli.output.writers import csv_text
from orlcli.records import (
    UNRECORDED,
    Table,
    columns_of,
    fields_of,
    from_json,
    row_of,
    to_json,
)


class Colour(enum.StrEnum):
    RED = "red"


@dataclass(frozen=True)
class Inner:
    a: int
    b: float | None


@dataclass(frozen=True)
class Outer:
    name: str
    flag: bool
    colour: Colour
    pairs: tuple[tuple[int, float], ...]
    fixed: tuple[int, str]
    inner: Inner
    counts: dict[str, int]
    maybe: int | None
    values: np.ndarray


def _outer() -> Outer:
    return Outer(
        "x",
        True,
        Colour.RED,
        ((1, 0.5), (2, 1e-300)),
        (3, "s"),
        Inner(4, None),
        {"k": 5},
        None,
        np.array([0.1, 0.2]),
    )


def test_columns_and_rows_follow_the_fields() -> None:
    assert columns_of(Inner) == ("a", "b")
    assert row_of(Inner(1, 2.0)) == (1, 2.0)
    table = Table("t.csv", Inner, [Inner(1, 0.1), Inner(2, None)])
    assert csv_text(table) == "a,b\n1,0.1\n2,\n"


@dataclass(frozen=True)
class Wider(Inner):
    c: str


def test_fields_of_takes_a_shared_record_types_fields_in_order() -> None:
    assert fields_of(Wider(1, None, "x"), Inner) == {"a": 1, "b": None}
    assert columns_of(Wider) == ("a", "b", "c")
    assert Wider(**fields_of(Inner(2, 0.5), Inner), c="y") == Wider(2, 0.5, "y")


def test_an_empty_table_still_has_its_header() -> None:
    assert csv_text(Table("t.csv", Inner, [])) == "a,b\n"


def test_json_round_trip_through_text_is_exact() -> None:
    value = _outer()
    back = from_json(Outer, json.loads(json.dumps(to_json(value))))
    assert back.pairs == value.pairs
    assert back.fixed == value.fixed
    assert back.inner == value.inner
    assert back.colour is Colour.RED
    assert back.counts == {"k": 5}
    assert back.maybe is None
    assert np.array_equal(back.values, value.values)
    assert isinstance(back.pairs[0][0], int)
    assert isinstance(back.pairs[0][1], float)


def test_non_finite_floats_become_null_and_nan() -> None:
    assert to_json(math.inf) is None
    assert math.isnan(from_json(float, None))


@pytest.mark.parametrize(
    ("hint", "data"),
    [(int, 1.5), (int, True), (bool, 1), (str, 3), (tuple[int, int], [1]), (Inner, [1, 2])],
)
def test_a_value_that_does_not_fit_is_refused(hint, data) -> None:
    with pytest.raises((TypeError, ValueError)):
        from_json(hint, data)


def test_a_record_missing_a_field_is_refused() -> None:
    with pytest.raises(KeyError):
        from_json(Inner, {"a": 1})


def test_an_unrecorded_field_stays_out_of_the_json() -> None:
    @dataclass(frozen=True)
    class Named:
        name: str
        content: np.ndarray | None = field(default=None, compare=False, metadata=UNRECORDED)

    record = Named("m.json", np.zeros(3))
    assert to_json(record) == {"name": "m.json"}
    assert from_json(Named, {"name": "m.json"}) == Named("m.json")
