"""An ensemble's manifest, ``ensemble.json``, as one record with one reader and one writer.

It says which ensemble the folder holds (its specification and members), how many slots ran it,
the members left to other machines, the sessions so far and the errors of the last one.  Every
other module of the ensemble takes the :class:`EnsembleRecord`; nothing reads the file by key.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..inputs import InputError, read_input
from ..runs import RunError
from ..runs.files import atomic_write
from .spec import Member

__all__ = ["ENSEMBLE_MANIFEST", "ENSEMBLE_FORMAT", "EnsembleRecord", "read_ensemble", "write_ensemble"]

ENSEMBLE_MANIFEST = "ensemble.json"
"""The ensemble's own manifest in its folder: its spec, its members, the slots and the environment."""
ENSEMBLE_FORMAT = "powdercloud-ensemble"


@dataclass(frozen=True)
class EnsembleRecord:
    """What ``ensemble.json`` holds.

    Attributes
    ----------
    spec : dict
        The specification (:meth:`~.spec.EnsembleSpec.to_dict`; files written before the executor was
        a choice read as ``executor = "dask"``).
    members : tuple of Member
    slots : int
        The concurrent runs (workers, or slots of a batch).
    created : str
        When the folder was begun (ISO 8601).
    environment : dict
        The environment of the last session (:class:`~powdercloud.runs.Environment` as a dict).
    skipped : tuple of str
        Members left to others (their summaries made elsewhere).
    sessions : int
        Sessions so far.
    errors : dict
        Member key to the message of its error in the last session.
    updated : str or None
        When the errors were recorded.
    """

    spec: dict[str, Any]
    members: tuple[Member, ...]
    slots: int
    created: str
    environment: dict[str, Any]
    skipped: tuple[str, ...] = ()
    sessions: int = 1
    errors: dict[str, str] = field(default_factory=dict)
    updated: str | None = None

    VERSION = 1

    @property
    def name(self) -> str:
        return str(self.spec.get("name", ""))

    @property
    def executor(self) -> str:
        return str(self.spec.get("executor", "dask"))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": ENSEMBLE_FORMAT,
            "format_version": self.VERSION,
            "created": self.created,
            "spec": self.spec,
            "members": [m.to_dict() for m in self.members],
            "slots": self.slots,
            "skipped": list(self.skipped),
            "environment": self.environment,
            "sessions": self.sessions,
        }
        if self.errors or self.updated:
            out.update(errors=dict(self.errors), updated=self.updated)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = ENSEMBLE_MANIFEST) -> EnsembleRecord:
        """The record of a file's contents.

        Raises
        ------
        RunError
            If it is not a powdercloud ensemble manifest, naming ``source`` and the field.
        """
        if not isinstance(data, Mapping) or data.get("format") != ENSEMBLE_FORMAT:
            raise RunError(f"{source} is not a powdercloud ensemble manifest; give the --out folder of powdercloud ensemble")
        try:
            return cls(
                spec={"executor": "dask", **dict(data["spec"])},
                members=tuple(Member.from_dict(m) for m in data["members"]),
                slots=int(data.get("slots", 1)),
                created=str(data.get("created", "")),
                environment=dict(data.get("environment", {})),
                skipped=tuple(str(k) for k in data.get("skipped", ())),
                sessions=int(data.get("sessions", 1)),
                errors={str(k): str(v) for k, v in dict(data.get("errors", {})).items()},
                updated=data.get("updated"),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise RunError(
                f"{source} is a damaged ensemble manifest ({type(exc).__name__}: {exc}); write it again with powdercloud ensemble"
            ) from None

    def with_errors(self, errors: Mapping[str, str], when: str) -> EnsembleRecord:
        """This record with a session's errors."""
        return dataclasses.replace(self, errors=dict(errors), updated=when)


def read_ensemble(path: str | os.PathLike) -> EnsembleRecord:
    """The ensemble manifest of a folder.

    Raises
    ------
    RunError
        If the folder holds no ensemble manifest, or one that cannot be read, naming the file.
    """
    p = Path(path) / ENSEMBLE_MANIFEST
    try:
        data = json.loads(read_input(p, "ensemble manifest").decode("utf-8"))
    except FileNotFoundError:
        raise RunError(f"{path} is not an ensemble folder (no {ENSEMBLE_MANIFEST}); give the --out folder of powdercloud ensemble") from None
    except InputError as exc:
        raise RunError(str(exc)) from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise RunError(f"{p} is not a readable ensemble manifest ({exc}); give the --out folder of powdercloud ensemble") from None
    return EnsembleRecord.from_dict(data, str(p))


def write_ensemble(root: str | os.PathLike, record: EnsembleRecord) -> None:
    """Write ``ensemble.json`` into ``root`` atomically."""
    atomic_write(Path(root) / ENSEMBLE_MANIFEST, (json.dumps(record.to_dict(), indent=1) + "\n").encode())
