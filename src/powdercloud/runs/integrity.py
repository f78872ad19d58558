"""A run folder checked against itself: its manifest's status, its trajectory, its table and its
checkpoints must tell one story.  Each disagreement is one line that says what is wrong and the
command that mends it (:func:`inspect_folder`); ``powdercloud info`` prints them, and ``resume``
continues a run whose status claims more than its files hold.

What can be mended, and how:

- files that run past the newest intact checkpoint (a killed run): ``resume`` truncates them and
  recomputes the rest, bit for bit;
- a status of "finished" that the files do not bear out (fewer frames than the run has): ``resume``
  continues it from its newest intact checkpoint;
- a trajectory or a table that is missing, unreadable, shorter than the newest checkpoint, or has a
  row that is not numbers: the frames before the checkpoint cannot be recomputed from it, so the run
  is repeated from t = 0 in its folder (``powdercloud run DIR/manifest.json --out DIR --overwrite``,
  bit-identical to the original).
"""

from __future__ import annotations

from pathlib import Path

from .checkpoint import latest_checkpoint
from .errors import RunFolderError
from .files import MANIFEST, OBSERVABLES, TRAJECTORY
from .manifest import Manifest
from .observables import read_observables
from .trajectory import gsd_frame_count, kept_frames

__all__ = ["inspect_folder", "repeat_command", "claims_more_than_its_files", "STATUS_AHEAD"]

STATUS_AHEAD = "the status says finished, but it has "
"""How a problem of a status ahead of its files begins (the one problem ``resume`` mends by continuing)."""


def repeat_command(run_dir: Path) -> str:
    """The command that repeats a run from t = 0 in its own folder (bit-identical)."""
    return f"powdercloud run {run_dir / MANIFEST} --out {run_dir} --overwrite"


def _table_rows(path: Path) -> tuple[int | None, str | None]:
    """The table's complete rows, or None and why it cannot be read."""
    if not path.exists():
        return None, f"{path.name} is missing"
    try:
        return len(read_observables(path)), None
    except (ValueError, KeyError, OSError) as exc:
        return None, f"{path.name} has a row that is not numbers ({exc})"


def _trajectory_frames(path: Path) -> tuple[int | None, str | None]:
    if not path.exists():
        return None, f"{path.name} is missing"
    try:
        return gsd_frame_count(path), None
    except RunFolderError as exc:  # it names the file and what gsd said
        return None, str(exc)


def inspect_folder(run_dir: Path, manifest: Manifest) -> list[str]:
    """Every disagreement between a run folder's manifest, trajectory, table and checkpoints, one
    line each with the command that mends it; empty if they agree.

    Parameters
    ----------
    run_dir : Path
        The run folder.
    manifest : Manifest
        Its manifest, read.
    """
    status, total = manifest.status, manifest.resolved.n_frames
    every, last = manifest.trajectory_every, total - 1
    state, _, damaged = latest_checkpoint(run_dir)
    at = int(state["frames"]) if state is not None else 0
    resume, repeat = f"powdercloud run --resume {run_dir}", repeat_command(run_dir)
    problems = [f"{line}; the run continues from the other checkpoint" for line in damaged] if state is not None else list(damaged)
    rows, table_problem = _table_rows(run_dir / OBSERVABLES)
    frames, trajectory_problem = _trajectory_frames(run_dir / TRAJECTORY)
    files_lost = False
    for problem in (table_problem, trajectory_problem):
        if problem is not None and (status.state == "finished" or at > 0):
            problems.append(f"{problem}; the frames before the checkpoint cannot be recomputed from it: repeat the run with {repeat}")
            files_lost = True
    if rows is not None and rows < at:
        problems.append(f"{OBSERVABLES} has {rows} rows, fewer than the checkpoint's {at} frames: repeat the run with {repeat}")
        files_lost = True
    if frames is not None and frames < kept_frames(at, every, last):
        problems.append(f"{TRAJECTORY} has {frames} frames, fewer than the checkpoint's {kept_frames(at, every, last)}: repeat the run with {repeat}")
        files_lost = True
    if status.state == "finished" and not files_lost:
        short = [
            f"{what} {have} of {want}"
            for what, have, want in (
                ("status", status.frames, total),
                ("table rows", rows, total),
                ("trajectory frames", frames, kept_frames(total, every, last)),
            )
            if have is not None and have < want
        ]
        if short:
            problems.append(f"{STATUS_AHEAD}{', '.join(short)}: continue it with {resume}")
    return problems


def claims_more_than_its_files(problems: list[str]) -> bool:
    """Whether :func:`inspect_folder`'s ``problems`` say that a "finished" status claims more frames
    than the files hold, though they agree with the newest checkpoint: ``resume`` then continues it."""
    return any(p.startswith(STATUS_AHEAD) for p in problems)
