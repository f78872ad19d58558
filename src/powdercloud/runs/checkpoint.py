"""Checkpoints: a run's state at a frame, checksummed, so that a damaged file is never used.

Layout: the line ``POWDERCLOUD-CHECKPOINT 1``, a JSON line ``{"sha256": ..., "bytes": ...}``, then the
payload, an ``.npz`` archive of the state (arrays as entries, scalars in a JSON entry).  A run keeps
two, the newest and the one before it (:func:`latest_checkpoint` falls back to it).
"""

from __future__ import annotations

import hashlib
import io as _io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import CheckpointError
from .files import CHECKPOINT, CHECKPOINT_PREV, atomic_write

__all__ = ["write_checkpoint", "read_checkpoint", "latest_checkpoint", "CheckpointError"]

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


def write_checkpoint(path: str | os.PathLike, state: dict[str, Any], keep_previous: str | os.PathLike | None = None) -> None:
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
    """
    payload = _pack_state(state)
    header = json.dumps({"sha256": hashlib.sha256(payload).hexdigest(), "bytes": len(payload)}).encode() + b"\n"
    data = _CKPT_MAGIC + header + payload
    atomic_write(path, data, keep_previous)


def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read and verify a checkpoint written by :func:`write_checkpoint`.

    Raises
    ------
    CheckpointError
        If the file is missing, truncated, or its checksum does not match (it is never used then).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"no checkpoint {path}") from None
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
        return _unpack_state(payload)
    except Exception as exc:  # checksum fine but content unusable: written by something else
        raise CheckpointError(f"checkpoint {path} is unreadable ({exc})") from None


def latest_checkpoint(run_dir: str | os.PathLike) -> tuple[dict[str, Any] | None, Path | None, list[str]]:
    """The newest intact checkpoint of a run folder.

    Returns
    -------
    state : dict or None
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
