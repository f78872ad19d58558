"""Checkpoints: a run's state at a frame, checksummed, so that a damaged file is never used.

Layout: the line ``POWDERCLOUD-CHECKPOINT 1``, a JSON line ``{"sha256": ..., "bytes": ...}``, then the
payload, an ``.npz`` archive of the state (arrays as entries, scalars in a JSON entry).  A run keeps
two, the newest and the one before it (:func:`latest_checkpoint` falls back to it).

What a checkpoint holds is one record, :class:`RunCheckpoint` (whose run, where the recorder stood,
the radii, the engine's state), read from the payload in one place that checks every field's type and
shape (:meth:`RunCheckpoint.from_payload`); whether it agrees with the rest of its folder is
:mod:`~powdercloud.runs.integrity`'s to say.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io as _io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..inputs import InputError, read_input
from .errors import CheckpointError
from .files import CHECKPOINT, CHECKPOINT_PREV, atomic_write

__all__ = ["Progress", "RunCheckpoint", "write_checkpoint", "read_checkpoint", "latest_checkpoint", "CheckpointError"]


@dataclass(frozen=True)
class Progress:
    """Where a run's recorder stands after a frame (what a checkpoint holds of it).

    Attributes
    ----------
    frames : int
        Frames written (the last one is frame ``frames - 1``).
    wall_s : float
        Wall-clock seconds of computing so far.
    front_x : float
        The last frame's front position [a_p].
    front_time : float
        The last frame's time [mu a_p / k_n].
    steps, stages : int
        The integrator's counters at that frame.
    """

    frames: int = 0
    wall_s: float = 0.0
    front_x: float = math.nan
    front_time: float = math.nan
    steps: int = 0
    stages: int = 0


@dataclass(frozen=True)
class RunCheckpoint:
    """A run's state at a frame.

    Attributes
    ----------
    run_id : str
        The run it belongs to (the manifest's ``run_id``).
    progress : Progress
        Where the recorder stood.
    radii : ndarray, shape (N,)
        [a_p]
    simulation : dict
        The engine's state (:meth:`powdercloud.simulation.Simulation.state`, or a batched replica's):
        ``positions`` (N, D) [a_p], ``time`` [mu a_p / k_n], ``step``, and what the engine keeps besides.
    written : str
        When (ISO 8601).
    table_sha256 : str or None
        SHA-256 of the table's header and its first ``progress.frames`` rows when it was written
        (None in checkpoints written before it was recorded).
    threads : int or None
        The numba thread count the state was computed with (the far-field sums depend on it in the
        last bits; a continuation uses it); None in checkpoints written before it was recorded.
    sha256 : str
        SHA-256 of the file's payload (set by :func:`read_checkpoint`; what the manifest's status
        records of its newest checkpoint).
    """

    run_id: str
    progress: Progress
    radii: NDArray[np.float64]
    simulation: dict[str, Any]
    written: str = ""
    table_sha256: str | None = None
    threads: int | None = None
    sha256: str = ""

    @property
    def positions(self) -> NDArray[np.float64]:
        """The particles' centres at the frame [a_p]."""
        return self.simulation["positions"]

    @property
    def time(self) -> float:
        """The frame's time [mu a_p / k_n]."""
        return float(self.simulation["time"])

    @property
    def step(self) -> int:
        """The integrator's steps up to the frame."""
        return int(self.simulation["step"])

    def payload(self) -> dict[str, Any]:
        """The flat dict written into the file (the layout of every checkpoint so far)."""
        p = self.progress
        return {
            "run_id": self.run_id,
            "frames": p.frames,
            "wall_s": p.wall_s,
            "front_x": p.front_x,
            "front_time": p.front_time,
            "progress_steps": p.steps,
            "progress_stages": p.stages,
            "radii": np.ascontiguousarray(self.radii, dtype=np.float64),
            "written": self.written,
            **({} if self.table_sha256 is None else {"table_sha256": self.table_sha256}),
            **({} if self.threads is None else {"numba_threads": self.threads}),
            **self.simulation,
        }

    @classmethod
    def from_payload(cls, data: dict[str, Any], path: Path) -> RunCheckpoint:
        """The record of a payload, every field checked for its type, its range and its shape.

        Raises
        ------
        CheckpointError
            Naming the file and the field that is wrong.
        """

        def bad(what: str) -> CheckpointError:
            return CheckpointError(f"checkpoint {path} is not a powdercloud checkpoint: {what}")

        def number(key: str, kind: type, low: float | None = 0.0, finite: bool = True) -> Any:
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and not isinstance(value, int)):
                raise bad(f"{key} = {value!r} is not {'an integer' if kind is int else 'a number'}")
            if (finite and not math.isfinite(value)) or (low is not None and value < low):
                raise bad(f"{key} = {value!r} is out of range")
            return kind(value)

        run_id = data.get("run_id")
        if not isinstance(run_id, str) or not run_id:
            raise bad("it names no run")
        progress = Progress(
            number("frames", int, 1),
            number("wall_s", float),
            number("front_x", float, None, finite=False),
            number("front_time", float, None, finite=False),
            number("progress_steps", int),
            number("progress_stages", int),
        )
        radii, positions = data.get("radii"), data.get("positions")
        if not (isinstance(radii, np.ndarray) and radii.ndim == 1 and radii.dtype.kind == "f" and len(radii) > 0):
            raise bad("its radii are not an array of N numbers")
        if not (np.isfinite(radii).all() and (radii > 0).all()):
            raise bad("a radius is not positive")
        if not (isinstance(positions, np.ndarray) and positions.dtype.kind == "f" and positions.shape[:1] == radii.shape and positions.ndim == 2):
            raise bad(f"its positions (shape {getattr(positions, 'shape', None)}) are not N = {len(radii)} points")
        if positions.shape[1] not in (2, 3) or not np.isfinite(positions).all():
            raise bad("a position is not finite, or not in 2 or 3 dimensions")
        number("time", float)
        number("step", int)
        table = data.get("table_sha256")
        if table is not None and not (isinstance(table, str) and len(table) == 64):
            raise bad(f"table_sha256 = {table!r} is not a SHA-256")
        threads = number("numba_threads", int, 1) if "numba_threads" in data else None
        simulation = {k: v for k, v in data.items() if k not in _RECORD_KEYS}
        return cls(run_id, progress, radii, simulation, str(data.get("written", "")), table, threads)


_RECORD_KEYS = frozenset(
    ("run_id", "frames", "wall_s", "front_x", "front_time", "progress_steps", "progress_stages", "radii", "written", "table_sha256", "numba_threads")
)
"""The payload's entries that are the record's own; the others are the engine's state."""

_CKPT_MAGIC = b"POWDERCLOUD-CHECKPOINT 1\n"


def _pack_state(state: dict[str, Any]) -> bytes:
    """npz bytes of a dict of arrays and scalars (scalars go to a JSON ``meta`` entry)."""
    arrays: dict[str, NDArray] = {}
    meta: dict[str, Any] = {}

    def put(prefix: str, d: dict[str, Any], into: dict[str, Any]) -> None:
        for key, value in d.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                into[key] = {}
                put(f"{name}/", value, into[key])
            elif isinstance(value, np.ndarray):
                arrays[name] = value
                into[key] = {"__array__": name}
            elif isinstance(value, np.generic):
                into[key] = value.item()
            elif value is None or isinstance(value, (bool, int, float, str)):
                into[key] = value
            else:
                raise TypeError(f"cannot checkpoint {name} of type {type(value).__name__}")

    put("", state, meta)
    buf = _io.BytesIO()
    np.savez(buf, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)  # type: ignore[arg-type]  # numpy's stub
    return buf.getvalue()


def _unpack_state(payload: bytes) -> dict[str, Any]:
    with np.load(_io.BytesIO(payload), allow_pickle=False) as npz:
        meta = json.loads(npz["__meta__"].tobytes().decode())
        arrays = {k: npz[k] for k in npz.files if k != "__meta__"}

    def get(d: dict[str, Any]) -> dict[str, Any]:
        out = {}
        for key, value in d.items():
            if isinstance(value, dict) and set(value) == {"__array__"}:
                out[key] = arrays[value["__array__"]]
            elif isinstance(value, dict):
                out[key] = get(value)
            else:
                out[key] = value
        return out

    return get(meta)


def write_checkpoint(path: str | os.PathLike, state: dict[str, Any], keep_previous: str | os.PathLike | None = None) -> str:
    """Write a checkpoint atomically, with a SHA-256 checksum of its payload.

    Layout: the line ``POWDERCLOUD-CHECKPOINT 1``, a JSON line ``{"sha256": ..., "bytes": ...}``, then
    the payload, an ``.npz`` archive of ``state`` (arrays as entries, scalars in a JSON entry).

    Parameters
    ----------
    path : path
    state : dict
        Arrays, numbers, strings, None and nested dicts of them.
    keep_previous : path, optional
        Move the existing checkpoint there first (so one intact checkpoint always remains).

    Returns
    -------
    str
        The SHA-256 of the payload (what the manifest's status records).
    """
    payload = _pack_state(state)
    digest = hashlib.sha256(payload).hexdigest()
    header = json.dumps({"sha256": digest, "bytes": len(payload)}).encode() + b"\n"
    data = _CKPT_MAGIC + header + payload
    atomic_write(path, data, keep_previous)
    return digest


def read_payload(path: str | os.PathLike) -> dict[str, Any]:
    """Read and verify the payload of a checkpoint written by :func:`write_checkpoint` (:func:`_verified`)."""
    return _verified(path)[0]


def _verified(path: str | os.PathLike) -> tuple[dict[str, Any], str]:
    """The payload of a checkpoint and its SHA-256, verified.

    Only a regular file is read (a symlink, a FIFO or a device is refused without opening it).

    Raises
    ------
    CheckpointError
        If the file is missing, not a regular file, truncated, or its checksum does not match (it is
        never used then).
    """
    path = Path(path)
    if path.is_symlink():
        raise CheckpointError(f"checkpoint {path} is a symbolic link; it is not read (a run folder's files must be its own)")
    try:
        data = read_input(path, "checkpoint", limit=None)
    except FileNotFoundError:
        raise CheckpointError(f"no checkpoint {path}") from None
    except InputError as exc:
        raise CheckpointError(str(exc)) from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror or exc}") from None
    if not data.startswith(_CKPT_MAGIC):
        raise CheckpointError(f"checkpoint {path} is damaged: it does not start with the checkpoint header")
    rest = data[len(_CKPT_MAGIC) :]
    line, sep, payload = rest.partition(b"\n")
    try:
        header = json.loads(line)
        expected, size = str(header["sha256"]), int(header["bytes"])
    except (ValueError, KeyError, TypeError):
        raise CheckpointError(f"checkpoint {path} is damaged: unreadable checksum line") from None
    if not sep or len(payload) != size:
        raise CheckpointError(f"checkpoint {path} is damaged: {len(payload)} payload bytes, expected {size}")
    if hashlib.sha256(payload).hexdigest() != expected:
        raise CheckpointError(f"checkpoint {path} is damaged: SHA-256 checksum mismatch")
    try:
        return _unpack_state(payload), expected
    except Exception as exc:  # checksum fine but content unusable: written by something else
        raise CheckpointError(f"checkpoint {path} is unreadable ({exc})") from None


def read_checkpoint(path: str | os.PathLike) -> RunCheckpoint:
    """Read, verify and check a run's checkpoint (:func:`read_payload`, :meth:`RunCheckpoint.from_payload`).

    Raises
    ------
    CheckpointError
        If it is damaged, or not a run's checkpoint.
    """
    payload, digest = _verified(path)
    return dataclasses.replace(RunCheckpoint.from_payload(payload, Path(path)), sha256=digest)


def latest_checkpoint(run_dir: str | os.PathLike) -> tuple[RunCheckpoint | None, Path | None, list[str]]:
    """The newest intact checkpoint of a run folder.

    Returns
    -------
    checkpoint : RunCheckpoint or None
        None if there is no intact checkpoint.
    path : Path or None
        The file it came from.
    problems : list of str
        One line per checkpoint file that exists but is damaged (each is reported, never used).
    """
    run_dir = Path(run_dir)
    problems: list[str] = []
    for name in (CHECKPOINT, CHECKPOINT_PREV):
        p = run_dir / name
        if not p.exists():
            continue
        try:
            return read_checkpoint(p), p, problems
        except CheckpointError as exc:
            problems.append(str(exc))
    return None, None, problems
