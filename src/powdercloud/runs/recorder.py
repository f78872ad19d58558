"""The run's writer: every frame to the observables table and, thinned if asked, to the trajectory;
checkpoints on a wall-clock schedule.  Its measurements are handed to it (:class:`RunRecorder`'s ``front``)."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

from ..simulation import Frame
from .checkpoint import Progress, RunCheckpoint, write_checkpoint
from .files import CHECKPOINT, CHECKPOINT_PREV, OBSERVABLES, TRAJECTORY, FolderIdentity
from .manifest import now
from .observables import ObservablesWriter
from .trajectory import GsdWriter, keeps_frame

__all__ = ["RunRecorder"]

log = logging.getLogger(__name__)


class RunRecorder:
    """The run's writer: each frame goes to the table, and to the GSD file if it keeps it (every
    ``trajectory_every``-th and the last); checkpoints on a wall-clock schedule.

    Parameters
    ----------
    run_dir : Path
    sim : Simulation
        Its state is checkpointed at the frames.
    run_id : str
        Stored in every checkpoint, so one from another run is refused.
    checkpoint_every : float
        Seconds of wall time between checkpoints (taken at the first frame after; 0: every frame).
    front : callable
        ``front(positions) -> x_f``: the front position [a_p] of a frame's positions.
    resume : Progress, optional
        Where a resumed run stands (files already truncated to ``resume.frames``).
    trajectory_every : int
        The GSD file keeps frame i when i is a multiple of this or ``last_frame``
        (:func:`~.trajectory.keeps_frame`).
    last_frame : int
        Index of the run's last frame (its number of frame intervals).
    folder : FolderIdentity, optional
        The folder the run began in (default: ``run_dir`` now); no checkpoint is written into another.
    """

    def __init__(
        self,
        run_dir: Path,
        sim,
        run_id: str,
        checkpoint_every: float,
        front: Callable[[np.ndarray], float],
        resume: Progress | None = None,
        trajectory_every: int = 1,
        last_frame: int = 0,
        folder: FolderIdentity | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.folder = folder or FolderIdentity(self.run_dir)
        """The folder the run began in; no checkpoint is written into another."""
        self.sim = sim
        self.front = front
        self.run_id = run_id
        self.every = float(checkpoint_every)
        self.trajectory_every, self.last_frame = int(trajectory_every), int(last_frame)
        mode = "r+" if resume is not None else "x"
        self.progress = resume or Progress()
        self._wall0 = time.monotonic() - self.progress.wall_s
        self._last_checkpoint = time.monotonic()
        self.checkpointed_frames = self.progress.frames if resume is not None else -1
        self.checkpoint_sha256: str | None = None
        """The digest of the newest checkpoint this recorder wrote (:func:`~.checkpoint.write_checkpoint`)."""
        self._snapshot: tuple[dict, Progress] | None = None
        self.gsd = GsdWriter(self.run_dir / TRAJECTORY, sim.config, sim.params, mode=mode)
        try:
            self.table = ObservablesWriter(self.run_dir / OBSERVABLES, mode=mode)
        except BaseException:
            self.gsd.close()
            raise

    @property
    def wall_s(self) -> float:
        return time.monotonic() - self._wall0

    def __call__(self, frame: Frame) -> None:
        params, integrator = self.sim.params, self.sim.integrator
        if keeps_frame(self.progress.frames, self.trajectory_every, self.last_frame):
            self.gsd.append(frame)
        fx = self.front(frame.positions)
        prev = self.progress
        speed = None
        if math.isfinite(fx) and math.isfinite(prev.front_x) and frame.time > prev.front_time:
            speed = (fx - prev.front_x) * params.a_p / ((frame.time - prev.front_time) * params.time_unit)
        counters = integrator.counters()
        steps = counters["n_steps"] - prev.steps
        stages = counters["n_stages"] - prev.stages
        first = prev.frames == 0
        wall = self.wall_s
        self.table.write(
            [
                frame.time * params.time_unit,
                frame.step,
                fx * params.a_p,
                speed,
                None if speed is None else speed / params.v_s,
                frame.max_overlap,
                integrator.peak_overlap,
                counters["n_far"],
                None if first else steps,
                None if first or steps == 0 else stages / steps,
                None if first or steps == 0 else (frame.time - prev.front_time) * params.time_unit / steps,
                round(wall, 3),
            ]
        )
        self.progress = Progress(prev.frames + 1, wall, fx, frame.time, counters["n_steps"], counters["n_stages"])
        self._snapshot = (self.sim.state(), self.progress)
        if time.monotonic() - self._last_checkpoint >= self.every:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Write a checkpoint of the last frame (files synced to disk first)."""
        if self._snapshot is None:
            return
        state, progress = self._snapshot
        if progress.frames == self.checkpointed_frames:
            return
        self.folder.check()
        self.gsd.sync()
        self.table.sync()
        radii = np.ascontiguousarray(self.sim.config.radii, dtype=np.float64)
        record = RunCheckpoint(self.run_id, progress, radii, state, now(), self.table.digest(), numba.get_num_threads())
        self.checkpoint_sha256 = write_checkpoint(self.run_dir / CHECKPOINT, record.payload(), keep_previous=self.run_dir / CHECKPOINT_PREV)
        self.checkpointed_frames = progress.frames
        self._last_checkpoint = time.monotonic()
        log.debug("checkpoint at frame %d (t = %.6g s)", progress.frames, state["time"] * self.sim.params.time_unit)

    def close(self) -> None:
        for f in (self.gsd, self.table):
            try:
                f.close()
            except Exception:  # closing after a failed write (e.g. disk full) must not hide that error
                log.debug("closing %s failed", f, exc_info=True)
