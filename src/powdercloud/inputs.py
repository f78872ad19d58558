"""Reading the files people send each other: configurations, ensemble specifications, initial-state
files, manifests and checkpoints.

Opening one must be as safe as opening a data file.  :func:`read_input` reads only a regular file
(a FIFO, a device such as ``/dev/zero`` or a socket would block a reader or never end), opened
without blocking and checked on the open descriptor, so that the check and the read concern the same
file; and it reads no more than a stated size, so that no file exhausts the memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["InputError", "read_input", "TEXT_LIMIT", "STATE_LIMIT"]

TEXT_LIMIT = 16 * 2**20
"""The most bytes a configuration, an ensemble specification or a manifest is read to (16 MiB)."""

STATE_LIMIT = 4 * 2**30
"""The most bytes an initial-state file is read to (4 GiB, some 10^8 particles)."""

_KINDS = {
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
    stat.S_IFDIR: "a folder",
}


class InputError(OSError):
    """A file that is not read: not a regular file, or larger than its kind may be."""


def read_input(path: str | os.PathLike, what: str, limit: int | None = TEXT_LIMIT) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Parameters
    ----------
    path : path
    what : str
        What the file is, for the message ("config file", "checkpoint", ...).
    limit : int or None
        The most bytes it may have (None: no bound).

    Raises
    ------
    InputError
        If it is not a regular file, or larger than ``limit``; naming the file and what to do.
    OSError
        If it cannot be opened (missing, no permission).
    """
    path = Path(path)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
            raise InputError(f"{what} {path} is {kind}, not a file; it is not read: give a regular file")
        if limit is not None and info.st_size > limit:
            raise InputError(f"{what} {path} has {info.st_size} bytes, more than a {what} may have ({limit}); it is not read")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read() if limit is None else fh.read(limit + 1)
    finally:
        os.close(fd)
    if limit is not None and len(data) > limit:
        raise InputError(f"{what} {path} grew past {limit} bytes while it was read; it is not read")
    return data
