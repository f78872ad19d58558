"""A run folder opened for reading: its status, manifest, parameters, observables and trajectory.

    >>> run = open_run("runs/circle-5mm-seed0")
    >>> run.state, run.frames_written, run.observables()["front_speed_over_v_s"][-1]

Reading never changes the folder, and works while another process is writing it.
"""

from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import RunConfig
from ..params import PhysicalParams
from ..simulation import Trajectory
from .checkpoint import latest_checkpoint
from .errors import RunFolderError
from .files import OBSERVABLES, TRAJECTORY, RunLock
from .manifest import read_manifest
from .observables import read_observables
from .trajectory import gsd_frame_count, read_run

__all__ = ["Run", "open_run", "STATES"]

STATES = ("running", "interrupted", "failed", "finished")
"""The states a run can be in (:attr:`Run.state`)."""


class Run:
    """A run folder written by :func:`powdercloud.runs.start`.

    Parameters
    ----------
    path : path
        The run folder.

    Raises
    ------
    RunFolderError
        If it has no readable manifest.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise RunFolderError(f"{self.path}: no such folder; give a run folder written by powdercloud run")
        self.manifest: dict[str, Any] = read_manifest(self.path)
        """The manifest as read (:meth:`refresh` reads it again)."""

    def refresh(self) -> "Run":
        """Read the manifest again (the run may have moved on); returns self."""
        self.manifest = read_manifest(self.path)
        self.__dict__.pop("config", None)
        return self

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, state={self.state!r})"

    # ------------------------------------------------------------------ what it is

    @property
    def run_id(self) -> str:
        """The run's unique id (also in each of its checkpoints)."""
        return str(self.manifest["run_id"])

    @cached_property
    def config(self) -> RunConfig:
        """The resolved configuration it runs."""
        return RunConfig.model_validate(self.manifest["config"])

    @property
    def params(self) -> PhysicalParams:
        """Its physical parameters (SI)."""
        return self.config.physics.params()

    @property
    def setup(self) -> dict[str, Any]:
        """The initial state's record: name, plane, N, seed, replica, shape parameters, fingerprint."""
        return self.manifest["setup"]

    @property
    def resolved(self) -> dict[str, Any]:
        """Every resolved parameter, SI and dimensionless (``ResolvedRun.summary``)."""
        return self.manifest["resolved"]

    # ------------------------------------------------------------------ how it stands

    @property
    def status(self) -> dict[str, Any]:
        """The manifest's status record (state, pid, frames, time_s, wall_s, sessions, message)."""
        return dict(self.manifest.get("status", {}))

    @property
    def live(self) -> bool:
        """Whether a process holds the folder's lock now (is writing the run)."""
        if not os.access(self.path, os.W_OK):
            return False
        return RunLock(self.path).held_elsewhere()

    @property
    def state(self) -> str:
        """``finished``, ``failed``, ``interrupted`` or ``running`` (:data:`STATES`); a run whose manifest
        says running but whose process is gone (killed) is ``interrupted``."""
        state = self.status.get("state", "interrupted")
        if state == "running" and not self.live:
            return "interrupted"
        return state

    @property
    def message(self) -> str | None:
        """Why the run stopped, for interrupted and failed runs."""
        return self.status.get("message")

    @property
    def frames_expected(self) -> int:
        """Frames of the whole run (t = 0 included)."""
        return int(self.resolved["n_frames"])

    @property
    def frames_written(self) -> int:
        """Frames in its trajectory file now (every ``run.trajectory_every``-th of the run's, and the last)."""
        return gsd_frame_count(self.path / TRAJECTORY)

    def checkpoint(self) -> tuple[dict[str, Any] | None, Path | None, list[str]]:
        """The newest intact checkpoint, its file, and a line per damaged checkpoint file."""
        return latest_checkpoint(self.path)

    # ------------------------------------------------------------------ what it wrote

    def observables(self) -> dict[str, NDArray[np.float64]]:
        """The observables table as columns (:data:`~powdercloud.runs.observables.OBSERVABLE_COLUMNS`),
        blank cells as NaN; empty if there is no table yet.

        Raises
        ------
        RunFolderError
            If the table is unreadable.
        """
        path = self.path / OBSERVABLES
        if not path.exists():
            return {}
        try:
            rows = read_observables(path)
        except Exception as exc:
            raise RunFolderError(f"{path} is unreadable ({exc})") from None
        keys = list(rows[0]) if rows else list(self.manifest.get("observables_columns", []))
        return {k: np.array([np.nan if r.get(k) is None else r[k] for r in rows], dtype=np.float64) for k in keys}

    def trajectory(self) -> Trajectory:
        """The frames written so far, dimensionless (:func:`~powdercloud.runs.trajectory.read_run`)."""
        return read_run(self.path)


def open_run(path: str | os.PathLike) -> Run:
    """Open a run folder for reading (see :class:`Run`)."""
    return Run(path)
