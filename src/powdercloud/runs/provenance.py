"""Provenance of a run: the versions, the code's revision, the machine and the thread count that made
it (:class:`Environment`), and the fingerprint of its initial state."""

from __future__ import annotations

import hashlib
import platform
import socket
import subprocess
from pathlib import Path

import numpy as np
from pydantic import Field

from .records import Record

__all__ = ["Environment", "environment", "source_hash", "fingerprint"]


class Environment(Record):
    """Where and with what a run was made: versions, the code's revision, the machine, the thread count."""

    python: str | None = None
    powdercloud: str | None = None
    source_sha256: str | None = None
    numpy: str | None = None
    numba: str | None = None
    gsd: str | None = None
    scipy: str | None = None
    pydantic: str | None = None
    typer: str | None = None
    git_revision: str | None = None
    git_dirty: bool | None = None
    platform: str | None = None
    machine: str | None = None
    host: str | None = None
    numba_threads: int | None = Field(default=None, ge=1)

    def changes_from(self, other: Environment) -> list[str]:
        """``key old -> new`` for each of what decides the arithmetic (the sources, numpy, numba, Python)
        that differs from ``other``."""
        short = lambda v: v[:12] if isinstance(v, str) and len(v) > 12 else v  # noqa: E731
        keys = ("source_sha256", "numpy", "numba", "python")
        return [f"{k} {short(getattr(other, k))} -> {short(getattr(self, k))}" for k in keys if getattr(self, k) != getattr(other, k)]

    @property
    def code_text(self) -> str:
        """``powdercloud X, git REV (modified)`` in a few words."""
        rev = f", git {self.git_revision[:10]}{' (modified)' if self.git_dirty else ''}" if self.git_revision else ""
        return f"powdercloud {self.powdercloud or '?'}{rev}"


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def environment() -> Environment:
    """Versions of Python and the packages, the code's git revision, the machine and the thread count."""
    import numba

    from .. import __version__

    rev = _git("rev-parse", "HEAD")
    dirty = None
    if rev is not None:
        status = _git("status", "--porcelain")
        dirty = bool(status) if status is not None else None
    return Environment(
        python=platform.python_version(),
        powdercloud=__version__,
        source_sha256=source_hash(),
        numpy=np.__version__,
        numba=numba.__version__,
        gsd=_version("gsd"),
        scipy=_version("scipy"),
        pydantic=_version("pydantic"),
        typer=_version("typer"),
        git_revision=rev,
        git_dirty=dirty,
        platform=platform.platform(),
        machine=platform.machine(),
        host=socket.gethostname(),
        numba_threads=numba.get_num_threads(),
    )


def source_hash() -> str:
    """SHA-256 over the package's Python sources (names and contents): which code ran, with or without git."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode() + b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()


def fingerprint(positions: np.ndarray, radii: np.ndarray) -> str:
    """SHA-256 of an initial state's positions and radii (float64 bytes): whether a rebuilt state is the same."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(positions, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(radii, dtype=np.float64).tobytes())
    return h.hexdigest()
