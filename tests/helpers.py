"""Helpers shared by the command-line and restart tests: invoking the CLI, reading GSD files
chunk by chunk, and injecting faults."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import gsd.fl
from typer.testing import CliRunner

from powdercloud.cli import app
from powdercloud.runs import trajectory as rt


def invoke(*args):
    """Run the ``powdercloud`` command in-process with typer's runner."""
    return CliRunner().invoke(app, [str(a) for a in args])


def chunks(path: Path) -> list[dict[str, bytes]]:
    """Every chunk of every frame of a GSD file, as bytes."""
    with gsd.fl.open(str(path), "r") as f:
        names = f.find_matching_chunk_names("")
        return [{n: f.read_chunk(frame=i, name=n).tobytes() for n in names if f.chunk_exists(frame=i, name=n)} for i in range(f.nframes)]


def disk_full_at_frame(monkeypatch, k: int) -> None:
    """Make the k-th GSD frame append (counting from 1) fail with ENOSPC, as a full disk would."""
    real = rt.GsdWriter.append
    count = {"n": 0}

    def append(self, frame):
        count["n"] += 1
        if count["n"] == k:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        real(self, frame)

    monkeypatch.setattr(rt.GsdWriter, "append", append)
