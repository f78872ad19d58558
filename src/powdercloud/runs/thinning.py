"""Thinning a run's trajectory: keep every k-th frame, and the last, of a run already written.

A frame of N = 20 000 particles is about 1 MB of GSD (positions and velocities in double precision),
so the hundred frames of a run are too much to keep in a repository or to copy to the next machine.
:func:`thin` leaves a run folder that is still a run: its observables table and checkpoints keep
every frame, and ``run.trajectory_every`` is set in its configuration, so that the run resumes and
writes the frames after in the same rhythm (:func:`~.trajectory.keeps_frame`).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
import tomllib

from .errors import RunFolderError
from .files import CONFIG, TRAJECTORY, RunLock, atomic_write
from .integrity import check_folder
from .manifest import read_manifest, write_manifest
from .run import Run, open_run
from .trajectory import GSD_LOG, keeps_frame, select_gsd_frames

__all__ = ["thin", "frame_indices"]

log = logging.getLogger(__name__)


def frame_indices(path: str | os.PathLike, frame_interval: float) -> list[int]:
    """The run's index of each frame in a GSD file: its time over the frame interval (dimensionless,
    units of mu a_p / k_n; the engine puts frame k at exactly k times the interval)."""
    import gsd.fl

    try:
        with gsd.fl.open(str(path), "r") as f:
            times = [float(f.read_chunk(frame=i, name=f"log/{GSD_LOG}/time_reduced")[0]) for i in range(f.nframes)]
    except Exception as exc:
        raise RunFolderError(f"trajectory {path} is unreadable ({exc})") from None
    return [int(k) for k in np.rint(np.asarray(times) / frame_interval)]


def _set_config_file(path: Path, every: int) -> None:
    """Set ``run.trajectory_every`` in a run's config.toml, keeping its header comment."""
    import tomli_w

    text = path.read_text()
    header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
    data = tomllib.loads(text)
    data.setdefault("run", {})["trajectory_every"] = every
    atomic_write(path, (header + "\n" + tomli_w.dumps(data)).encode())


def thin(run_dir: str | os.PathLike, every: int) -> Run:
    """Keep every ``every``-th frame of a run's trajectory, and its last, and record the rule in the run.

    The kept frames are copied bit for bit and the file is replaced atomically.  The run's
    configuration (manifest and config.toml) gets ``run.trajectory_every = every``, so that a resumed
    run keeps the same frames; the manifest's ``thinned`` list records when and how many frames went.
    Thinning the same way twice changes nothing.

    Parameters
    ----------
    run_dir : path
        A run folder, finished or interrupted, not in use.
    every : int
        Keep frame i when i is a multiple of ``every`` (frame 0 included), or the run's last.  It must
        be a multiple of the run's present ``trajectory_every``: frames already dropped cannot return.

    Raises
    ------
    RunFolderError
        If the folder is not a run, is in use, has no trajectory, or ``every`` is not allowed.
    """
    run_dir = Path(run_dir)
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise RunFolderError(f"--every must be a whole number >= 1, got {every!r}")
    every = int(every)
    manifest = read_manifest(run_dir)
    present = manifest.trajectory_every
    if every % present:
        raise RunFolderError(
            f"the trajectory of {run_dir} keeps one frame in {present} already; it can be thinned to a multiple of "
            f"{present} only (the frames in between are gone)"
        )
    path = run_dir / TRAJECTORY
    if not path.exists():
        raise RunFolderError(f"{run_dir} has no {TRAJECTORY} to thin")
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise RunFolderError(f"{run_dir} is in use by another powdercloud process; stop it (Ctrl-C) before thinning")
    try:
        untrusted = check_folder(run_dir, manifest).untrusted
        if untrusted:
            raise RunFolderError(f"{run_dir} is not thinned, since its files disagree: {untrusted[0]}")
        last = manifest.resolved.n_frames - 1  # the manifest counts frames, t = 0 included
        indices = frame_indices(path, manifest.resolved.dimensionless.frame_interval)
        keep = [j for j, i in enumerate(indices) if keeps_frame(i, every, last)]
        if len(keep) < len(indices):
            select_gsd_frames(path, keep)
        if every != present:
            write_manifest(run_dir, manifest.thinned_to(every, len(indices), len(keep)))
            if (run_dir / CONFIG).exists():
                _set_config_file(run_dir / CONFIG, every)
        log.info("%s: the trajectory keeps %d of its %d frames (one in %d, and the last)", run_dir, len(keep), len(indices), every)
    finally:
        lock.release()
    return open_run(run_dir)
