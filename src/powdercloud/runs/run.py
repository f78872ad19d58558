"""A run folder opened for reading: its status, manifest, parameters, observables and trajectory.

    >>> run = open_run("runs/circle-5mm-seed0")
    >>> run.state, run.frames_written, run.observables()["front_speed_over_v_s"][-1]
    >>> print(run.describe())

Reading never changes the folder, and works while another process is writing it.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..config import RunConfig
from ..params import PhysicalParams
from ..progress import format_duration
from ..regime import regime
from ..simulation import Trajectory
from .checkpoint import RunCheckpoint, latest_checkpoint
from .errors import RunFolderError
from .files import MANIFEST, OBSERVABLES, TRAJECTORY, RunLock
from .integrity import FolderCheck, check_folder
from .manifest import Environment, Manifest, ResolvedRecord, SetupRecord, State, Status, read_manifest
from .observables import read_observables
from .trajectory import gsd_frame_count, read_run

__all__ = ["Run", "open_run", "find_run_folders", "STATES"]

STATES: tuple[State, ...] = ("running", "interrupted", "failed", "finished")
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
        If it is not a folder or has no readable manifest.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            what = "a file, not a folder" if self.path.exists() else "no such folder"
            raise RunFolderError(f"{self.path}: {what}; give a run folder written by powdercloud run")
        self.manifest: Manifest = read_manifest(self.path)
        """The manifest as read (:meth:`refresh` reads it again)."""

    def refresh(self) -> Run:
        """Read the manifest again (the run may have moved on); returns self."""
        self.manifest = read_manifest(self.path)
        return self

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, state={self.state!r})"

    # ------------------------------------------------------------------ what it is

    @property
    def run_id(self) -> str:
        """The run's unique id (also in each of its checkpoints)."""
        return self.manifest.run_id

    @property
    def config(self) -> RunConfig:
        """The resolved configuration it runs."""
        return self.manifest.config

    @cached_property
    def params(self) -> PhysicalParams:
        """Its physical parameters (SI)."""
        return self.config.physics.params()

    @property
    def setup(self) -> SetupRecord:
        """The initial state's record: name, plane, N, seed, replica, shape parameters, fingerprint."""
        return self.manifest.setup

    @property
    def resolved(self) -> ResolvedRecord:
        """Every resolved parameter, SI and dimensionless."""
        return self.manifest.resolved

    @property
    def environment(self) -> Environment:
        """The versions, machine and thread count it was started with."""
        return self.manifest.environment

    # ------------------------------------------------------------------ how it stands

    @property
    def status(self) -> Status:
        """The manifest's status record (state, pid, frames, time_s, wall_s, sessions, message)."""
        return self.manifest.status

    @property
    def live(self) -> bool:
        """Whether a process holds the folder's lock now (is writing the run)."""
        if not os.access(self.path, os.W_OK):
            return False
        return RunLock(self.path).held_elsewhere()

    @property
    def state(self) -> State:
        """``finished``, ``failed``, ``interrupted`` or ``running`` (:data:`STATES`); a run whose manifest
        says running but whose process is gone (killed) is ``interrupted``."""
        state = self.status.state
        if state == "running" and not self.live:
            return "interrupted"
        return state

    @property
    def message(self) -> str | None:
        """Why the run stopped, for interrupted and failed runs."""
        return self.status.message

    @property
    def frames_expected(self) -> int:
        """Frames of the whole run (t = 0 included)."""
        return self.resolved.n_frames

    @property
    def frames_written(self) -> int:
        """Frames in its trajectory file now (every ``run.trajectory_every``-th of the run's, and the last)."""
        return gsd_frame_count(self.path / TRAJECTORY)

    @property
    def problems(self) -> list[str]:
        """Every disagreement between the manifest, trajectory, table and checkpoints, each with the
        command that mends it (:func:`~.integrity.inspect_folder`); empty for a sound folder."""
        return list(self.check().problems)

    def check(self) -> FolderCheck:
        """The folder read once and checked against itself (:func:`~.integrity.check_folder`)."""
        return check_folder(self.path, self.manifest)

    def checkpoint(self) -> tuple[RunCheckpoint | None, Path | None, list[str]]:
        """The newest intact checkpoint, its file, and a line per damaged checkpoint file (whether it
        agrees with the folder: :attr:`problems`)."""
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
        keys = list(rows[0]) if rows else list(self.manifest.observables_columns)
        return {k: np.array([np.nan if r.get(k) is None else r[k] for r in rows], dtype=np.float64) for k in keys}

    def trajectory(self) -> Trajectory:
        """The frames written so far, dimensionless (:func:`~powdercloud.runs.trajectory.read_run`)."""
        return read_run(self.path)

    # ------------------------------------------------------------------ in words

    def _state_text(self) -> str:
        state, status, where = self.state, self.status, self.path
        go_on = f"powdercloud run --resume {where}" if self.manifest.batch is None else "the powdercloud ensemble command that ran it (batched)"
        if state == "interrupted" and status.state == "running":
            return f"interrupted (the process stopped without finishing); continue with: {go_on}"
        if state == "running":
            return f"running (pid {status.pid or '?'})"
        if state == "interrupted":
            return f"interrupted ({status.message or ''}); continue with: {go_on}"
        if state == "failed":
            return f"failed: {status.message or ''}"
        return state

    def describe(self) -> str:
        """A few lines on the run: status, set-up, physics, method, external forces (if any), progress,
        frames, cost, front, code (``powdercloud info``)."""
        cfg, setup, res, status = self.config, self.setup, self.resolved, self.status
        ckpt, _, _ = self.checkpoint()
        problems = self.problems  # the damaged checkpoints among them
        try:
            table = self.observables()
        except RunFolderError:  # unreadable: among the problems
            table = {}
        t_end_ms = cfg.t_end_ms
        params = cfg.physics.params()
        rows = len(table.get("time_s", ()))
        last = lambda key: table[key][-1] if key in table and rows else math.nan  # noqa: E731
        t_ms = last("time_s") * 1e3 if rows else 0.0
        wall = last("wall_s") if rows and math.isfinite(last("wall_s")) else status.wall_s
        origin = f"from {setup.initial_state_file}" if setup.name == "file" else f"seed {setup.seed}, replica {setup.replica}"
        every = self.manifest.trajectory_every
        lines = [
            f"run        {self.path}",
            f"status     {self._state_text()}",
            f"set-up     {setup.name}{f' ({setup.label})' if setup.label else ''} (plane {setup.plane}), N = {setup.n}, {origin}",
            f"a_p        {cfg.physics.a_p_mm:g} mm; gamma = {res.gamma:.4g}; v_s = {res.v_s_m_s:.4g} m/s "
            f"({regime(params, res.v_s_m_s).text()}); theta = {res.physics_si.theta_deg:g} deg"
            + (f"; slope friction {res.physics_si.slope_friction:g} (Coulomb)" if res.physics_si.slope_friction else ""),
            f"method     kernel {res.kernel}, back end {res.backend}, integrator {res.integrator}, {res.step_text}"
            + ("" if (b := self.manifest.batch) is None else f"; batched, slot {b.slot + 1} of {len(b.group)}"),
            *([f"forces     {'; '.join(f'{f.function} {json.dumps(f.params)}' for f in res.forces)}"] if res.forces else []),
            f"progress   t = {t_ms:.4g} / {t_end_ms:g} ms ({100 * t_ms / t_end_ms:.0f}%)"
            + (f", step {int(last('step'))}" if rows else "")
            + "".join(f"; extended from {e.from_t_end_ms:g} ms ({e.at[:10]})" for e in self.manifest.extended),
            f"frames     {rows} of {res.n_frames} written"
            + (f", the trajectory keeps {self.frames_written} (one in {every})" if every > 1 else "")
            + (f"; checkpoint at frame {ckpt.progress.frames} (t = {ckpt.time * res.time_unit_s * 1e3:.4g} ms)" if ckpt else "; no checkpoint"),
            f"wall time  {format_duration(float(wall)) if wall is not None else '-'}",
        ]
        if rows and "n_far" in table:
            cost = f"cost       {int(last('n_far'))} far-field evaluations"
            if t_ms > 0:
                cost += f" ({last('n_far') / (t_ms * 1e-3 / res.time_unit_s):.3g} per unit time mu a_p/k_n)"
            stages, dts = table.get("stages_per_step", np.zeros(0)), table.get("dt_mean_s", np.zeros(0))
            if np.isfinite(stages).any():
                cost += f"; {np.nanmean(stages):.3g} stages per step, mean step {np.nanmean(dts):.4g} s"
            lines.append(cost)
        speed = np.flatnonzero(np.isfinite(table.get("front_speed_m_s", np.zeros(0))))
        if len(speed):
            k = speed[-1]
            lines.append(
                f"front      x = {table['front_x_m'][k]:.4g} m, v_f = {table['front_speed_m_s'][k]:.4g} m/s = "
                f"{table['front_speed_over_v_s'][k]:.3g} v_s (at t = {table['time_s'][k] * 1e3:.4g} ms; "
                f"{regime(params, table['front_speed_m_s'][k]).text()})"
            )
        else:
            lines.append("front      - (needs two frames)")
        lines.append(
            "regime     the run solves the dimensionless model (Stokes drag, no inertia): it describes particles of these "
            "sizes and speeds only where Re_p and St are well below 1"
        )
        lines.append(f"code       {self.environment.code_text}; created {self.manifest.created or '?'}")
        lines.extend(f"problem    {p}" for p in problems)
        return "\n".join(lines)


def open_run(path: str | os.PathLike) -> Run:
    """Open a run folder for reading (see :class:`Run`)."""
    return Run(path)


def find_run_folders(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """The run folders among ``paths``: each one that is a run folder, or the run folders inside it, one or
    two levels down (an ensemble's ``<case>/r<k>``).

    Raises
    ------
    RunFolderError
        For a path that is neither.
    """
    found: list[Path] = []
    for d in map(Path, paths):
        if (d / MANIFEST).is_file():
            found.append(d)
        elif d.is_dir() and (inner := sorted(p.parent for p in (*d.glob(f"*/{MANIFEST}"), *d.glob(f"*/*/{MANIFEST}")))):
            found.extend(inner)
        else:
            raise RunFolderError(f"{d}: not a run folder (no {MANIFEST}); give folders written by powdercloud run")
    return found
