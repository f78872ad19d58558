"""Running an ensemble on Dask distributed: one task per member, on a LocalCluster or any scheduler
(:func:`run_ensemble` hands a batched ensemble to :func:`~.batched.run_batched` instead).

Every member is an ordinary run folder (:mod:`powdercloud.runs`) under the ensemble's folder, so
the ensemble inherits what runs guarantee: a finished member is skipped, an interrupted one
(its worker killed, the machine rebooted) resumes from its checkpoint bit for bit, and a folder is
locked while a process writes it, so no member runs twice at once.  Tasks that raise are retried;
a member that still fails is reported, never dropped.

Thread pinning: each task sets numba to ``threads_per_run`` threads (the far-field sums depend on
the thread count in the last bits, so a member equals the same run made alone with that count),
and the default LocalCluster has one single-threaded worker process per run slot with the
BLAS/OpenMP pools pinned to one thread.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import threading
import time
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import Any

from ..runs import DEFAULT_CHECKPOINT_EVERY, RunFailed, RunFolderError, open_run, resume, start
from ..runs.files import MANIFEST
from .batched import run_batched
from .folder import members_to_do, record_errors
from .spec import EnsembleSpec, Member
from .status import EnsembleStatus, ensemble_status

__all__ = ["run_member", "run_ensemble", "local_cluster", "default_slots", "connect", "SchedulerError"]

log = logging.getLogger("powdercloud")

LOCK_WAIT_S = 600.0
"""How long a task waits for a member folder locked by another process before it gives up [s]."""


def default_slots(threads_per_run: int = 1) -> int:
    """Run slots on this machine: its cores (those this process may use) divided by threads per run."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, cores // max(1, threads_per_run))


# ----------------------------------------------------------------------------- one member (a task)


def run_member(
    out_dir: str,
    member: Mapping[str, Any],
    base: Mapping[str, Any],
    threads_per_run: int = 1,
    after: Callable | None = None,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    allow_code: Collection[str] = (),
) -> dict[str, Any]:
    """Bring one member to its end: skip it if finished, resume it if interrupted, else start it.

    The Dask task of :func:`run_ensemble`; callable on its own.  ``after(run, member)`` is called
    on the finished run (e.g. to write a summary) and its result returned under ``"after"``.

    Returns
    -------
    dict
        ``key``, ``state`` (``finished`` or ``failed``), ``message``, ``wall_s``, ``sessions``,
        ``action`` (``skipped``, ``resumed`` or ``started``) and ``after``.
    """
    import numba

    m = Member.from_dict(member)
    folder = Path(out_dir) / m.key
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads_per_run), getattr(numba.config, "NUMBA_NUM_THREADS"))))  # noqa: B009
    try:
        return _run_member(folder, m, base, after, checkpoint_every, tuple(allow_code))
    finally:
        numba.set_num_threads(before)


def _run_member(
    folder: Path, m: Member, base: Mapping[str, Any], after: Callable | None, checkpoint_every: float, allow_code: tuple[str, ...]
) -> dict[str, Any]:
    deadline = time.monotonic() + LOCK_WAIT_S
    while True:
        try:
            action, run = _bring_to_end(folder, m, base, checkpoint_every, allow_code)
            break
        except RunFailed as exc:
            run = open_run(folder)
            return {
                "key": m.key,
                "state": "failed",
                "message": str(exc),
                "wall_s": run.status.wall_s,
                "sessions": run.status.sessions,
                "action": "failed",
                "after": None,
            }
        except RunFolderError as exc:  # another process holds the folder (a task rescheduled too early)
            if "in use by another" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(2.0)
    if run.state == "failed":
        return {
            "key": m.key,
            "state": "failed",
            "message": run.message,
            "wall_s": run.status.wall_s,
            "sessions": run.status.sessions,
            "action": action,
            "after": None,
        }
    result = after(run, m) if after is not None else None
    return {
        "key": m.key,
        "state": run.state,
        "message": None,
        "wall_s": run.status.wall_s,
        "sessions": run.status.sessions,
        "action": action,
        "after": result,
    }


def _bring_to_end(folder: Path, m: Member, base: Mapping[str, Any], checkpoint_every: float, allow_code: tuple[str, ...]):
    if (folder / MANIFEST).exists():
        run = open_run(folder)
        if run.state in ("finished", "failed"):
            return "skipped", run
        return "resumed", resume(folder, checkpoint_every=checkpoint_every, allow_code=allow_code)
    return "started", start(dict(base), folder, overrides=m.overrides, checkpoint_every=checkpoint_every, allow_code=allow_code)


# ----------------------------------------------------------------------------- the ensemble


class SchedulerError(RuntimeError):
    """No Dask scheduler answers at the address given; the message says what to do."""


SCHEDULER_TIMEOUT_S = 10.0
"""How long to wait for a scheduler that accepts the connection but does not answer [s]."""


def connect(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S):
    """A Dask client of the scheduler at ``address`` (``tcp://host:port`` or ``host:port``); an address
    where nothing listens fails at once, one that does not answer after ``timeout_s``.

    Raises
    ------
    SchedulerError
        Naming the address, what happened and the time waited.
    """
    from distributed import Client

    scheme, sep, rest = address.partition("://")
    host, _, port = (rest if sep else address).rpartition(":")
    advice = "start one (dask scheduler), or leave out --scheduler to run on a local cluster"
    if (sep and scheme not in ("tcp", "tls")) or not host or not port.isdigit():
        raise SchedulerError(
            f"--scheduler {address!r} is not a scheduler's address; give tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786), or leave it out"
        )
    if host and port.isdigit():
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
        except OSError as exc:
            raise SchedulerError(f"no Dask scheduler at {address} ({exc.strerror or exc}); {advice}") from None
    # the handshake with a listener that never answers has no timeout of its own: wait for it in a
    # daemon thread, which does not keep the process alive if it is given up on
    outcome: list[Any] = []
    thread = threading.Thread(target=lambda: outcome.append(_client_or_error(Client, address, timeout_s)), daemon=True)
    thread.start()
    thread.join(timeout_s)
    if not outcome:
        raise SchedulerError(f"the Dask scheduler at {address} did not answer within {timeout_s:g} s; {advice}")
    if isinstance(outcome[0], BaseException):
        raise SchedulerError(f"the Dask scheduler at {address} did not answer ({outcome[0]}); {advice}")
    return outcome[0]


def _client_or_error(client_class: Any, address: str, timeout_s: float) -> Any:
    try:
        return client_class(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as exc:
        return exc


def local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded worker processes, BLAS and OpenMP pools pinned to
    one thread (numba's thread count is set by each task)."""
    from distributed import LocalCluster

    # numba's thread count is set by each task (numba.set_num_threads): the workers may import numba
    # before the nanny's environment applies, and numba refuses a NUMBA_NUM_THREADS that then differs
    pinned = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, env=pinned, silence_logs=logging.ERROR)


def run_ensemble(
    spec: EnsembleSpec,
    out_dir: str | os.PathLike,
    *,
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    threads_per_run: int = 1,
    retries: int = 2,
    progress: bool = False,
    console: Any = None,
    after: Callable | None = None,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    only: Collection[str] | None = None,
    poll_s: float = 2.0,
    executor: str | None = None,
    allow_code: Collection[str] = (),
) -> EnsembleStatus:
    """Run every member of ``spec`` in ``out_dir`` on Dask (or batched), and return how the ensemble ends.

    Parameters
    ----------
    spec : EnsembleSpec
    out_dir : path
        The ensemble's folder: ``ensemble.json`` and one run folder per member (``<case>/r<k>``).
        Running again continues it (finished members are skipped).
    executor : {"dask", "batched"}, optional
        Overrides the spec's :attr:`~.spec.EnsembleSpec.executor`.  ``"batched"`` runs the members in
        groups in this process (:func:`~.batched.run_batched`, which takes ``progress``, ``console``,
        ``after``, ``checkpoint_every`` and ``only``; the Dask options do not apply to it).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``), whose workers see ``out_dir``
        under the same path.  Default: a LocalCluster sized to this machine.
    client : distributed.Client, optional
        A client to use as it is (overrides ``scheduler``).
    workers : int, optional
        Workers of the LocalCluster; default :func:`default_slots`.
    threads_per_run : int
        numba threads per member run.
    retries : int
        How often a task that raised is tried again before its member is reported failed.
    progress : bool
        Show the ensemble's progress (a bar on a terminal, log lines elsewhere).
    after : callable, optional
        ``after(run, member)`` on every finished member, in the worker (:func:`run_member`).
    checkpoint_every : float
        Wall-clock seconds between the members' checkpoints.
    only : collection of str, optional
        The member keys (``<case>/r<k>``) to bring to their end, finished or not (a finished one is
        skipped but still goes through ``after``), submitted in the order given; the others are done elsewhere (a campaign's
        summaries) and show as ``skipped`` where they have no folder.  Default every member that is
        not finished.
    poll_s : float
        Seconds between refreshes of the progress display.
    allow_code : collection of str
        Modules whose functions the spec's ``[[base.forces]]`` may name besides the built-in ones
        (:data:`powdercloud.external.BUILT_IN`); the workers import nothing else.
    """
    if executor is not None:
        spec = dataclasses.replace(spec, executor=executor)  # validated again: a batched ensemble must batch
    if spec.executor == "batched":
        if scheduler is not None or client is not None or workers is not None:
            raise ValueError("a scheduler, a client and workers are the dask executor's; the batched executor runs in this process")
        return run_batched(spec, out_dir, progress=progress, console=console, after=after, checkpoint_every=checkpoint_every, only=only)
    from distributed import Client, wait

    root = Path(out_dir)
    own_cluster = None
    if client is None:
        if scheduler is None:
            workers = workers or default_slots(threads_per_run)
            own_cluster = local_cluster(workers)
            client = Client(own_cluster)
        else:
            client = connect(scheduler)
    own_client = own_cluster is not None or scheduler is not None
    try:
        slots = max(1, sum(client.nthreads().values()))
        todo = members_to_do(spec, root, slots, only)
        total = len(spec.members())
        log.info("ensemble %s: %d runs, %d to do, on %d slot(s)", spec.name, total, len(todo), slots)
        futures = {
            client.submit(
                run_member,
                str(root),
                m.to_dict(),
                spec.base,
                threads_per_run,
                after,
                checkpoint_every,
                tuple(allow_code),
                key=f"powdercloud-{spec.name}-{m.key}",
                retries=retries,
                pure=False,
            ): m
            for m in todo
        }
        errors: dict[str, str] = {}
        reporter = _Reporter(progress, console, total)
        pending = set(futures)
        while pending:
            try:
                done, pending = wait(pending, timeout=poll_s, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished within the poll: refresh the display
                done = set()
            for f in done:
                m = futures[f]
                if f.status == "error":
                    exc = f.exception()
                    errors[m.key] = f"{type(exc).__name__}: {exc}"
                    log.error("ensemble run %s failed after %d retries: %s", m.key, retries, errors[m.key])
                else:
                    r = f.result()
                    log.info("ensemble run %s: %s (%s)", m.key, r["state"], r["action"])
                    if r["state"] == "failed":
                        errors[m.key] = r["message"] or "failed"
            reporter.update(ensemble_status(root))
        final = ensemble_status(root)
        reporter.stop(final)
        record_errors(root, errors)
        return final
    finally:
        if own_client:
            client.close()
        if own_cluster is not None:
            own_cluster.close()


class _Reporter:
    """The ensemble's progress: a rich bar on a terminal, a log line a minute elsewhere."""

    def __init__(self, show: bool, console: Any, total: int) -> None:
        from rich.console import Console

        self.show = show
        self.console = console or Console(stderr=True)
        self.bar = None
        self.next_log = time.monotonic() + 60.0
        if show and self.console.is_terminal:
            from rich.progress import BarColumn, Progress, TextColumn

            self.bar = Progress(
                TextColumn("{task.description}"), BarColumn(bar_width=24), TextColumn("{task.completed}/{task.total}"), console=self.console
            )
            self.bar.start()
            self.task = self.bar.add_task("ensemble", total=total)

    def update(self, status: EnsembleStatus) -> None:
        if not self.show:
            return
        if self.bar is not None:
            done = status.count("finished") + status.count("failed") + status.count("skipped")
            self.bar.update(self.task, completed=done, description=status.summary())
        elif time.monotonic() >= self.next_log:
            log.info("%s", status.summary())
            self.next_log = time.monotonic() + 60.0

    def stop(self, status: EnsembleStatus) -> None:
        if self.bar is not None:
            self.update(status)
            self.bar.stop()
        elif self.show:
            log.info("%s", status.summary())
