"""The observables table: one row per frame of what a run measures as it goes (``observables.csv``)."""

from __future__ import annotations

import csv
import hashlib
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .errors import RunFolderError
from .files import atomic_write

__all__ = ["OBSERVABLE_COLUMNS", "ObservablesWriter", "read_observables", "truncate_observables", "table_digest", "head_bytes"]

OBSERVABLE_COLUMNS = (
    "time_s",
    "step",
    "front_x_m",
    "front_speed_m_s",
    "front_speed_over_v_s",
    "max_overlap_a_p",
    "peak_overlap_a_p",
    "n_far",
    "steps",
    "stages_per_step",
    "dt_mean_s",
    "wall_s",
)
"""Columns of ``observables.csv``, one row per frame:

* ``time_s`` [s]; ``step``, the steps taken so far;
* ``front_x_m`` [m], the front position (:mod:`powdercloud.front`: largest x; with the slope as a
  wall, largest x of the first layer, particles with z - a_i < 0.5 a_p);
* ``front_speed_m_s`` [m/s], its difference to the previous frame (blank on the first), and
  ``front_speed_over_v_s`` over v_s (Eq. 5);
* ``max_overlap_a_p``, the largest overlap at the frame, and ``peak_overlap_a_p``, the largest at
  any evaluation since the previous frame [a_p];
* ``n_far``, far-field (O(N^2)) mobility evaluations so far, of every kind, in units of one product
  over all N particles (a product over a subset of M counts (M/N)^2);
* ``steps``, ``stages_per_step`` and ``dt_mean_s`` [s]: the steps since the previous frame, their
  mean number of stages (velocity evaluations) and their mean length;
* ``wall_s``, wall-clock seconds of computing so far."""

_INTEGER_COLUMNS = ("step", "steps")


def _fmt(x: float | int | None) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return repr(x) if isinstance(x, float) else str(x)


def table_digest(data: bytes) -> str:
    """SHA-256 of a table's bytes (its header and whole rows), as a checkpoint records it."""
    return hashlib.sha256(data).hexdigest()


def head_bytes(path: str | os.PathLike, n_rows: int) -> bytes | None:
    """The header and the first ``n_rows`` whole rows of a table as written, or None if it has fewer."""
    lines = Path(path).read_bytes().split(b"\n")
    if len(lines) - 2 < n_rows:  # the last piece is empty, or a torn row
        return None
    return b"\n".join(lines[: n_rows + 1]) + b"\n"


class ObservablesWriter:
    """Append rows to ``observables.csv`` (see :data:`OBSERVABLE_COLUMNS`), flushed per row, keeping
    the SHA-256 of what the file holds (:meth:`digest`) for the checkpoints."""

    def __init__(self, path: str | os.PathLike, mode: str = "x") -> None:
        self.path = Path(path)
        new = mode == "x" or not self.path.exists()
        self._hash = hashlib.sha256(b"" if new else self.path.read_bytes())
        self._fh = open(self.path, mode if mode == "x" else "a", newline="")
        if new:
            self._append(",".join(OBSERVABLE_COLUMNS) + "\n")

    def _append(self, text: str) -> None:
        self._fh.write(text)
        self._fh.flush()
        self._hash.update(text.encode())

    def write(self, row: Iterable[Any]) -> None:
        """Append one row, the values in the order of :data:`OBSERVABLE_COLUMNS` (None: blank)."""
        cells = [_fmt(x) for x in row]
        if len(cells) != len(OBSERVABLE_COLUMNS):
            raise ValueError(f"an observables row has {len(OBSERVABLE_COLUMNS)} columns, got {len(cells)}")
        self._append(",".join(cells) + "\n")

    def digest(self) -> str:
        """SHA-256 of the file's bytes so far (:func:`table_digest`)."""
        return self._hash.hexdigest()

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def read_observables(path: str | os.PathLike) -> list[dict[str, float | int | None]]:
    """Rows of ``observables.csv`` as dicts (blank cells are None).

    Raises
    ------
    ValueError
        If its header is not :data:`OBSERVABLE_COLUMNS` or a cell is not a number, naming the file.
    """
    rows = []
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is not None and tuple(reader.fieldnames) != OBSERVABLE_COLUMNS:
            raise ValueError(f"{path} is not a run's table: its header is {','.join(reader.fieldnames)[:120]!r}")
        for i, rec in enumerate(reader):
            row: dict[str, float | int | None] = {}
            for key, value in rec.items():
                try:
                    if value in ("", None):
                        row[key] = None
                    elif key in _INTEGER_COLUMNS:
                        row[key] = int(value)
                    else:
                        row[key] = float(value)
                except (TypeError, ValueError):
                    raise ValueError(f"{path} has a row that is not numbers (row {i}, {key} = {value!r})") from None
            rows.append(row)
    return rows


def truncate_observables(path: str | os.PathLike, n_rows: int) -> None:
    """Keep the header and the first ``n_rows`` complete rows of ``observables.csv`` (atomically)."""
    path = Path(path)
    lines = path.read_bytes().split(b"\n")
    complete = lines[1:-1]  # the last piece is empty, or a torn row without its newline: dropped
    if len(complete) < n_rows:
        raise RunFolderError(f"{path} has {len(complete)} rows, fewer than the {n_rows} checkpointed")
    atomic_write(path, b"\n".join([lines[0], *complete[:n_rows]]) + b"\n")
