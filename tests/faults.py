"""Fault injection shared by the tests."""

from __future__ import annotations

import errno
import os

from powdercloud import io as rio


def disk_full_at_frame(monkeypatch, k: int) -> None:
    """Make the k-th GSD frame append (counting from 1) fail with ENOSPC, as a full disk would."""
    real = rio.GsdWriter.append
    count = {"n": 0}

    def append(self, frame):
        count["n"] += 1
        if count["n"] == k:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        real(self, frame)

    monkeypatch.setattr(rio.GsdWriter, "append", append)
