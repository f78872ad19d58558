"""An ensemble's folder, whichever executor runs it: its manifest (``ensemble.json``), the members a
session brings to their end, and the errors it met.  The members' run folders are ordinary run
folders (:mod:`powdercloud.runs`); how an ensemble stands is read by :mod:`.status`."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Collection, Mapping
from pathlib import Path

from ..runs import RunFolderError
from ..runs.manifest import environment, now
from .record import ENSEMBLE_MANIFEST, EnsembleRecord, read_ensemble, write_ensemble
from .spec import EnsembleSpec, Member
from .status import ensemble_status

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
    record = EnsembleRecord(spec.to_dict(), tuple(members), slots, now(), environment().model_dump(), tuple(sorted(skipped)))
    if (root / ENSEMBLE_MANIFEST).exists():
        old = read_ensemble(root)
        if old.members != record.members or {**old.spec, "executor": spec.executor} != record.spec:
            raise RunFolderError(
                f"{root} holds another ensemble ({old.name!r}, {len(old.members)} runs); "
                "give a new --out folder, or the same specification to continue it"
            )
        if old.executor != spec.executor:
            raise RunFolderError(
                f"{root} holds this ensemble run with executor {old.executor!r}; continue it with --executor "
                f"{old.executor} (its members go on as they began), or give a new --out folder"
            )
        record = dataclasses.replace(record, created=old.created or record.created, sessions=old.sessions + 1)
    write_ensemble(root, record)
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
    write_ensemble(root, read_ensemble(root).with_errors(errors, now()))
