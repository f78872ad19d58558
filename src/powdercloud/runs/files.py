"""The files of a run folder, written so that a crash or a kill loses nothing: atomic replacement,
a kept previous version, removal of a killed process's temporaries, and the folder's lock.

A run folder holds::

    manifest.json         every resolved parameter (SI and dimensionless), seed, versions, command, status
    config.toml           the resolved configuration; ``powdercloud run DIR/config.toml`` repeats the run
    trajectory.gsd        one frame per frame interval, SI units (:mod:`.trajectory`)
    observables.csv       one row per frame (:mod:`.observables`)
    checkpoint.ckpt       the state at the last checkpointed frame (checksummed; :mod:`.checkpoint`)
    checkpoint.prev.ckpt  the one before it, kept in case the newest is damaged
    initial_state.*       a copy of the initial-state file, for runs started from one
    run.log               the log of every session of the run

Every file that is replaced is replaced atomically (temporary file, fsync, ``os.replace``).
"""

from __future__ import annotations

import contextlib
import errno
import os
import socket
import stat
import weakref
from pathlib import Path

from .errors import RunFolderError

__all__ = [
    "MANIFEST",
    "CONFIG",
    "TRAJECTORY",
    "OBSERVABLES",
    "CHECKPOINT",
    "CHECKPOINT_PREV",
    "RUN_LOG",
    "LOCK",
    "REJECTED",
    "RUN_FILES",
    "fsync_path",
    "replaced_atomically",
    "atomic_write",
    "keep_previous_version",
    "remove_temporaries",
    "RunLock",
    "FolderIdentity",
    "linked_files",
    "refuse_linked_files",
]

MANIFEST = "manifest.json"
CONFIG = "config.toml"
TRAJECTORY = "trajectory.gsd"
OBSERVABLES = "observables.csv"
CHECKPOINT = "checkpoint.ckpt"
CHECKPOINT_PREV = "checkpoint.prev.ckpt"
RUN_LOG = "run.log"
LOCK = ".lock"
REJECTED = ".rejected"
"""Appended to the name of a checkpoint that resume did not trust: set aside, never deleted."""
RUN_FILES = (MANIFEST, CONFIG, TRAJECTORY, OBSERVABLES, CHECKPOINT, CHECKPOINT_PREV, RUN_LOG, CHECKPOINT + REJECTED, CHECKPOINT_PREV + REJECTED)
"""The files a run writes (``--overwrite`` removes these, and ``initial_state.*``, nothing else)."""


def fsync_path(path: str | os.PathLike) -> None:
    """Flush a file's (or folder's) data to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError as exc:  # some file systems cannot fsync folders
        if exc.errno not in (errno.EINVAL, errno.EBADF, errno.EISDIR):
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def replaced_atomically(path: Path):
    """Yield a temporary path next to ``path``; on success it replaces ``path`` atomically.

    The caller writes (and fsyncs) the temporary file; then it is ``os.replace``d over ``path`` and
    the folder fsynced.  On any error (e.g. ENOSPC) the temporary file is removed and ``path`` is
    untouched.
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    fsync_path(path.parent)


def atomic_write(path: str | os.PathLike, data: bytes, keep_previous: str | os.PathLike | None = None) -> None:
    """Write ``data`` to ``path`` so that the file is either the old one or the new one, whole.

    With ``keep_previous``, the existing file is first kept under that name (:func:`keep_previous_version`).
    """
    path = Path(path)
    with replaced_atomically(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if keep_previous is not None and path.exists():
            keep_previous_version(path, Path(keep_previous))


def keep_previous_version(path: Path, previous: Path) -> None:
    """Make ``previous`` the current ``path`` while ``path`` stays in place (a hard link, renamed into
    place); where hard links are not supported, ``path`` is renamed (it is then briefly missing, and
    :func:`latest_checkpoint` falls back to ``previous``)."""
    link = previous.with_name(f".{previous.name}.link-{os.getpid()}")
    try:
        os.link(path, link)
    except OSError:
        os.replace(path, previous)
        return
    try:
        os.replace(link, previous)
    except BaseException:
        with contextlib.suppress(OSError):
            link.unlink()
        raise


def remove_temporaries(run_dir: str | os.PathLike) -> None:
    """Remove temporary files a killed process may have left in a run folder (never the run's files)."""
    for p in Path(run_dir).glob(".*"):
        if ".tmp-" in p.name or ".link-" in p.name or p.name.startswith(".write-test-"):
            with contextlib.suppress(OSError):
                p.unlink()


def linked_files(run_dir: str | os.PathLike) -> list[str]:
    """The run's files (:data:`RUN_FILES`, the lock, ``initial_state.*``) that are not its own regular
    files: symbolic links (``name -> target``: a folder that points outside itself) and FIFOs, devices
    or folders in a file's place (``name (a FIFO)``), which would block a reader."""
    run_dir = Path(run_dir)
    names = [*RUN_FILES, LOCK, *(p.name for p in run_dir.glob("initial_state*"))] if run_dir.is_dir() else []
    found = []
    for name in dict.fromkeys(names):
        try:
            mode = os.lstat(run_dir / name).st_mode
        except FileNotFoundError:
            continue
        if stat.S_ISLNK(mode):
            found.append(f"{name} -> {os.readlink(run_dir / name)}")
        elif not stat.S_ISREG(mode):
            found.append(f"{name} ({'a FIFO' if stat.S_ISFIFO(mode) else 'a folder' if stat.S_ISDIR(mode) else 'not a regular file'})")
    return found


def refuse_linked_files(run_dir: str | os.PathLike) -> None:
    """Refuse a run folder whose files are symbolic links or not regular files, before anything in it
    is opened.

    Raises
    ------
    RunFolderError
        Naming each; nothing is touched, neither the links nor their targets.
    """
    links = linked_files(run_dir)
    if links:
        raise RunFolderError(
            f"{run_dir} holds symbolic links or other non-files ({', '.join(links)}): a run folder's files must be its own "
            "regular files, so nothing in it was touched; replace each with a copy of its file, or start the run again in a new folder"
        )


class RunLock:
    """An exclusive lock on a run folder (``.lock``, flock), held while a process writes the run.

    Taking it refuses a folder whose files are symbolic links (:func:`refuse_linked_files`), and the
    lock file is opened without following a link, so that a run never writes outside its folder.
    """

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK
        self._fd: int | None = None

    def acquire(self) -> bool:
        """Take the lock; False if another process holds it.

        Raises
        ------
        RunFolderError
            If the folder's files are symbolic links.
        """
        import fcntl

        refuse_linked_files(self.run_dir)
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            if exc.errno == errno.ELOOP:  # made a link since the check
                refuse_linked_files(self.run_dir)
            raise RunFolderError(f"cannot lock {self.run_dir} ({exc.strerror or exc}); check that the folder is writable") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}@{socket.gethostname()}\n".encode())
        self._fd = fd
        return True

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def held_elsewhere(self) -> bool:
        """Whether another process holds the lock now (takes and releases it if free; never through a link)."""
        if not self.path.exists() or linked_files(self.run_dir):
            return False
        if self.acquire():
            self.release()
            return False
        return True


class FolderIdentity:
    """The identity of a run folder when a run began to write it, so that a run whose folder was
    removed and made again by another run stops rather than mix two runs' files (its open
    trajectory and table went with the old folder; the checkpoints and the manifest are written by
    path).

    The folder is held open while the object lives, so that its inode cannot be reused by a folder
    made again at once; the check compares the path's device and inode with the held folder's.

    Parameters
    ----------
    run_dir : path
        The folder, which exists.
    """

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.run_dir = Path(run_dir)
        fd = os.open(self.run_dir, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        self._fd = fd
        self._finalizer = weakref.finalize(self, os.close, fd)
        st = os.fstat(fd)
        self._id = (st.st_dev, st.st_ino)

    def moved_to(self) -> Path | None:
        """Where the held folder is now, if it was moved (renamed) rather than removed; None where it
        is where it was, was removed, or the system does not say (the path of an open folder is read
        from /proc, on Linux)."""
        try:
            now = Path(os.readlink(f"/proc/self/fd/{self._fd}"))
        except OSError:
            return None
        if now.name.endswith(" (deleted)") or now == self.run_dir.resolve():
            return None
        try:
            st = os.stat(now)
        except OSError:
            return None
        return now if (st.st_dev, st.st_ino) == self._id else None

    def check(self) -> None:
        """Raise unless the folder is still the one the run began in.

        Raises
        ------
        RunFolderError
            If it was removed, or removed and made again.
        """
        try:
            st = os.stat(self.run_dir)
            same = (st.st_dev, st.st_ino) == self._id
        except FileNotFoundError:
            same = False
        if not same:
            moved = self.moved_to()
            if moved is not None:
                raise RunFolderError(
                    f"the run folder {self.run_dir} was moved to {moved} while this run wrote it; the run stopped; "
                    f"continue it where it is now: powdercloud run --resume {moved}"
                )
            raise RunFolderError(
                f"the run folder {self.run_dir} was removed or replaced while this run wrote it; the run stopped so that "
                "two runs' files do not mix; start it again (in another folder if another run now uses this one)"
            )
