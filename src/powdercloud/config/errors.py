"""Errors of a run configuration, on one line: what is wrong, the value, and what is allowed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import annotated_types
from pydantic import BaseModel, ValidationError

__all__ = ["ConfigError", "describe_errors", "bounds"]


class ConfigError(ValueError):
    """A run configuration is invalid; the message says what and how to fix it, on one line."""


def bounds(model: type[BaseModel], name: str) -> str | None:
    """The allowed range of a numeric field, e.g. ``(0, 90)`` or ``>= 1``, from its constraints."""
    field = model.model_fields.get(name)
    if field is None:
        return None
    lo: Any = None
    hi: Any = None
    lo_open = hi_open = False
    for m in field.metadata:
        if isinstance(m, annotated_types.Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, annotated_types.Ge):
            lo, lo_open = m.ge, False
        elif isinstance(m, annotated_types.Lt):
            hi, hi_open = m.lt, True
        elif isinstance(m, annotated_types.Le):
            hi, hi_open = m.le, False
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi}"
    return None


def _unit(model: type[BaseModel], name: str) -> str:
    field = model.model_fields.get(name)
    desc = (field.description or "") if field else ""
    if "[" in desc and "]" in desc:
        return " " + desc[desc.index("[") : desc.index("]") + 1]
    return ""


def describe_errors(
    exc: ValidationError, tables: Mapping[str, type[BaseModel]], root: type[BaseModel], labels: Mapping[str, str] | None = None
) -> str:
    """One line naming each bad field, its value and the allowed range.

    Parameters
    ----------
    exc : ValidationError
    tables : mapping
        Table name (``"physics"``) to its model, for the ranges and units of its fields.
    root : model
        The model of the whole configuration (its tables are the allowed top-level fields).
    labels : mapping, optional
        Dotted field name (``"physics.a_p_mm"``) to the name the user typed (``"--a-p-mm"``).
    """
    labels = labels or {}
    parts = []
    for err in exc.errors():
        loc = tuple(str(x) for x in err["loc"])
        dotted = ".".join(loc)
        label = labels.get(dotted, dotted or "config")
        table = tables.get(loc[0]) if len(loc) == 2 else None
        if err["type"] == "extra_forbidden":
            parent = table if table is not None else (root if len(loc) == 1 else None)
            allowed = f" (allowed: {', '.join(parent.model_fields)})" if parent is not None else ""
            parts.append(f"unknown field {label!r}{allowed}")
            continue
        msg = err["msg"].removeprefix("Value error, ").replace("Input should be", "must be")
        msg = msg[:1].lower() + msg[1:]
        if table is not None and loc[1] in table.model_fields:
            rng = bounds(table, loc[1])
            extra = f" (allowed range: {rng}{_unit(table, loc[1])})" if rng else ""
            if err["type"] == "missing":
                parts.append(f"{label} is missing")
            else:
                parts.append(f"{label} = {err.get('input')!r}: {msg}{extra}")
        else:
            parts.append(f"{label}: {msg}")
    return "; ".join(parts)
