"""Runs as a library: start, resume and inspect run folders from Python.

=========================  ==========================================================================
:func:`plan`               resolve a run and build its initial state, writing nothing
:func:`start`              write a run folder and run it to its end
:func:`resume`             continue an interrupted run from its newest intact checkpoint, bit for bit
:func:`open_run`           a :class:`Run`: status, manifest, parameters, observables, trajectory
:func:`find_run_folders`   the run folders among paths (each a run, or a folder of runs)
:func:`thin`               keep every k-th frame of a run's trajectory (large N), and go on so
=========================  ==========================================================================

One module per concern: :mod:`.plan` (a run resolved, nothing written), :mod:`.session` (start
and resume a run in its folder), :mod:`.continuation` (where an interrupted run continues),
:mod:`.integrity` (the folder read once and checked against itself), :mod:`.supervise` (the loop,
signals, log, threads, the status), :mod:`.manifest` (the typed records, one reader and one
writer), :mod:`.files` (layout, atomic files, the lock, files that are not the folder's own),
:mod:`.checkpoint` (the :class:`~.checkpoint.RunCheckpoint` record), :mod:`.trajectory` (GSD),
:mod:`.observables`, :mod:`.recorder` (the frame writer), :mod:`.run` (reading), :mod:`.thinning`,
:mod:`.errors`.
"""

from __future__ import annotations

from .errors import CheckpointError, RunError, RunFailed, RunFolderError, RunInterrupted
from .manifest import Environment, Manifest, ResolvedRecord, SetupRecord, Status
from .plan import RunPlan, default_run_dir, plan
from .run import STATES, Run, find_run_folders, open_run
from .session import DEFAULT_CHECKPOINT_EVERY, resume, start
from .thinning import thin
from .trajectory import read_run

__all__ = [
    "plan",
    "start",
    "resume",
    "open_run",
    "find_run_folders",
    "thin",
    "read_run",
    "default_run_dir",
    "Run",
    "RunPlan",
    "Manifest",
    "SetupRecord",
    "ResolvedRecord",
    "Environment",
    "Status",
    "STATES",
    "DEFAULT_CHECKPOINT_EVERY",
    "RunError",
    "RunFolderError",
    "CheckpointError",
    "RunInterrupted",
    "RunFailed",
]
