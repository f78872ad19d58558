"""A run's sessions: start one in a folder, resume it after an interruption.

    >>> from powdercloud import runs
    >>> run = runs.start("circle", "runs/c", overrides={"setup.n": 300, "run.t_end_ms": 0.5})
    >>> run = runs.resume("runs/c")            # after a kill: continues bit for bit
    >>> runs.open_run("runs/c").state
    'finished'

:func:`start` plans the run (:mod:`.plan`) unless given a plan, locks and prepares the folder,
writes the manifest, the resolved configuration and (for a file set-up) a copy of the initial
state, and supervises the run to its end (:mod:`.supervise`).  :func:`resume` continues an
interrupted run from its newest trusted checkpoint, one pass per phase: it locks the folder, reads
the manifest, extends it if asked, reads and checks the folder once (:func:`~.integrity.check_folder`),
finds where to continue from that reading (:func:`~.continuation.resume_point`) and supervises.  Both return a :class:`~.run.Run`; the command
line calls exactly these, so a run started or resumed from Python leaves the same folder.

The manifest's status goes ``running`` -> ``finished``, or ``interrupted`` (a signal, Ctrl-C, a full
disk; resume it) or ``failed`` (the physics became unstable; the frames before it are kept).  A
folder is locked while a process writes it.  The far-field sums depend on the thread count in the
last bits, so a resumed run, or one repeated from a manifest, uses the thread count it started with.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import shutil
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from ..config import ConfigError, dump_config, resolve
from ..simulation import Simulation
from ..state import Configuration
from .continuation import resume_point
from .errors import RunFolderError
from .files import CONFIG, MANIFEST, RUN_FILES, RunLock, atomic_write, remove_temporaries
from .integrity import check_folder, repeat_command
from .manifest import Batch, Manifest, ResolvedRecord, now, read_manifest, write_manifest
from .observables import OBSERVABLE_COLUMNS
from .plan import RunPlan, default_run_dir, plan
from .run import Run, open_run
from .supervise import StatusBook, supervise, threads_of
from .trajectory import kept_frames

__all__ = ["start", "resume", "open_new", "lock_folder", "DEFAULT_CHECKPOINT_EVERY"]

log = logging.getLogger("powdercloud")

DEFAULT_CHECKPOINT_EVERY = 60.0
"""Wall-clock seconds between checkpoints (taken at the next frame)."""


def _check_interval(checkpoint_every: float) -> None:
    if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
        raise ConfigError(f"checkpoint interval {checkpoint_every!r}: must be >= 0 seconds; give e.g. 60")


# ----------------------------------------------------------------------------- starting


def start(
    spec: Any = None,
    out_dir: str | os.PathLike | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    initial_state: Configuration | None = None,
    overwrite: bool = False,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    console: Any = None,
    command: str | None = None,
    labels: Mapping[str, str] | None = None,
    allow_code: Collection[str] = (),
) -> Run:
    """Start a run in ``out_dir`` and run it to its end.

    Parameters
    ----------
    spec : RunPlan or anything :func:`~.plan.plan` takes
        What to run.
    out_dir : path, optional
        The run folder; default :func:`~.plan.default_run_dir`.
    overrides, labels : mapping, optional
        As for :func:`~.plan.plan` (ignored for a RunPlan).
    initial_state : Configuration, optional
        An initial state built in Python that replaces the spec's set-up, as for :func:`~.plan.plan`
        (ignored for a RunPlan); ``spec`` itself may also be a Configuration.
    overwrite : bool
        Replace a run already in ``out_dir`` (removes only the files a run writes). Without it an
        existing run is never touched.
    checkpoint_every : float
        Wall-clock seconds between checkpoints, >= 0 (at the next frame; 0: every frame).  A
        checkpoint is also written at the end and when the run stops early.
    progress : bool
        Show a progress bar on a terminal (log lines elsewhere).
    console : rich.console.Console, optional
        Where the bar goes (default standard error).
    command : str, optional
        The command line that started the run, for the manifest.
    allow_code : collection of str
        Modules whose functions the spec's forces may name besides the built-in ones, as for
        :func:`~.plan.plan` (ignored for a RunPlan).

    Returns
    -------
    Run
        The finished run.

    Raises
    ------
    ConfigError, RunFolderError
        For an invalid spec, or a folder that holds a run, is locked or cannot be written.
    RunInterrupted
        If a signal, Ctrl-C or a full disk stopped it (a checkpoint was written; :func:`resume` it).
    RunFailed
        If the physics became unstable (status ``failed``; the frames before are kept).
    """
    _check_interval(checkpoint_every)
    the_plan = spec if isinstance(spec, RunPlan) else plan(spec, overrides, labels=labels, initial_state=initial_state, allow_code=allow_code)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(the_plan.config)
    the_plan.check_disk(run_dir)
    with threads_of(the_plan.repeats.environment.numba_threads if the_plan.repeats is not None else None):
        sim = the_plan.simulation()
        lock, book = open_new(the_plan, run_dir, overwrite=overwrite, command=command)
        try:
            supervise(run_dir, sim, the_plan.resolved, book, None, checkpoint_every, progress, console)
        finally:
            lock.release()
    return open_run(run_dir)


def open_new(
    the_plan: RunPlan, run_dir: Path, *, overwrite: bool = False, command: str | None = None, batch: Batch | None = None
) -> tuple[RunLock, StatusBook]:
    """Make ``run_dir`` ready for a new run of ``the_plan``, lock it, and write its manifest (status
    ``running``), its configuration and (for a file set-up) its initial state.

    Parameters
    ----------
    overwrite, command
        As for :func:`start`.
    batch : Batch, optional
        For a member of a batched ensemble: its group and slot, recorded in the manifest.

    Returns
    -------
    lock : RunLock
        Held; release it when the run stops.
    book : StatusBook
        The run's manifest, through which its status changes.

    Raises
    ------
    RunFolderError
        As for :func:`start`.
    """
    lock = _prepare_folder(run_dir, overwrite, the_plan)
    try:
        return lock, StatusBook(run_dir, _write_run_files(run_dir, the_plan, command, batch))
    except BaseException:
        lock.release()
        raise


def lock_folder(run_dir: Path) -> RunLock:
    """Lock a run folder for writing.

    Raises
    ------
    RunFolderError
        If another process holds it.
    """
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise RunFolderError(f"{run_dir} is in use by another powdercloud process; wait for it or stop it")
    return lock


def _prepare_folder(run_dir: Path, overwrite: bool, the_plan: RunPlan) -> RunLock:
    """Make ``run_dir`` ready for a new run and lock it: refuse to replace a run unless asked, check it is
    writable, remove the old run's files under the lock (``overwrite``)."""
    if run_dir.is_symlink() and not run_dir.exists():
        raise RunFolderError(
            f"output folder {run_dir} is a broken symbolic link (to {os.readlink(run_dir)}); remove it, or choose another folder with --out"
        )
    if run_dir.exists() and not run_dir.is_dir():
        raise RunFolderError(f"output folder {run_dir} exists and is not a folder; choose another with --out")
    ours = [p for p in run_dir.glob("*") if p.name in RUN_FILES or p.name.startswith("initial_state")] if run_dir.is_dir() else []
    if ours and not overwrite:
        state = "a run"
        with contextlib.suppress(RunFolderError):
            state = f"a {read_manifest(run_dir).status.state} run"
        cont = "" if state == "a finished run" else f"continue it with --resume {run_dir}, "
        raise RunFolderError(f"{run_dir} already holds {state}; {cont}replace it with --overwrite, or choose another folder with --out")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".write-test-{os.getpid()}"
        probe.write_bytes(b"ok")
        probe.unlink()
    except OSError as exc:
        raise RunFolderError(f"output folder {run_dir} is not writable ({exc.strerror or exc}); choose another with --out") from None
    lock = lock_folder(run_dir)
    if ours:
        try:
            for p in ours:
                p.unlink()
            remove_temporaries(run_dir)
        except BaseException:
            lock.release()
            raise
        log.info("removed the previous run in %s (--overwrite)", run_dir)
    resolved = the_plan.resolved
    need = kept_frames(resolved.n_frames + 1, resolved.trajectory_every, resolved.n_frames) * the_plan.configuration.n * 6 * 8 * 1.1
    free = shutil.disk_usage(run_dir).free
    if free < need:
        log.warning(
            "only %.3g MB free in %s; the trajectory needs about %.3g MB (the run stops cleanly if the disk fills)", free / 1e6, run_dir, need / 1e6
        )
    return lock


def _write_run_files(run_dir: Path, the_plan: RunPlan, command: str | None, batch: Batch | None) -> Manifest:
    """Write manifest.json, config.toml and (for a file set-up) the copy of the initial state."""
    resolved = the_plan.resolved
    config = resolved.config
    setup = config.setup
    if setup.name == "file":
        src = config.state_path
        copy = run_dir / f"initial_state{src.suffix or '.txt'}"
        atomic_write(copy, the_plan.state_file if the_plan.state_file is not None else src.read_bytes())
        config = config.model_copy(update={"setup": setup.model_copy(update={"path": copy.name})})
        resolved = dataclasses.replace(resolved, config=config)
    manifest = Manifest.new(
        resolved, the_plan.configuration, run_dir, command=command, observable_columns=OBSERVABLE_COLUMNS, repeats=the_plan.repeats, batch=batch
    )
    write_manifest(run_dir, manifest)
    _write_config(run_dir, config)
    return manifest


def _write_config(run_dir: Path, config) -> None:
    """config.toml: the run's resolved configuration, from which ``powdercloud run`` repeats it."""
    header = f"powdercloud run configuration, resolved ({now()}).\nRepeat this run with: powdercloud run {run_dir / CONFIG} --out NEW_DIR"
    atomic_write(run_dir / CONFIG, dump_config(config, header=header).encode())


# ----------------------------------------------------------------------------- resuming


def resume(
    run_dir: str | os.PathLike,
    *,
    t_end_ms: float | None = None,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    console: Any = None,
    allow_code: Collection[str] = (),
) -> Run:
    """Continue an interrupted run from its newest intact checkpoint to its end, bit for bit; with
    ``t_end_ms``, extend a run (finished or not) to that later end [ms].

    A finished run is returned as it is, unless its files end before its end (a status that claims
    more than its files hold, :mod:`~.integrity`): then it continues from its newest checkpoint.  Files written after the checkpoint (frames, table rows)
    are dropped and recomputed.  With no checkpoint yet, the run starts again from t = 0.  An extended
    run continues from the checkpoint written at its old end on the same frame grid, so it is the
    run it would have been had it been started with the later end, frame for frame; its manifest and
    config.toml then say the new end.

    The forces of a run that names code outside powdercloud need the permission it was started with
    (``allow_code``), and their modules' source must be the one recorded at its start.

    Raises
    ------
    RunFolderError
        If the folder is not a run, is in use, or its run failed; if ``t_end_ms`` is not later than
        the run's end, or the run is a batched ensemble's member or was thinned.
    CheckpointError
        If every checkpoint is damaged, or one belongs to another run.
    RunInterrupted, RunFailed
        As for :func:`start`.
    """
    _check_interval(checkpoint_every)
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        what = "a file; give the folder that holds it" if run_dir.exists() else "no such folder; give the folder of an interrupted run"
        raise RunFolderError(f"--resume {run_dir}: {what}")
    lock = lock_folder(run_dir)  # one lock, taken before anything is read, held to the end
    try:
        manifest = read_manifest(run_dir)
        if manifest.status.state == "failed":
            raise RunFolderError(
                f"the run in {run_dir} failed ({manifest.status.message or 'see run.log'}); continuing it would fail the same "
                "way; start it again with other settings (e.g. a smaller --dt) in a new folder"
            )
        if t_end_ms is not None:
            manifest = _extend(run_dir, manifest, t_end_ms, allow_code)
        remove_temporaries(run_dir)
        folder = check_folder(run_dir, manifest)  # one reading of the files, for the decision and the restart
        if manifest.status.state == "finished":
            if not folder.problems:
                log.info("%s: the run is already finished; nothing to do", run_dir)
                return open_run(run_dir)
            if not folder.claims_more_than_its_files:
                raise RunFolderError(f"{run_dir}: {folder.problems[0]}")
            log.warning("%s: the status says finished, but its files end earlier; continuing it from its newest checkpoint", run_dir)
        resolved, point = resume_point(run_dir, manifest, folder, allow_code)
        # the checkpoint's count (checksummed and tied to the manifest), else the run's start's
        with threads_of(point.threads or manifest.environment.numba_threads):
            try:
                sim = Simulation(point.configuration, resolved.params, resolved.method, resolved.forces)
                if point.state is not None:
                    sim.restore(point.state)
            except (ValueError, KeyError, TypeError) as exc:  # a manifest or a checkpoint edited into values the engine refuses
                raise RunFolderError(
                    f"{run_dir}: its manifest and checkpoint give settings the engine refuses ({exc}); repeat the run "
                    f"from its record, or start it again in a new folder: {repeat_command(run_dir)}"
                ) from None
            book = StatusBook(run_dir, manifest)
            book.write(manifest.status.resume())
            supervise(run_dir, sim, resolved, book, point.progress, checkpoint_every, progress, console)
    finally:
        lock.release()
    return open_run(run_dir)


def _extend(run_dir: Path, manifest: Manifest, t_end_ms: Any, allow_code: Collection[str]) -> Manifest:
    """The run in ``run_dir`` (locked by the caller) given the later end ``t_end_ms`` [ms]: its
    manifest and config.toml rewritten (unchanged if the end is its own)."""
    try:
        t_end_ms = float(t_end_ms)
    except (TypeError, ValueError):
        raise RunFolderError(f"{run_dir}: t_end_ms = {t_end_ms!r} is not a time in ms; give a number, e.g. t_end_ms=2.0") from None
    end = manifest.config.t_end_ms
    if t_end_ms == end:
        return manifest
    if not (math.isfinite(t_end_ms) and t_end_ms > end):
        raise RunFolderError(
            f"{run_dir}: t_end_ms = {t_end_ms:g} is not later than the run's end ({end:g} ms); a run is extended, "
            "never shortened (its frames up to any earlier time are in its trajectory already)"
        )
    if manifest.batch is not None or manifest.thinned:
        why = "is a member of a batched ensemble, computed with its group" if manifest.batch else "had its trajectory thinned"
        raise RunFolderError(
            f"{run_dir} {why}, so it cannot be extended frame for frame; repeat it with the later end in a new "
            f"folder: powdercloud run {run_dir / MANIFEST} --t-end-ms {t_end_ms:g} --out NEW_DIR"
        )
    config = manifest.config.model_copy(update={"run": manifest.config.run.model_copy(update={"t_end_ms": t_end_ms})})
    try:
        resolved = resolve(manifest.model_copy(update={"config": config}).config_in(run_dir, recorded_options=True), allow_code=allow_code)
    except ConfigError as exc:
        raise RunFolderError(f"{run_dir}: cannot extend the run to t = {t_end_ms:g} ms: {exc}") from None
    extended = manifest.extended_to(config, ResolvedRecord.of(resolved))
    write_manifest(run_dir, extended)
    _write_config(run_dir, config)
    log.info("%s: extended from t = %g ms to %g ms", run_dir, end, t_end_ms)
    return extended
