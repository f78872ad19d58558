"""Runs as a library: start, resume and inspect run folders from Python.

=========================  ==========================================================================
:func:`plan`               resolve a run and build its initial state, writing nothing
:func:`start`              write a run folder and run it to its end
:func:`resume`             continue an interrupted run from its newest intact checkpoint, bit for bit
:func:`open_run`           a :class:`Run`: status, manifest, parameters, observables, trajectory
:func:`thin`               keep every k-th frame of a run's trajectory (large N), and go on so
=========================  ==========================================================================

One module per concern: :mod:`.files` (layout, atomic files, the lock), :mod:`.checkpoint`,
:mod:`.trajectory` (GSD), :mod:`.observables`, :mod:`.manifest`, :mod:`.recorder` (the frame
writer), :mod:`.session` (the lifecycle), :mod:`.run` (reading), :mod:`.thinning`, :mod:`.errors`.
"""

from __future__ import annotations

from .errors import CheckpointError, RunError, RunFailed, RunFolderError, RunInterrupted
from .run import STATES, Run, open_run
from .session import DEFAULT_CHECKPOINT_EVERY, RunPlan, default_run_dir, plan, resume, start
from .thinning import thin
from .trajectory import read_run

__all__ = [
    "plan",
    "start",
    "resume",
    "open_run",
    "thin",
    "read_run",
    "default_run_dir",
    "Run",
    "RunPlan",
    "STATES",
    "DEFAULT_CHECKPOINT_EVERY",
    "RunError",
    "RunFolderError",
    "CheckpointError",
    "RunInterrupted",
    "RunFailed",
]
