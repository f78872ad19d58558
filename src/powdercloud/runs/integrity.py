"""A run folder checked against itself: its manifest, its trajectory, its table and its checkpoints
must tell one story.  The folder is read once (:func:`check_folder`, a :class:`FolderCheck`); each
disagreement is one line that says what is wrong and the command that mends it.  ``powdercloud
info`` prints them, and ``resume`` acts on the same reading: it continues from the checkpoint the
check trusts, or refuses with the lines, before anything is truncated.

A checkpoint is trusted only if it agrees with the rest: its run id with the manifest's, its N and
dimension with the set-up, its frame count with the run's frames, its time with the frame grid, its
front with its own positions, its time, step and front with the table's row of that frame, its radii
with the trajectory's diameters, and its positions with the trajectory's frame where the trajectory
keeps that frame.  One that does not is reported and not used: the run continues from the other
checkpoint if that one agrees, as from a damaged one.  The table's times must lie on the run's frame
grid and the trajectory's frames must hold the run's N, so a file of another run is found.

What can be mended, and how:

- files that run past the newest trusted checkpoint (a killed run): ``resume`` truncates them and
  recomputes the rest, bit for bit;
- a status of "finished" that the files do not bear out (fewer frames than the run has): ``resume``
  continues it from its newest trusted checkpoint;
- a trajectory or a table that is missing, unreadable, of another run, or shorter than the newest
  checkpoint: the frames before the checkpoint cannot be recomputed from it, so the run is repeated
  from t = 0 in its folder (``powdercloud run DIR/manifest.json --out DIR --overwrite``, bit-identical
  to the original);
- files that are symbolic links: nothing in the folder is opened for writing; replace them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..front import front_position
from ..integrators.base import state_problems
from ..state import get_plane
from .checkpoint import RunCheckpoint, read_checkpoint
from .errors import CheckpointError, RunFolderError
from .files import CHECKPOINT, CHECKPOINT_PREV, MANIFEST, OBSERVABLES, TRAJECTORY, linked_files
from .manifest import Manifest
from .observables import head_bytes, read_observables, table_digest
from .trajectory import gsd_frame_count, keeps_frame, kept_frames

__all__ = ["FolderCheck", "check_folder", "inspect_folder", "repeat_command", "STATUS_AHEAD", "REPEAT"]

STATUS_AHEAD = "the status says finished, but it has "
"""How a problem of a status ahead of its files begins (the one problem ``resume`` mends by continuing)."""

REPEAT = "repeat the run"
"""In a problem that only repeating the run from t = 0 mends."""

_GRID = 1e-9
"""Relative tolerance of a time on the frame grid (the frames are at exact multiples of the interval)."""


def repeat_command(run_dir: Path) -> str:
    """The command that repeats a run from t = 0 in its own folder (bit-identical)."""
    return f"powdercloud run {run_dir / MANIFEST} --out {run_dir} --overwrite"


@dataclass(frozen=True)
class FolderCheck:
    """A run folder read once and checked against itself.

    Attributes
    ----------
    checkpoint : RunCheckpoint or None
        The newest checkpoint that is intact and agrees with the folder (None: none does).
    checkpoint_path : Path or None
        Its file.
    rows : int or None
        The table's complete rows (None: it cannot be read).
    frames : int or None
        The trajectory's frames (None: it cannot be read).
    problems : tuple of str
        Every disagreement, one line each with what mends it; empty for a sound folder.
    rejected : tuple of str
        The lines about checkpoint files that are not used (damaged, or not agreeing).
    rejected_files : tuple of Path
        Those files.
    links : tuple of str
        The run's files that are symbolic links or not regular files (then nothing else was read).
    """

    checkpoint: RunCheckpoint | None
    checkpoint_path: Path | None
    rows: int | None
    frames: int | None
    problems: tuple[str, ...]
    rejected: tuple[str, ...]
    rejected_files: tuple[Path, ...] = ()
    links: tuple[str, ...] = ()

    @property
    def claims_more_than_its_files(self) -> bool:
        """Whether a "finished" status claims more frames than the files hold, though they agree with
        the newest checkpoint: ``resume`` then continues it."""
        return any(p.startswith(STATUS_AHEAD) for p in self.problems)

    @property
    def lost(self) -> list[str]:
        """The problems that only repeating the run mends (files lost or not the run's own)."""
        return [p for p in self.problems if REPEAT in p]

    @property
    def untrusted(self) -> list[str]:
        """The problems that make the folder's frames untrustworthy to read (files lost, of another
        run, or links): analysis and thinning refuse such a folder."""
        return self.lost + [p for p in self.problems if self.links and p.startswith(self.links[0])]


def _table(path: Path, manifest: Manifest) -> tuple[list[dict[str, Any]] | None, str | None]:
    """The table's rows, or None and why it cannot be used (missing, unreadable, or off the run's grid)."""
    if not path.exists():
        return None, f"{path.name} is missing"
    try:
        rows = read_observables(path)
    except ValueError as exc:
        return None, str(exc)
    except OSError as exc:
        return None, f"{path} cannot be read ({exc.strerror or exc})"
    interval = manifest.resolved.frame_interval_s
    for k, row in enumerate(rows):
        t = row["time_s"]
        if t is None or not math.isclose(t, k * interval, rel_tol=_GRID, abs_tol=_GRID * interval):
            return None, f"{path.name} is not this run's table: its row {k} is at t = {t} s, not on the run's frame grid ({interval:g} s)"
    return rows, None


def _chunk(f: Any, index: int, name: str) -> Any:
    """A GSD chunk of a frame, or of frame 0 where the frame has none (the HOOMD schema's rule); None if neither has it."""
    for i in (index, 0):
        if f.chunk_exists(i, name):
            return f.read_chunk(i, name)
    return None


def _trajectory(path: Path, n: int) -> tuple[Any, int | None, str | None]:
    """The open GSD file (or None), its frame count, or why it cannot be used (missing, unreadable, another N)."""
    import gsd.fl

    if not path.exists():
        return None, None, f"{path.name} is missing"
    try:
        frames = gsd_frame_count(path)
        f = gsd.fl.open(str(path), "r")
    except (RunFolderError, OSError, RuntimeError) as exc:
        return None, None, str(exc)
    for index in sorted({0, frames - 1} - {-1}):
        chunk = _chunk(f, index, "particles/N")
        count = None if chunk is None else int(chunk[0])
        if count != n:
            f.close()
            return None, None, f"{path.name} is not this run's trajectory: its frame {index} holds {count} particles, the run {n}"
    return f, frames, None


def _disagreements(ckpt: RunCheckpoint, manifest: Manifest, rows: Sequence[dict[str, Any]] | None, gsd: Any, table: Path) -> list[str]:
    """How a readable checkpoint disagrees with its run (empty if it agrees)."""
    res, setup = manifest.resolved, manifest.setup
    plane = get_plane(setup.plane)
    frames, n = ckpt.progress.frames, setup.n
    if ckpt.run_id != manifest.run_id:
        return [f"it belongs to another run ({ckpt.run_id}, this run is {manifest.run_id})"]
    if ckpt.positions.shape != (n, plane.dim):
        return [f"it holds {ckpt.positions.shape[0]} particles in {ckpt.positions.shape[1]} dimensions, the run {n} in {plane.dim}"]
    if frames > res.n_frames:
        return [f"it is at frame {frames - 1}, after the run's last ({res.n_frames - 1})"]
    integrator = ckpt.simulation.get("integrator")
    if isinstance(integrator, dict) and (integrator.get("n_steps"), integrator.get("n_stages")) != (ckpt.progress.steps, ckpt.progress.stages):
        return ["its integrator's step and stage counts differ from its record of them"]
    wrong = state_problems(integrator, ckpt.positions.shape) if integrator is not None else []
    if wrong:
        return [f"its integrator's state is not one a run reaches ({'; '.join(wrong)})"]
    interval, t = res.dimensionless.frame_interval, ckpt.time
    if not math.isclose(t, (frames - 1) * interval, rel_tol=_GRID, abs_tol=_GRID * interval) or ckpt.progress.front_time != t:
        return [f"its time {t:.6g} is not that of its frame {frames - 1} ({(frames - 1) * interval:.6g}, in mu a_p / k_n)"]
    out = []
    front = front_position(ckpt.positions, ckpt.radii, setup.plane)
    if not (front == ckpt.progress.front_x or (math.isnan(front) and math.isnan(ckpt.progress.front_x))):
        out.append(f"its positions put the front at x = {front:.6g} a_p, its record at {ckpt.progress.front_x:.6g} a_p")
    a_p, tu = res.physics_si.a_p, res.physics_si.time_unit
    if rows is not None and len(rows) >= frames and ckpt.table_sha256 is not None:
        head = head_bytes(table, frames)
        if head is None or table_digest(head) != ckpt.table_sha256:
            out.append(f"the first {frames} rows of {table.name} are not those it recorded (the table was changed after it was written)")
    if rows is not None and len(rows) >= frames:
        row = rows[frames - 1]
        theirs = (row["time_s"], row["step"], row["front_x_m"])
        mine = (t * tu, ckpt.step, ckpt.progress.front_x * a_p)
        if not all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(theirs[::2], mine[::2], strict=True) if a is not None) or theirs[1] != mine[1]:
            out.append(f"its time, step and front ({mine[0]:.9g} s, {mine[1]}, {mine[2]:.9g} m) differ from the table's row {frames - 1} {theirs}")
    chunk = _chunk(gsd, 0, "particles/diameter") if gsd is not None and gsd.nframes > 0 else None
    if chunk is not None:
        diameter = np.asarray(chunk, dtype=np.float64)
        if diameter.shape != ckpt.radii.shape or not np.allclose(diameter, 2.0 * ckpt.radii * a_p, rtol=1e-6, atol=0.0):
            out.append("its radii differ from the trajectory's diameters")
    every, last = manifest.trajectory_every, res.n_frames - 1
    index = kept_frames(frames, every, last) - 1
    if gsd is not None and keeps_frame(frames - 1, every, last) and index < gsd.nframes:
        stored = np.asarray(_chunk(gsd, index, "particles/position"), dtype=np.float64)
        if stored.shape != (n, 3) or not np.allclose(stored, plane.to_3d(ckpt.positions) * a_p, rtol=1e-6, atol=1e-6 * a_p):
            out.append(f"its positions differ from the trajectory's frame {frames - 1}")
    return out


def check_folder(run_dir: Path, manifest: Manifest) -> FolderCheck:
    """Read a run folder once and check its files against each other and its manifest.

    Parameters
    ----------
    run_dir : Path
        The run folder.
    manifest : Manifest
        Its manifest, read.
    """
    links = linked_files(run_dir)
    if links:
        line = f"{', '.join(links)}: the run's files are symbolic links or not regular files and are not read; replace each with a copy of its file"
        return FolderCheck(None, None, None, None, (line,), (), (), tuple(links))
    status, total = manifest.status, manifest.resolved.n_frames
    every, last = manifest.trajectory_every, total - 1
    rows, table_problem = _table(run_dir / OBSERVABLES, manifest)
    gsd, frames, trajectory_problem = _trajectory(run_dir / TRAJECTORY, manifest.setup.n)
    try:
        ckpt, path, rejected, rejected_files = None, None, [], []
        for name in (CHECKPOINT, CHECKPOINT_PREV):
            p = run_dir / name
            if not (p.exists() or p.is_symlink()):
                continue
            try:
                candidate = read_checkpoint(p)
            except CheckpointError as exc:
                rejected.append(f"{exc}; it is not used")
                rejected_files.append(p)
                continue
            wrong = _disagreements(candidate, manifest, rows, gsd, run_dir / OBSERVABLES)
            vouched = manifest.status.checkpoint_sha256
            if not wrong and name == CHECKPOINT and vouched is not None and candidate.sha256 != vouched:
                wrong = ["it is not the checkpoint the manifest records (changed since, or written just before a kill)"]
            if wrong:
                rejected.append(f"checkpoint {p} does not agree with its run ({'; '.join(wrong)}); it is not used")
                rejected_files.append(p)
                continue
            ckpt, path = candidate, p
            break
    finally:
        if gsd is not None:
            gsd.close()
    at = ckpt.progress.frames if ckpt is not None else 0
    resume, repeat = f"powdercloud run --resume {run_dir}", repeat_command(run_dir)
    problems = [f"{line}; the run continues from the other checkpoint" for line in rejected] if ckpt is not None else list(rejected)
    n_rows = None if rows is None else len(rows)
    files_lost = False
    for problem in (table_problem, trajectory_problem):
        if problem is not None and (status.state == "finished" or at > 0):
            problems.append(f"{problem}; the frames before the checkpoint cannot be recomputed from it: {REPEAT} with {repeat}")
            files_lost = True
    if n_rows is not None and n_rows < at:
        problems.append(f"{OBSERVABLES} has {n_rows} rows, fewer than the checkpoint's {at} frames: {REPEAT} with {repeat}")
        files_lost = True
    if frames is not None and frames < kept_frames(at, every, last):
        problems.append(f"{TRAJECTORY} has {frames} frames, fewer than the checkpoint's {kept_frames(at, every, last)}: {REPEAT} with {repeat}")
        files_lost = True
    if status.state == "finished" and not files_lost:
        short = [
            f"{what} {have} of {want}"
            for what, have, want in (
                ("status", status.frames, total),
                ("table rows", n_rows, total),
                ("trajectory frames", frames, kept_frames(total, every, last)),
            )
            if have is not None and have < want
        ]
        if short:
            problems.append(f"{STATUS_AHEAD}{', '.join(short)}: continue it with {resume}")
    return FolderCheck(ckpt, path, n_rows, frames, tuple(problems), tuple(rejected), tuple(rejected_files))


def inspect_folder(run_dir: Path, manifest: Manifest) -> list[str]:
    """Every disagreement between a run folder's manifest, trajectory, table and checkpoints, one
    line each with the command that mends it; empty if they agree (:func:`check_folder`)."""
    return list(check_folder(run_dir, manifest).problems)
