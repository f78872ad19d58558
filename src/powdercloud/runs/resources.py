"""What a run needs of the machine, against what the machine has: memory before the initial state is
built, disk before anything is written.  A run that cannot fit is refused with both numbers.

The needs are estimates, measured on this project's runs (AMD EPYC, numba back end, mixed precision):

- **memory**: :data:`MEMORY_BASE` for the interpreter and the compiled kernels, and
  :data:`MEMORY_PER_PARTICLE` a particle (a circle at N = 5·10⁴ and 2·10⁵ peaked at 263 MB and
  349 MB: 0.6 kB a particle; rounded up for the packing and the RKC stages of larger runs);
- **disk**: a kept frame of the GSD trajectory takes :data:`TRAJECTORY_PER_PARTICLE` a particle
  (positions, velocities, diameters; 30.4 MB for 3 frames at N = 2·10⁵), a checkpoint
  :data:`CHECKPOINT_PER_PARTICLE` a particle (two are kept), a row of the table
  :data:`TABLE_PER_FRAME`.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from ..config import ConfigError, ResolvedRun

__all__ = ["memory_needed", "memory_available", "disk_needed", "disk_free", "check_memory", "check_disk"]

MEMORY_BASE = 300e6
"""Memory of a run besides its particles [bytes]."""
MEMORY_PER_PARTICLE = 1000.0
"""Memory a particle [bytes]."""
TRAJECTORY_PER_PARTICLE = 52.0
"""GSD bytes a particle and kept frame."""
CHECKPOINT_PER_PARTICLE = 40.0
"""Checkpoint bytes a particle."""
TABLE_PER_FRAME = 500.0
"""observables.csv bytes a frame."""


def _gb(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB"


def memory_needed(n: int) -> float:
    """Memory a run of ``n`` particles needs, about [bytes]."""
    return MEMORY_BASE + MEMORY_PER_PARTICLE * n


def memory_available() -> float | None:
    """Memory this machine can give a new process now [bytes] (Linux ``MemAvailable``, else the free
    physical pages); None where neither is known."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def disk_needed(resolved: ResolvedRun, n: int) -> float:
    """Disk a run of ``n`` particles writes, about [bytes]: its kept frames, two checkpoints, its table."""
    frames = resolved.n_frames + 1
    kept = frames // resolved.trajectory_every + 2  # every k-th frame, the first and the last
    return TRAJECTORY_PER_PARTICLE * n * min(kept, frames) + 2 * CHECKPOINT_PER_PARTICLE * n + TABLE_PER_FRAME * frames


def disk_free(path: str | os.PathLike) -> float:
    """Free bytes on the file system that holds ``path`` (or its nearest existing parent)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return float(shutil.disk_usage(p).free)


def check_memory(n: int) -> None:
    """Refuse a run of ``n`` particles that this machine's memory cannot hold.

    Raises
    ------
    ConfigError
        Naming the memory needed and the memory available.
    """
    need, have = memory_needed(n), memory_available()
    if have is not None and need > have:
        raise ConfigError(
            f"N = {n} needs about {_gb(need)} of memory and this machine has {_gb(have)} available; "
            "give fewer particles, or run it on a larger machine"
        )


def check_disk(resolved: ResolvedRun, n: int, run_dir: str | os.PathLike) -> None:
    """Refuse a run whose files would not fit on the disk of ``run_dir``.

    Raises
    ------
    ConfigError
        Naming the disk needed, the space free and what to change.
    """
    need, free = disk_needed(resolved, n), disk_free(run_dir)
    if need > free:
        raise ConfigError(
            f"the run writes about {_gb(need)} ({resolved.n_frames + 1} frames of N = {n}) and {run_dir} has "
            f"{_gb(free)} free; keep fewer frames (--trajectory-every, --frame-interval-ms) or write elsewhere (--out)"
        )
