"""Named records and the tables they make: columns declared once, one JSON round trip.

A record is a frozen dataclass. Its fields are its columns, in order, so a CSV
layout is declared exactly once, beside the type (``columns_of``, ``row_of``). A
``Table`` names a file and holds records of one type; results hand their tables
to the one CSV writer (``orlcli.output.writers``), and a library user gets the
same rows without the CLI (``Table.header``, ``Table.rows``).

``to_json`` and ``from_json`` convert any record to plain JSON values and back,
guided by the field type hints (ints, floats, bools, strings, None, enums,
tuples, lists, dicts and nested records), so a trial log needs no hand-written
parser per record type.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import PurePath
from typing import Any, TypeVar

R = TypeVar("R")


def columns_of(record_type: type) -> tuple[str, ...]:
    """The column names of a record type: its dataclass fields, in order."""
    return tuple(f.name for f in dataclasses.fields(record_type))


def row_of(record: Any) -> tuple[Any, ...]:
    """One record's cells, in column order (nested values are kept as they are)."""
    return tuple(getattr(record, f.name) for f in dataclasses.fields(record))


def fields_of(value: Any, record_type: type) -> dict[str, Any]:
    """The values ``value`` has for the fields of ``record_type``, by name, in column order.

    For a record built from another that shares some of its fields (a trial's result
    from its spec, a row from its setting): ``record_type`` declares those fields once.
    """
    return {f.name: getattr(value, f.name) for f in dataclasses.fields(record_type)}


@dataclass(frozen=True)
class Table:
    """The records of one CSV file: ``file`` (relative path), their type, the records."""

    file: str
    record_type: type
    records: Sequence[Any]

    @property
    def header(self) -> tuple[str, ...]:
        return columns_of(self.record_type)

    def rows(self) -> Iterator[tuple[Any, ...]]:
        return (row_of(r) for r in self.records)


# ----------------------------------------------------------------------------- JSON

#: ``field(metadata=UNRECORDED)`` keeps a field out of ``to_json`` (and so out of
#: summary.json and the trial log): for a value another field already names, such as the
#: model read from the file whose path is recorded.
UNRECORDED = types.MappingProxyType({"recorded": False})


def _recorded(record: Any) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(record) if f.metadata.get("recorded", True)]


def to_json(value: Any, *, resolved: bool = False) -> Any:
    """Plain JSON values of a record (fields by name), enum, path, tuple, dict or numpy value.

    Non-finite floats become None, which ``from_json`` turns back into NaN only when
    the field is a plain float (so use ``float | None`` where None means "undefined").
    A field marked ``UNRECORDED`` is left out (and ``from_json`` leaves it at its default).
    With ``resolved`` (summary.json's ``config``), a record also gives the derived values
    its class lists in ``RESOLVED`` (defaults resolved from other fields), after its fields.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        names = [f.name for f in _recorded(value)]
        if resolved:
            names += getattr(value, "RESOLVED", ())
        return {name: to_json(getattr(value, name), resolved=resolved) for name in names}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, dict):
        return {str(k): to_json(v, resolved=resolved) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v, resolved=resolved) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return to_json(value.tolist(), resolved=resolved)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _nan_for_none(data: Any) -> Any:
    if isinstance(data, list):
        return [_nan_for_none(v) for v in data]
    return math.nan if data is None else data


@cache
def _hints(record_type: type) -> dict[str, Any]:
    return typing.get_type_hints(record_type)


def from_json(hint: Any, data: Any) -> Any:
    """The value of type ``hint`` (a record type or a type hint) that ``to_json`` gave ``data``.

    Raises ``TypeError`` or ``ValueError`` when ``data`` does not fit the hint, so a
    damaged log entry is detected rather than half-read.
    """
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return data
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return from_json(option, data)
            except (TypeError, ValueError, KeyError) as error:
                errors.append(error)
        raise TypeError(f"{data!r} fits none of {hint}") from (errors[0] if errors else None)
    if origin is tuple:
        if not isinstance(data, list):
            raise TypeError(f"expected a list for {hint}, got {type(data).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(from_json(args[0], v) for v in data)
        if len(args) != len(data):
            raise ValueError(f"expected {len(args)} items for {hint}, got {len(data)}")
        return tuple(from_json(a, v) for a, v in zip(args, data, strict=True))
    if origin is list:
        if not isinstance(data, list):
            raise TypeError(f"expected a list for {hint}")
        return [from_json(args[0] if args else Any, v) for v in data]
    if origin is dict:
        if not isinstance(data, dict):
            raise TypeError(f"expected an object for {hint}")
        key_type, value_type = args if args else (Any, Any)
        return {from_json(key_type, k): from_json(value_type, v) for k, v in data.items()}
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(data, dict):
            raise TypeError(f"expected an object for {hint.__name__}")
        hints = _hints(hint)
        values = {f.name: from_json(hints[f.name], data[f.name]) for f in _recorded(hint) if f.init}
        return hint(**values)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return hint(data)
    if hint is bool:
        if not isinstance(data, bool):
            raise TypeError(f"expected true or false, got {data!r}")
        return data
    if hint is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise TypeError(f"expected an integer, got {data!r}")
        return data
    if hint is float:
        if data is None:
            return math.nan
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            raise TypeError(f"expected a number, got {data!r}")
        return float(data)
    if hint is str:
        if not isinstance(data, str):
            raise TypeError(f"expected a string, got {data!r}")
        return data
    if getattr(hint, "__module__", None) == "numpy" and hint.__name__ == "ndarray":
        import numpy as np

        if not isinstance(data, list):
            raise TypeError(f"expected a list for an array, got {type(data).__name__}")
        return np.array(_nan_for_none(data))
    if hint is type(None):
        if data is not None:
            raise TypeError(f"expected null, got {data!r}")
        return None
    raise TypeError(f"no JSON conversion for {hint!r}")
