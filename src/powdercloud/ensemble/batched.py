"""The batched executor: an ensemble's replicas advanced together in one JAX program, each written to its
own run folder.

``[ensemble] executor = "batched"`` (or ``powdercloud ensemble SPEC.toml --executor batched``) runs the
ensemble's groups (:meth:`~.spec.EnsembleSpec.groups`: members equal but for their seed and replica)
one after the other, each as one :class:`~powdercloud.batched.ReplicaBatch` on JAX's default device (a
GPU where there is one).  Every member is an ordinary run folder, ``<ensemble>/<case>/r<k>``, written by
the runs' own code (:func:`~powdercloud.runs.session.open_new` and
:func:`~powdercloud.runs.continuation.resume_point`, a :class:`~powdercloud.runs.supervise.Recording` with its
recorder, the manifest's one writer): ``powdercloud info``, ``analyze`` and
:func:`~powdercloud.runs.open_run` read it as any run, and its manifest's
:class:`~powdercloud.runs.records.Batch` record names its group and slot.

Slots: a group is computed at its full size whatever its members' states, member k in slot k.  A
slot's arithmetic does not depend on the others, so a member resumed from its checkpoint goes on bit
for bit while the others have finished, failed or stand at other frames: each slot advances from its
own frame, and one at its end stops while the others go on.  A slot whose member is not running
computes a copy of one that is, and its results are dropped.

Checkpoints: the running members of a group write one at the same frame every ``checkpoint_every``
seconds of wall time (at the next frame), at the end, and when the session stops (Ctrl-C, SIGTERM, a
full disk).  Running the same ensemble again resumes every unfinished member from its checkpoint.  A
member that becomes unphysical is marked ``failed`` in its own manifest; the others go on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..batched import Replica, ReplicaBatch
from ..config import ConfigError, ResolvedRun
from ..progress import RunProgress
from ..runs import DEFAULT_CHECKPOINT_EVERY, RunFolderError, open_run, plan
from ..runs.checkpoint import Progress
from ..runs.continuation import resume_point
from ..runs.files import MANIFEST, RunLock
from ..runs.manifest import Batch
from ..runs.session import lock_folder, open_new
from ..runs.supervise import Recording, StatusBook, StopRequested, ending, run_log, stop_on_signals
from .folder import members_to_do, record_errors
from .spec import EnsembleSpec, Member
from .status import EnsembleStatus, ensemble_status

__all__ = ["run_batched"]

log = logging.getLogger("powdercloud")


@dataclasses.dataclass(frozen=True)
class _Slot:
    """A running member of a group: its folder (held), its resolved run, its replica and its recording."""

    member: Member
    folder: Path
    lock: RunLock
    resolved: ResolvedRun
    replica: Replica
    resume_at: Progress | None
    recording: Recording


def run_batched(
    spec: EnsembleSpec,
    out_dir: str | os.PathLike,
    *,
    progress: bool = False,
    console: Any = None,
    after: Callable | None = None,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    only: Collection[str] | None = None,
) -> EnsembleStatus:
    """Run the members of ``spec`` in ``out_dir`` group by group, each group in one JAX program, and
    return how the ensemble ends.

    Parameters
    ----------
    spec : EnsembleSpec
        Run with executor ``"batched"`` (it must batch: :meth:`~.spec.EnsembleSpec.groups`).
    out_dir : path
        The ensemble's folder, as for :func:`~.execute.run_ensemble`; running again continues it.
    progress : bool
        Show each group's progress (a bar on a terminal, log lines elsewhere).
    console : rich.console.Console, optional
        Where the bar goes (default standard error).
    after : callable, optional
        ``after(run, member)`` on every member of this session that is finished.
    checkpoint_every : float
        Wall-clock seconds between a group's checkpoints, >= 0 (at the next frame; 0: every frame).
    only : collection of str, optional
        As for :func:`~.execute.run_ensemble`.

    Raises
    ------
    EnsembleSpecError
        If the ensemble does not batch.
    RunInterrupted
        After a signal or Ctrl-C: the running members are ``interrupted``, each with a checkpoint;
        run the same ensemble again to continue.
    RunError
        If writing failed (a full disk), or a member's folder is in use or was not written by its group.
    """
    if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
        raise ConfigError(f"checkpoint interval {checkpoint_every!r}: must be >= 0 seconds; give e.g. 60")
    spec = dataclasses.replace(spec, executor="batched")
    root = Path(out_dir)
    groups = spec.groups()
    todo = {m.key for m in members_to_do(spec, root, max(len(g) for g in groups), only)}
    log.info("ensemble %s: %d runs, %d to do, in %d batched group(s)", spec.name, sum(map(len, groups)), len(todo), len(groups))
    errors: dict[str, str] = {}
    for group in groups:
        if todo.isdisjoint(m.key for m in group):
            continue
        _run_group(root, spec.base, group, todo, errors, checkpoint_every, progress, console)
        for m in group:
            if after is not None and m.key in todo and (run := open_run(root / m.key)).state == "finished":
                after(run, m)
    final = ensemble_status(root)
    record_errors(root, errors)
    return final


def _run_group(
    root: Path,
    base: Mapping[str, Any],
    group: Sequence[Member],
    todo: Collection[str],
    errors: dict[str, str],
    checkpoint_every: float,
    show_progress: bool,
    console: Any,
) -> None:
    """Bring the members of ``group`` that are in ``todo`` to their end, in one batch of the group's size."""
    keys = tuple(m.key for m in group)
    slots: list[_Slot | None] = []
    try:
        try:
            for k, m in enumerate(group):
                slots.append(_open(root / m.key, base, m, Batch(group=keys, slot=k), errors) if m.key in todo else None)
        except BaseException:  # a member could not be opened (in use, Ctrl-C): those opened before it did not begin
            for s in slots:
                if s is not None:
                    s.recording.stop(lambda status: status.interrupt("its group stopped before it began"))
            raise
        if any(slots):
            _compute(root, slots, errors, checkpoint_every, show_progress, console)
    finally:
        for s in slots:
            if s is not None:
                s.lock.release()


def _open(folder: Path, base: Mapping[str, Any], m: Member, batch: Batch, errors: dict[str, str]) -> _Slot | None:
    """The member's slot, its folder started or reopened where it stands; None if it is done (a failed
    one's message goes to ``errors``)."""
    if not (folder / MANIFEST).exists():
        the_plan = plan(dict(base), m.overrides)
        lock, book = open_new(the_plan, folder, batch=batch)
        resolved = the_plan.resolved
        return _Slot(m, folder, lock, resolved, Replica(the_plan.configuration, resolved.params), None, Recording(book, resolved.params.time_unit))
    run = open_run(folder)
    if run.state == "failed":
        errors[m.key] = run.message or "failed"
    if run.state in ("finished", "failed"):
        return None
    manifest = run.manifest
    if manifest.batch != batch:
        raise RunFolderError(
            f"{folder} was not started in slot {batch.slot} of its group by the batched executor, so it cannot go on there "
            f"bit for bit; continue it alone with: powdercloud run --resume {folder}"
        )
    lock = lock_folder(folder)
    try:
        resolved, point = resume_point(folder, manifest)
        replica = Replica(point.configuration, resolved.params)
        if point.state is not None:
            try:
                replica.restore(point.state)
            except ValueError as exc:
                raise RunFolderError(f"{folder}: {exc}; continue it alone with: powdercloud run --resume {folder}") from None
        book = StatusBook(folder, manifest)
        book.write(manifest.status.resume())
    except BaseException:
        lock.release()
        raise
    return _Slot(m, folder, lock, resolved, replica, point.progress, Recording(book, resolved.params.time_unit))


def _compute(root: Path, slots: Sequence[_Slot | None], errors: dict[str, str], checkpoint_every: float, show_progress: bool, console: Any) -> None:
    """Compute a group's batch to its end, writing every running member's frames, checkpoints and status."""
    running = [s for s in slots if s is not None]
    resolved = running[0].resolved  # the same for every member but the seed and replica
    tu = resolved.params.time_unit
    t_end_ms = resolved.config.t_end_ms
    if resolved.steps_per_frame is None:
        raise ValueError("the batched engine needs a fixed step (explicit Euler)")
    batch = ReplicaBatch(
        [None if s is None else s.replica for s in slots],
        kernel=resolved.config.run.kernel,
        frame_interval=resolved.frame_interval,
        steps=resolved.steps_per_frame,
        tile=resolved.backend_options.get("tile"),
    )
    bar = RunProgress(t_end_ms, quiet=not show_progress, console=console)
    step = lambda: max(s.replica.step for s in running)  # noqa: E731
    with contextlib.ExitStack() as logs:
        for s in running:
            logs.enter_context(run_log(s.folder, member=s.member.key))
        with (
            ending([s.recording for s in running], bar, f"the ensemble in {root}", root, "run the same ensemble again to continue it"),
            stop_on_signals() as flag,
        ):
            writers = [[] if s is None else [s.recording.open(s.replica, s.resolved, s.resume_at, math.inf)] for s in slots]
            for s in running:
                log.info(
                    "running %s, N = %d, to t = %g ms, batched with %d slot(s) on %s; writing %s",
                    s.member.key,
                    s.replica.config.n,
                    t_end_ms,
                    len(slots),
                    batch.platform,
                    s.folder,
                    extra={"member": s.member.key},
                )
            bar.start(min(s.replica.time for s in running) * tu * 1e3, step())
            last = time.monotonic()

            def on_frame(t: float) -> None:
                nonlocal last
                bar.update(t * tu * 1e3, step())
                going = [s for s in running if not s.recording.ended]
                if time.monotonic() - last >= checkpoint_every:
                    for s in going:
                        s.recording.checkpoint()
                    last = time.monotonic()
                for s in going:
                    s.recording.after_frame()  # a checkpoint: show watchers the progress
                if flag["stop"]:
                    raise StopRequested

            def on_failure(k: int, message: str) -> None:
                s = slots[k]
                assert s is not None
                s.recording.stop(lambda status: status.fail(message))
                s.recording.close()
                errors[s.member.key] = message
                log.error("%s failed: %s; the frames before it are kept", s.member.key, message, extra={"member": s.member.key})

            batch.run(resolved.t_end, writers, progress=on_frame, failed=on_failure)
            bar.stop()
            for s in running:
                if not s.recording.ended:
                    s.recording.checkpoint()
        for s in running:
            if not s.recording.ended:
                s.recording.finish()
                log.info("finished %s: %d frames to t = %g ms", s.folder, s.recording.frames, t_end_ms, extra={"member": s.member.key})
