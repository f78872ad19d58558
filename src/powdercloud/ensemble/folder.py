"""An ensemble's folder, whichever executor runs it: its manifest (``ensemble.json``), the members a
session brings to their end, and the errors it met.  The members' run folders are ordinary run
folders (:mod:`powdercloud.runs`); how an ensemble stands is read by :mod:`.status`."""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Mapping
from pathlib import Path

from ..runs import RunFolderError
from ..runs.files import atomic_write
from ..runs.manifest import environment, now
from .spec import EnsembleSpec, Member
from .status import ENSEMBLE_FORMAT, ENSEMBLE_MANIFEST, ensemble_status

__all__ = ["prepare_folder", "members_to_do", "record_errors"]


def prepare_folder(spec: EnsembleSpec, out_dir: str | os.PathLike, slots: int, skipped: Collection[str] = ()) -> list[Member]:
    """Write the ensemble manifest into ``out_dir`` (or check that the one there is this ensemble's).

    ``skipped`` lists the members this session leaves alone as done elsewhere; without a folder here
    they show as ``skipped``, not ``pending`` (:func:`~powdercloud.ensemble.status.ensemble_status`).

    Raises
    ------
    RunFolderError
        If the folder holds a different ensemble, or this one run by another executor (its members
        go on as they began).
    """
    root = Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    members = spec.members()
    path = root / ENSEMBLE_MANIFEST
    record = {
        "format": ENSEMBLE_FORMAT,
        "format_version": 1,
        "created": now(),
        "spec": spec.to_dict(),
        "members": [m.to_dict() for m in members],
        "slots": slots,
        "skipped": sorted(skipped),
        "environment": environment().model_dump(),
    }
    if path.exists():
        old = json.loads(path.read_text())
        old_spec = {"executor": "dask", **old.get("spec", {})}  # written before there was a choice
        if old.get("members") != record["members"] or {**old_spec, "executor": spec.executor} != record["spec"]:
            raise RunFolderError(
                f"{root} holds another ensemble ({old_spec.get('name')!r}, {len(old.get('members', []))} runs); "
                "give a new --out folder, or the same specification to continue it"
            )
        if old_spec["executor"] != spec.executor:
            raise RunFolderError(
                f"{root} holds this ensemble run with executor {old_spec['executor']!r}; continue it with --executor "
                f"{old_spec['executor']} (its members go on as they began), or give a new --out folder"
            )
        record["created"] = old.get("created", record["created"])
        record["sessions"] = int(old.get("sessions", 1)) + 1
    atomic_write(path, (json.dumps(record, indent=1) + "\n").encode())
    return members


def members_to_do(spec: EnsembleSpec, out_dir: str | os.PathLike, slots: int, only: Collection[str] | None) -> list[Member]:
    """Prepare the folder (:func:`prepare_folder`) and return the members this session brings to their
    end: those in ``only``, finished or not, in the order ``only`` gives them (the order they are
    submitted in), else every member not finished, in member order.

    Raises
    ------
    ValueError
        If ``only`` names a member the ensemble does not have.
    RunFolderError
        As for :func:`prepare_folder`.
    """
    keys = {m.key for m in spec.members()}
    chosen = None if only is None else set(only)
    if chosen is not None and chosen - keys:
        raise ValueError(f"not members of ensemble {spec.name!r}: {', '.join(sorted(chosen - keys))}")
    members = prepare_folder(spec, out_dir, slots, skipped=() if chosen is None else keys - chosen)
    if only is not None:
        by_key = {m.key: m for m in members}
        return [by_key[k] for k in dict.fromkeys(only)]
    return [s.member for s in ensemble_status(out_dir).members if s.state != "finished"]


def record_errors(root: Path, errors: Mapping[str, str]) -> None:
    """Record the session's errors (member key -> message) in the ensemble manifest."""
    path = root / ENSEMBLE_MANIFEST
    data = json.loads(path.read_text())
    data["errors"] = dict(errors)
    data["updated"] = now()
    atomic_write(path, (json.dumps(data, indent=1) + "\n").encode())
