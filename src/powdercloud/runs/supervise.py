"""Supervising a run while it computes: signals, the run's log, the thread count, the loop, the status.

:func:`supervise` runs a prepared :class:`~powdercloud.simulation.Simulation` to its end with a
:class:`~.recorder.RunRecorder` as its writer, and keeps the manifest's status true throughout
(:class:`StatusBook`, the one place it is written): progress at each checkpoint, then ``finished``,
or ``interrupted`` (a signal, Ctrl-C, a full disk; a checkpoint is written first) or ``failed``
(:class:`~powdercloud.integrators.SimulationError`).  Its parts serve any loop that writes runs:
a :class:`Recording` per run (its recorder, its status and the ends of its session) and
:func:`ending`, which records how a session of one or many runs stopped (the batched executor,
:mod:`powdercloud.ensemble.batched`, writes a group of runs so).
"""

from __future__ import annotations

import contextlib
import errno
import functools
import logging
import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ..config import ResolvedRun
from ..front import front_position
from ..integrators import SimulationError
from ..progress import RunProgress
from ..simulation import Simulation
from .checkpoint import Progress
from .errors import RunError, RunFailed, RunInterrupted
from .files import RUN_LOG, FolderIdentity
from .manifest import Manifest, Status, write_manifest
from .recorder import RunRecorder

__all__ = ["StatusBook", "Recording", "StopRequested", "ending", "supervise", "threads_of", "stop_on_signals", "run_log"]

log = logging.getLogger("powdercloud")


class StatusBook:
    """A run's manifest, held while the run computes; every change of its status is written at once.

    Parameters
    ----------
    run_dir : Path
    manifest : Manifest
    """

    def __init__(self, run_dir: Path, manifest: Manifest) -> None:
        self.run_dir = run_dir
        self.manifest = manifest
        self.folder = FolderIdentity(run_dir)
        """The folder the run began in; no status is written into another."""

    @property
    def status(self) -> Status:
        return self.manifest.status

    def write(self, status: Status) -> None:
        """Record ``status`` in the manifest file (raises :class:`~.errors.RunFolderError` if the folder
        was replaced since the run began, :class:`~.files.FolderIdentity`)."""
        self.folder.check()
        self.manifest = self.manifest.with_status(status)
        write_manifest(self.run_dir, self.manifest)

    def progress(self, recorder: RunRecorder, time_unit: float) -> Status:
        """The status with the recorder's frames, simulated time [s] and wall time."""
        last = recorder.progress.front_time  # time of the last frame written
        time_s = last * time_unit if math.isfinite(last) else None
        return self.status.progress(recorder.progress.frames, time_s, recorder.wall_s, recorder.checkpoint_sha256)


class StopRequested(Exception):
    """Raised from a progress callback when a stop was requested (Ctrl-C or SIGTERM, :func:`stop_on_signals`)."""


@contextlib.contextmanager
def stop_on_signals() -> Iterator[dict]:
    """First Ctrl-C / SIGTERM: stop at the next frame. A second one: stop at once.  (Main thread only.)"""
    flag = {"stop": False}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag["stop"]:
            raise KeyboardInterrupt
        flag["stop"] = True
        log.warning("stopping after the current frame, with a checkpoint (press Ctrl-C again to stop at once)")

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def threads_of(want: int | None) -> Iterator[None]:
    """Use ``want`` numba threads while inside, the count a run's state was computed with (the
    far-field sums depend on it in the last bits); None: the machine's count."""
    import numba

    have = numba.get_num_threads()
    if not want or want == have:
        yield
        return
    if want > getattr(numba.config, "NUMBA_NUM_THREADS"):  # noqa: B009  (set at import; not in numba's stubs)
        log.warning("the original run used %d threads and this machine allows %d; results may differ in the last bits", want, have)
        yield
        return
    numba.set_num_threads(int(want))
    log.info("using %d threads, as the original run did", want)
    try:
        yield
    finally:
        numba.set_num_threads(have)


@contextlib.contextmanager
def run_log(run_dir: Path, member: str | None = None) -> Iterator[None]:
    """The package's log lines (info and above) also go to the run's ``run.log`` while inside.

    With ``member``, the lines logged for another member of a batch (``extra={"member": key}``) are
    left out of this one's log; the lines logged for no member in particular go to every log.
    """
    try:
        handler = logging.FileHandler(run_dir / RUN_LOG, encoding="utf-8")
    except OSError:
        yield
        return
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    if member is not None:
        handler.addFilter(lambda record: getattr(record, "member", member) == member)
    old_level = log.level
    log.addHandler(handler)
    if log.level == logging.NOTSET or log.level > logging.INFO:
        log.setLevel(logging.INFO)
    try:
        yield
    finally:
        log.removeHandler(handler)
        handler.close()
        log.setLevel(old_level)


def _best_effort(fn) -> None:
    try:
        fn()
    except Exception:  # already failing: keep the first error
        log.debug("could not save the state after the error", exc_info=True)


class Recording:
    """One run's writing while it computes: its :class:`~.recorder.RunRecorder` (opened by :meth:`open`)
    and its :class:`StatusBook`, and the ends of a session, each recorded in the status once.

    Parameters
    ----------
    book : StatusBook
    time_unit : float
        mu a_p / k_n [s].
    """

    def __init__(self, book: StatusBook, time_unit: float) -> None:
        self.book = book
        self.time_unit = time_unit
        self.recorder: RunRecorder | None = None
        self.ended = False
        """Whether the session's end (finished, interrupted, failed) is recorded."""
        self._status_at = -1
        self._closed = False

    def open(self, sim: Any, resolved: ResolvedRun, resume_at: Progress | None, checkpoint_every: float) -> RunRecorder:
        """Open the run's files for ``sim`` (a :class:`~powdercloud.simulation.Simulation`, or what offers
        its writers the same) and return the recorder, the run's writer.

        Parameters
        ----------
        checkpoint_every : float
            Wall-clock seconds between the recorder's own checkpoints (``math.inf``: only when asked).
        """
        front = functools.partial(front_position, radii=sim.config.radii, plane=sim.config.plane)
        self.recorder = RunRecorder(
            self.book.run_dir,
            sim,
            self.book.manifest.run_id,
            checkpoint_every,
            front,
            resume=resume_at,
            trajectory_every=resolved.trajectory_every,
            last_frame=resolved.n_frames,
            folder=self.book.folder,
        )
        self._status_at = self.recorder.checkpointed_frames
        return self.recorder

    @property
    def frames(self) -> int:
        """Frames written (t = 0 included)."""
        return self.recorder.progress.frames if self.recorder is not None else 0

    @property
    def time_ms(self) -> float:
        """Simulated time of the last frame written [ms] (0 before the first)."""
        t = self.recorder.progress.front_time if self.recorder is not None else math.nan
        return t * self.time_unit * 1e3 if math.isfinite(t) else 0.0

    def after_frame(self) -> None:
        """Stop if the run's folder was replaced; show watchers the progress when a checkpoint was
        written since the last call."""
        self.book.folder.check()
        if self.recorder is not None and self.recorder.checkpointed_frames != self._status_at:
            self._status_at = self.recorder.checkpointed_frames
            self.book.write(self.book.progress(self.recorder, self.time_unit))

    def checkpoint(self) -> None:
        """Write a checkpoint of the last frame (:meth:`~.recorder.RunRecorder.checkpoint`)."""
        assert self.recorder is not None, "checkpoint() after open()"
        self.recorder.checkpoint()

    def stop(self, change: Callable[[Status], Status]) -> None:
        """Checkpoint what was computed, then record the status ``change`` makes of the progress (both
        best effort: the session is already ending on an error); nothing if the end is recorded."""
        if self.ended:
            return
        self.ended = True
        if self.recorder is None:
            _best_effort(lambda: self.book.write(change(self.book.status)))
            return
        _best_effort(self.recorder.checkpoint)
        _best_effort(lambda: self.book.write(change(self.book.progress(self.recorder, self.time_unit))))

    def finish(self) -> None:
        """Record the end: status ``finished`` with the last frame's progress (after :meth:`close`)."""
        assert self.recorder is not None, "finish() after open()"
        self.ended = True
        self.book.write(self.book.progress(self.recorder, self.time_unit).finish())

    def close(self) -> None:
        """Close the run's files (once)."""
        if self.recorder is not None and not self._closed:
            self._closed = True
            self.recorder.close()


@contextlib.contextmanager
def ending(recordings: Sequence[Recording], bar: RunProgress, subject: str, where: Path, hint: str) -> Iterator[None]:
    """Record how a session ends in every recording not ended yet, should it stop early, and close them.

    A stop (:class:`StopRequested`, Ctrl-C) records ``interrupted`` and raises
    :class:`~.errors.RunInterrupted`; a :class:`~powdercloud.integrators.SimulationError` records
    ``failed`` and raises :class:`~.errors.RunFailed`; a failed write (a full disk) records
    ``interrupted`` and raises :class:`~.errors.RunError`; anything else records ``interrupted``
    (internal error) and goes on.  Each recording checkpoints what it computed first.

    Parameters
    ----------
    recordings : sequence of Recording
    bar : RunProgress
        Stopped first.
    subject : str
        What is written, for the messages (``the run in DIR``).
    where : Path
        The folder to name (:attr:`~.errors.RunInterrupted.run_dir`).
    hint : str
        How to go on (``continue it with: ...``).
    """

    def stop_all(change: Callable[[Status], Status]) -> None:
        bar.stop()
        for r in recordings:
            r.stop(change)

    try:
        yield
    except (StopRequested, KeyboardInterrupt):
        stop_all(lambda s: s.interrupt("stopped by the user or a signal"))
        t = max((r.time_ms for r in recordings), default=0.0)
        raise RunInterrupted(f"interrupted at t = {t:.4g} ms; {hint}", str(where)) from None
    except SimulationError as exc:
        why = str(exc)
        stop_all(lambda s: s.fail(why))
        t = max((r.time_ms for r in recordings), default=0.0)
        raise RunFailed(f"the run failed at t = {t:.4g} ms: {exc}; the frames before it are in {where}") from None
    except OSError as exc:
        reason = f"{exc.strerror or exc}"
        stop_all(lambda s: s.interrupt(reason))
        what = f" ({exc.filename})" if exc.filename else ""
        if exc.errno == errno.ENOSPC:
            raise RunError(f"no space left on device while writing {subject}{what}; free some space, then {hint}") from None
        raise RunError(f"writing {subject} failed{what}: {reason}; fix that, then {hint}") from None
    except BaseException:
        stop_all(lambda s: s.interrupt("internal error"))
        raise
    finally:
        for r in recordings:
            r.close()


def supervise(
    run_dir: Path,
    sim: Simulation,
    resolved: ResolvedRun,
    book: StatusBook,
    resume_at: Progress | None,
    checkpoint_every: float,
    show_progress: bool,
    console: Any,
) -> None:
    """Run ``sim`` to t_end writing frames and checkpoints, and record the outcome in the manifest.

    Raises
    ------
    RunInterrupted
        After a signal or Ctrl-C (status ``interrupted``, a checkpoint written).
    RunFailed
        If the physics became unstable (status ``failed``).
    RunError
        If writing failed (a full disk: status ``interrupted``, resumable).
    """
    tu = resolved.params.time_unit
    t_end_ms = resolved.config.t_end_ms
    bar = RunProgress(t_end_ms, quiet=not show_progress, console=console)
    recording = Recording(book, tu)
    with run_log(run_dir):
        with (
            ending([recording], bar, f"the run in {run_dir}", run_dir, f"continue it with: powdercloud run --resume {run_dir}"),
            stop_on_signals() as flag,
        ):
            recorder = recording.open(sim, resolved, resume_at, checkpoint_every)
            log.info("running %s, N = %d, to t = %g ms; writing %s", resolved.config.setup.name, sim.config.n, t_end_ms, run_dir)
            bar.start(sim.time * tu * 1e3, sim.step)

            def on_frame(t: float) -> None:
                bar.update(t * tu * 1e3, sim.step)
                recording.after_frame()  # a checkpoint: show watchers the progress
                if flag["stop"]:
                    raise StopRequested

            sim.run(resolved.t_end, resolved.frame_interval, writers=[recorder], progress=on_frame)
            bar.stop()
            recording.checkpoint()
        recording.finish()
        log.info("finished %s: %d frames to t = %g ms", run_dir, recording.frames, t_end_ms)
