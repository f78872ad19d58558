"""Where an interrupted run continues: its newest trusted checkpoint, or t = 0.

:func:`resume_point` acts on the folder's one reading (:func:`~.integrity.check_folder`): it warns of
the checkpoints it does not trust and keeps them aside (``*.rejected``), refuses what only repeating
the run mends before anything is truncated, checks that the forces' code is the code the run began
with, and truncates the files to the checkpoint.  :func:`~.session.resume` and the batched executor
continue from what it returns.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ConfigError, ResolvedRun, resolve
from ..external import BUILT_IN
from ..state import Configuration
from .checkpoint import Progress
from .errors import RunFolderError
from .files import MANIFEST, OBSERVABLES, REJECTED, TRAJECTORY, remove_temporaries
from .integrity import FolderCheck, check_folder, repeat_command
from .manifest import ForceRecord, Manifest, ResolvedRecord, environment, fingerprint
from .observables import truncate_observables
from .trajectory import kept_frames, truncate_gsd

__all__ = ["ResumePoint", "resume_point"]

log = logging.getLogger("powdercloud")


@dataclasses.dataclass(frozen=True)
class ResumePoint:
    """Where an interrupted run continues from.

    Attributes
    ----------
    configuration : Configuration
        The particles (positions at the checkpoint, or the initial state).
    state : dict or None
        The engine's state at the checkpoint (:attr:`~.checkpoint.RunCheckpoint.simulation`); None:
        the run starts again from t = 0.
    progress : Progress or None
        Where the recorder stands (None from t = 0).
    threads : int or None
        The numba thread count the checkpoint's state was computed with (None from t = 0, or from a
        checkpoint that does not say).
    """

    configuration: Configuration
    state: dict[str, Any] | None
    progress: Progress | None
    threads: int | None = None


def resume_point(
    run_dir: Path, manifest: Manifest, folder: FolderCheck | None = None, allow_code: Collection[str] = ()
) -> tuple[ResolvedRun, ResumePoint]:
    """The resolved run of an interrupted run folder (locked by the caller) and where it continues:
    its newest trusted checkpoint (:func:`~.integrity.check_folder`, or ``folder`` if the caller has
    checked it), its files truncated to it, or t = 0 if there is none (the files removed).  Nothing is
    truncated or removed when the folder's files disagree in a way that only repeating the run mends.
    Warns when the code differs from the run's start.

    Raises
    ------
    RunFolderError, CheckpointError
        As for :func:`resume`.
    """
    changed = environment().changes_from(manifest.environment)
    if changed:
        log.warning("the code differs from the run's start (%s); the continuation may not be bit-identical", "; ".join(changed))
    remove_temporaries(run_dir)
    folder = folder or check_folder(run_dir, manifest)
    try:
        resolved = resolve(manifest.config_in(run_dir, recorded_options=True), allow_code=allow_code)
    except ConfigError as exc:
        raise RunFolderError(f"{run_dir}: {exc}") from None
    record = ResolvedRecord.of(resolved)
    _check_force_sources(run_dir, record.forces, manifest.resolved.forces)
    edited = _differences(record.model_dump(exclude={"forces"}), manifest.resolved.model_dump(exclude={"forces"}))
    if edited:
        raise RunFolderError(
            f"{run_dir}: the manifest's configuration resolves to other values than its record of them ({', '.join(edited[:4])}): "
            f"it was edited, so continuing would not give the run; repeat it from its record: {repeat_command(run_dir)}"
        )
    for line in folder.rejected:
        log.warning("%s", line)
    ckpt = folder.checkpoint
    if ckpt is None and folder.rejected:
        raise RunFolderError(
            f"{folder.rejected[-1]}, and no trusted checkpoint is left, so the run cannot be continued; "
            f"start it again with: {repeat_command(run_dir)}"
        )
    if folder.lost:
        raise RunFolderError(f"{run_dir}: {folder.lost[0]}")
    if ckpt is None:
        log.info("no checkpoint yet in %s: starting the run again from t = 0", run_dir)
        configuration = resolved.initial_state()
        if configuration.n != manifest.setup.n or fingerprint(configuration.positions, configuration.radii) != manifest.setup.initial_state_sha256:
            raise RunFolderError(f"the initial state of {run_dir} cannot be rebuilt (the set-up code changed); start it again in a new folder")
        for name in (TRAJECTORY, OBSERVABLES):
            with contextlib.suppress(FileNotFoundError):
                (run_dir / name).unlink()
        _set_aside(folder.rejected_files)
        return resolved, ResumePoint(configuration, None, None)
    if folder.rejected and folder.checkpoint_path is not None:
        log.warning("continuing from the previous checkpoint %s", folder.checkpoint_path.name)
    _set_aside(folder.rejected_files)
    setup = manifest.setup
    configuration = Configuration(
        np.array(ckpt.positions, dtype=np.float64), np.array(ckpt.radii, dtype=np.float64), setup.plane, setup.title, dict(setup.info)
    )
    frames = ckpt.progress.frames
    truncate_gsd(run_dir / TRAJECTORY, kept_frames(frames, resolved.trajectory_every, resolved.n_frames))
    truncate_observables(run_dir / OBSERVABLES, frames)
    log.info("continuing %s from frame %d, t = %.4g ms", run_dir, frames, ckpt.time * resolved.params.time_unit * 1e3)
    return resolved, ResumePoint(configuration, ckpt.simulation, ckpt.progress, ckpt.threads)


def _set_aside(files: Sequence[Path]) -> None:
    """Keep the checkpoints that resume did not trust under another name (``*.rejected``), so that
    they are not read again and not lost."""
    for path in files:
        with contextlib.suppress(FileNotFoundError):
            os.replace(path, path.with_name(path.name + REJECTED))
            log.warning("kept the checkpoint that was not used as %s", path.name + REJECTED)


def _check_force_sources(run_dir: Path, now: Sequence[ForceRecord], then: Sequence[ForceRecord]) -> None:
    """Refuse to continue a run whose forces' code outside powdercloud changed since it started (a
    continuation would not be the run); a change of a built-in force's module (a new powdercloud)
    is only warned of, as any change of powdercloud is."""
    for new, old in zip(now, then, strict=False):
        if new.source_sha256 == old.source_sha256:
            continue
        if new.function in BUILT_IN:
            log.warning("the code of force %s differs from the run's start; the continuation may not be bit-identical", new.function)
            continue
        raise RunFolderError(
            f"{run_dir}: the source of force {new.function} changed since the run started (SHA-256 {str(old.source_sha256)[:12]}... then, "
            f"{str(new.source_sha256)[:12]}... now), so continuing it would not give the run; restore that module, or repeat the run "
            f"in a new folder: powdercloud run {run_dir / MANIFEST} --out NEW_DIR --allow-code {new.function.partition(':')[0]}"
        )


def _differences(now: Any, then: Any, at: str = "resolved") -> list[str]:
    """The fields in which two resolved records differ (numbers within rounding are the same)."""
    if isinstance(now, dict) and isinstance(then, dict):
        return [d for k in sorted(set(now) | set(then)) for d in _differences(now.get(k), then.get(k), f"{at}.{k}")]
    if isinstance(now, (list, tuple)) and isinstance(then, (list, tuple)) and len(now) == len(then):
        return [d for k, (a, b) in enumerate(zip(now, then, strict=True)) for d in _differences(a, b, f"{at}[{k}]")]
    if isinstance(now, float) and isinstance(then, (int, float)) and not isinstance(then, bool):
        return [] if math.isclose(now, then, rel_tol=1e-12, abs_tol=0.0) or (math.isnan(now) and math.isnan(then)) else [at]
    return [] if now == then else [at]
