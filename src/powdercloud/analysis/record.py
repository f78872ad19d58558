"""Frozen records of measurements and their JSON form, read and written in one place.

A :class:`Record` is a frozen dataclass whose fields are numbers, text, arrays, other records, tuples
of records, optional records or plain JSON data (dicts of numbers and text).  :meth:`Record.to_dict`
gives its JSON-ready form (arrays as lists; NaN stays NaN, which :func:`json_ready` writes as
null) and :meth:`Record.from_dict` reads it back from the field types, so every record of the
analysis has one writer and one reader; the arrays that hold integers are named in ``INTS``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

__all__ = ["Record", "json_ready"]

R = TypeVar("R", bound="Record")


@dataclasses.dataclass(frozen=True)
class Record:
    """A frozen record with a JSON form (module docstring)."""

    INTS: ClassVar[tuple[str, ...]] = ()
    """The fields that are arrays of integers (the other arrays are of floats)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: arrays as lists, records as dicts, tuples of records as lists of dicts."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls: type[R], data: Mapping[str, Any]) -> R:
        """The record of a :meth:`to_dict` (nulls in float arrays read as NaN).

        Raises
        ------
        KeyError
            If a field is missing.
        """
        hints = _hints(cls)
        return cls(**{f.name: _read(hints[f.name], data[f.name], f.name in cls.INTS) for f in dataclasses.fields(cls)})


def _plain(value: Any) -> Any:
    if isinstance(value, Record):
        return value.to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):  # a plain frozen dataclass (the readings)
        return dataclasses.asdict(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """The resolved field types of a record class (once per class)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _read(hint: Any, value: Any, ints: bool) -> Any:
    """``value`` read as the type ``hint`` says."""
    if value is None:
        return None
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return _read(inner[0], value, ints) if len(inner) == 1 else value
    if isinstance(hint, type) and issubclass(hint, Record):
        return hint.from_dict(value)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return hint(**value)
    if hint is np.ndarray or origin is np.ndarray:
        if ints:
            return np.asarray(value, dtype=np.int64)
        return (
            np.asarray([np.nan if v is None else v for v in value], dtype=np.float64)
            if value and not isinstance(value[0], list)
            else (np.asarray(value, dtype=np.float64))
        )
    if origin is tuple:
        item = args[0] if args else Any
        return tuple(_read(item, v, ints) for v in value)
    if hint is float:
        return float("nan") if value is None else float(value)
    return value


def json_ready(obj: Any) -> Any:
    """JSON-safe copy: numpy to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj
