"""What a run leaves on disk: trajectory (GSD), observables table, manifest and checkpoints.

A run folder holds::

    manifest.json       every resolved parameter (SI and dimensionless), seed, versions, command, status
    config.toml         the resolved configuration; ``powdercloud run DIR/config.toml`` repeats the run
    trajectory.gsd      one frame per frame interval, SI units (see :class:`GsdWriter`)
    observables.csv     one row per frame (see :data:`OBSERVABLE_COLUMNS`)
    checkpoint.ckpt     the state at the last checkpointed frame (checksummed; see :func:`write_checkpoint`)
    checkpoint.prev.ckpt  the one before it, kept in case the newest is damaged
    initial_state.*     a copy of the initial-state file, for runs started from one
    run.log             the log of every session of the run

:func:`read_run` turns a run folder back into a :class:`~powdercloud.simulation.Trajectory`.
Every file that is replaced is replaced atomically (temporary file, fsync, ``os.replace``).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import hashlib
import io as _io
import json
import logging
import math
import os
import platform
import socket
import subprocess
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from numpy.typing import NDArray

from .analysis.front import front_position
from .params import PhysicalParams
from .setups import Configuration
from .simulation import Frame, Trajectory

__all__ = [
    "MANIFEST",
    "CONFIG",
    "TRAJECTORY",
    "OBSERVABLES",
    "CHECKPOINT",
    "CHECKPOINT_PREV",
    "RUN_LOG",
    "OBSERVABLE_COLUMNS",
    "CheckpointError",
    "RunFolderError",
    "atomic_write",
    "write_checkpoint",
    "read_checkpoint",
    "latest_checkpoint",
    "GsdWriter",
    "truncate_gsd",
    "gsd_frame_count",
        "ObservablesWriter",
    "read_observables",
    "truncate_observables",
    "environment",
    "write_manifest",
    "read_manifest",
    "read_run",
    "RunRecorder",
    "RunLock",
    "remove_temporaries",
]

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"
CONFIG = "config.toml"
TRAJECTORY = "trajectory.gsd"
OBSERVABLES = "observables.csv"
CHECKPOINT = "checkpoint.ckpt"
CHECKPOINT_PREV = "checkpoint.prev.ckpt"
RUN_LOG = "run.log"
LOCK = ".lock"
RUN_FILES = (MANIFEST, CONFIG, TRAJECTORY, OBSERVABLES, CHECKPOINT, CHECKPOINT_PREV, RUN_LOG)
"""The files a run writes (``--overwrite`` removes these, and ``initial_state.*``, nothing else)."""

MANIFEST_FORMAT = "powdercloud-run"
MANIFEST_VERSION = 1
GSD_LOG = "powdercloud"
"""Prefix of the run's quantities in the GSD ``log/`` chunks."""


class CheckpointError(ValueError):
    """A checkpoint is missing, damaged or belongs to another run."""


class RunFolderError(ValueError):
    """A run folder is missing a file, or a file in it is unreadable."""


# ----------------------------------------------------------------------------- atomic files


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

    With ``keep_previous``, the existing file is first kept under that name (see :func:`_keep`).
    """
    path = Path(path)
    with replaced_atomically(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if keep_previous is not None and path.exists():
            _keep(path, Path(keep_previous))


# ----------------------------------------------------------------------------- checkpoints

_CKPT_MAGIC = b"POWDERCLOUD-CHECKPOINT 1\n"


def _pack_state(state: dict[str, Any]) -> bytes:
    """npz bytes of a dict of arrays and scalars (scalars go to a JSON ``meta`` entry)."""
    arrays: dict[str, NDArray] = {}
    meta: dict[str, Any] = {}

    def put(prefix: str, d: dict[str, Any], into: dict[str, Any]) -> None:
        for key, value in d.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                into[key] = {}
                put(f"{name}/", value, into[key])
            elif isinstance(value, np.ndarray):
                arrays[name] = value
                into[key] = {"__array__": name}
            elif isinstance(value, np.generic):
                into[key] = value.item()
            elif value is None or isinstance(value, (bool, int, float, str)):
                into[key] = value
            else:
                raise TypeError(f"cannot checkpoint {name} of type {type(value).__name__}")

    put("", state, meta)
    buf = _io.BytesIO()
    np.savez(buf, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
    return buf.getvalue()


def _unpack_state(payload: bytes) -> dict[str, Any]:
    with np.load(_io.BytesIO(payload), allow_pickle=False) as npz:
        meta = json.loads(npz["__meta__"].tobytes().decode())
        arrays = {k: npz[k] for k in npz.files if k != "__meta__"}

    def get(d: dict[str, Any]) -> dict[str, Any]:
        out = {}
        for key, value in d.items():
            if isinstance(value, dict) and set(value) == {"__array__"}:
                out[key] = arrays[value["__array__"]]
            elif isinstance(value, dict):
                out[key] = get(value)
            else:
                out[key] = value
        return out

    return get(meta)


def write_checkpoint(path: str | os.PathLike, state: dict[str, Any], keep_previous: str | os.PathLike | None = None) -> None:
    """Write a checkpoint atomically, with a SHA-256 checksum of its payload.

    Layout: the line ``POWDERCLOUD-CHECKPOINT 1``, a JSON line ``{"sha256": ..., "bytes": ...}``, then
    the payload, an ``.npz`` archive of ``state`` (arrays as entries, scalars in a JSON entry).

    Parameters
    ----------
    path : path
    state : dict
        Arrays, numbers, strings, None and nested dicts of them.
    keep_previous : path, optional
        Move the existing checkpoint there first (so one intact checkpoint always remains).
    """
    payload = _pack_state(state)
    header = json.dumps({"sha256": hashlib.sha256(payload).hexdigest(), "bytes": len(payload)}).encode() + b"\n"
    data = _CKPT_MAGIC + header + payload
    atomic_write(path, data, keep_previous)


def _keep(path: Path, previous: Path) -> None:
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


def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read and verify a checkpoint written by :func:`write_checkpoint`.

    Raises
    ------
    CheckpointError
        If the file is missing, truncated, or its checksum does not match (it is never used then).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"no checkpoint {path}") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror or exc}") from None
    if not data.startswith(_CKPT_MAGIC):
        raise CheckpointError(f"checkpoint {path} is damaged: it does not start with the checkpoint header")
    rest = data[len(_CKPT_MAGIC) :]
    line, sep, payload = rest.partition(b"\n")
    try:
        header = json.loads(line)
        expected, size = str(header["sha256"]), int(header["bytes"])
    except (ValueError, KeyError, TypeError):
        raise CheckpointError(f"checkpoint {path} is damaged: unreadable checksum line") from None
    if not sep or len(payload) != size:
        raise CheckpointError(f"checkpoint {path} is damaged: {len(payload)} payload bytes, expected {size}")
    if hashlib.sha256(payload).hexdigest() != expected:
        raise CheckpointError(f"checkpoint {path} is damaged: SHA-256 checksum mismatch")
    try:
        return _unpack_state(payload)
    except Exception as exc:  # checksum fine but content unusable: written by something else
        raise CheckpointError(f"checkpoint {path} is unreadable ({exc})") from None


def latest_checkpoint(run_dir: str | os.PathLike) -> tuple[dict[str, Any] | None, Path | None, list[str]]:
    """The newest intact checkpoint of a run folder.

    Returns
    -------
    state : dict or None
        None if there is no intact checkpoint.
    path : Path or None
        The file it came from.
    problems : list of str
        One line per checkpoint file that exists but is damaged (each is reported, never used).
    """
    run_dir = Path(run_dir)
    problems = []
    for name in (CHECKPOINT, CHECKPOINT_PREV):
        p = run_dir / name
        if not p.exists():
            continue
        try:
            return read_checkpoint(p), p, problems
        except CheckpointError as exc:
            problems.append(str(exc))
    return None, None, problems


# ----------------------------------------------------------------------------- GSD trajectory


def _to_3d(values: NDArray[np.float64], plane: str) -> NDArray[np.float64]:
    """Map plane coordinates to 3D: "xy" (x, y) -> (x, y, 0); "xz" (x, z) -> (x, 0, z)."""
    n = len(values)
    out = np.zeros((n, 3))
    if plane == "xy":
        out[:, :2] = values
    elif plane == "xz":
        out[:, 0] = values[:, 0]
        out[:, 2] = values[:, 1]
    else:
        out[:] = values
    return out


def _from_3d(values: NDArray[np.float64], plane: str) -> NDArray[np.float64]:
    if plane == "xy":
        return np.ascontiguousarray(values[:, :2])
    if plane == "xz":
        return np.ascontiguousarray(values[:, [0, 2]])
    return np.ascontiguousarray(values)


def _gsd_has_precision() -> bool:
    import inspect

    import gsd.hoomd

    try:
        return "precision" in inspect.signature(gsd.hoomd.open).parameters
    except (TypeError, ValueError):
        return False


def _open_gsd(path: Path, mode: str):
    """``gsd.hoomd.open`` writing double precision (gsd >= 4 ``precision='double'``)."""
    import gsd.hoomd

    if _gsd_has_precision():
        return gsd.hoomd.open(str(path), mode, precision="double")
    if mode != "r":
        log.warning("this gsd has no precision='double' option: the trajectory is written in single precision")
    return gsd.hoomd.open(str(path), mode)


class GsdWriter:
    """Append frames to ``trajectory.gsd`` (HOOMD schema, double precision, SI units).

    Per frame: ``configuration/step``; ``configuration/box`` (a box centred on the origin enclosing
    every particle, ``L_z = 0`` and 2 dimensions for plane "xy"); ``particles/position`` (N, 3) [m]
    with plane "xy" mapped as (x, y) -> (x, y, 0) and "xz" as (x, z) -> (x, 0, z);
    ``particles/velocity`` (N, 3) [m/s]; ``particles/diameter`` [m] (frame 0, constant); and the logs
    ``log/powdercloud/time`` [s], ``log/powdercloud/time_reduced`` [mu a_p / k_n] and
    ``log/powdercloud/max_overlap`` [m].

    Frames are flushed to the file (gsd's flush also fsyncs) at most every ``flush_every`` seconds
    of wall time, so the file is readable while the run goes on; :meth:`sync` flushes at once.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        config: Configuration,
        params: PhysicalParams,
        mode: str = "x",
        flush_every: float = 5.0,
    ) -> None:
        self.flush_every = float(flush_every)
        self._flushed = time.monotonic()
        self.path = Path(path)
        self.plane = config.plane
        self.a_p = params.a_p
        self.v_unit = params.velocity_unit
        self.t_unit = params.time_unit
        self.diameter = 2.0 * config.radii * params.a_p
        self._r_max = float(config.radii.max())
        self._traj = _open_gsd(self.path, mode)

    def append(self, frame: Frame) -> None:
        import gsd.hoomd

        pos = _to_3d(frame.positions, self.plane)
        reach = np.abs(pos).max(axis=0) + self._r_max + 1.0  # units of a_p
        box = 2.0 * reach * self.a_p
        g = gsd.hoomd.Frame()
        g.configuration.step = int(frame.step)
        if self.plane == "xy":
            box[2] = 0.0
            g.configuration.dimensions = 2
        else:
            g.configuration.dimensions = 3
        g.configuration.box = [box[0], box[1], box[2], 0.0, 0.0, 0.0]
        g.particles.N = len(pos)
        g.particles.types = ["grain"]
        g.particles.typeid = np.zeros(len(pos), dtype=np.uint32)
        g.particles.diameter = self.diameter
        g.particles.position = pos * self.a_p
        g.particles.velocity = _to_3d(frame.velocities, self.plane) * self.v_unit
        g.log[f"{GSD_LOG}/time"] = np.array([frame.time * self.t_unit])
        g.log[f"{GSD_LOG}/time_reduced"] = np.array([frame.time])
        g.log[f"{GSD_LOG}/max_overlap"] = np.array([frame.max_overlap * self.a_p])
        self._traj.append(g)
        if time.monotonic() - self._flushed >= self.flush_every:
            self.sync()

    def sync(self) -> None:
        """Write the buffered frames and fsync the file (gsd's flush does both)."""
        self._traj.flush()
        self._flushed = time.monotonic()

    def close(self) -> None:
        self._traj.close()

    def __len__(self) -> int:
        return len(self._traj)


def gsd_frame_count(path: str | os.PathLike) -> int:
    """Number of frames in a GSD file (0 if it does not exist)."""
    import gsd.fl

    path = Path(path)
    if not path.exists():
        return 0
    try:
        with gsd.fl.open(str(path), "r") as f:
            return int(f.nframes)
    except Exception as exc:
        raise RunFolderError(f"trajectory {path} is unreadable ({exc})") from None


def truncate_gsd(path: str | os.PathLike, n_frames: int) -> None:
    """Keep only the first ``n_frames`` frames of a GSD file, copying their chunks bit for bit.

    The copy is written next to the file and replaces it atomically.

    Raises
    ------
    RunFolderError
        If the file has fewer frames, or cannot be read.
    """
    import gsd.fl

    path = Path(path)
    try:
        src = gsd.fl.open(str(path), "r")
    except Exception as exc:
        raise RunFolderError(f"trajectory {path} is unreadable ({exc})") from None
    try:
        if src.nframes < n_frames:
            raise RunFolderError(f"trajectory {path} has {src.nframes} frames, fewer than the {n_frames} checkpointed")
        if src.nframes == n_frames:
            return
        names = src.find_matching_chunk_names("")
        with replaced_atomically(path) as tmp:
            with gsd.fl.open(
                str(tmp), "w", application=src.application, schema=src.schema, schema_version=list(src.schema_version)
            ) as dst:
                for f in range(n_frames):
                    for name in names:
                        if src.chunk_exists(frame=f, name=name):
                            dst.write_chunk(name, src.read_chunk(frame=f, name=name))
                    dst.end_frame()
            fsync_path(tmp)
    finally:
        src.close()


# ----------------------------------------------------------------------------- observables

OBSERVABLE_COLUMNS = (
    "time_s",
    "step",
    "front_x_m",
    "front_speed_m_s",
    "front_speed_over_v_s",
    "max_overlap_a_p",
    "n_far",
    "wall_s",
)
"""Columns of ``observables.csv``: time [s]; step; front position x [m] (largest x; plane "xz": largest
x of the first layer, particles with z - a_i < 0.5 a_p); front speed [m/s] (difference to the
previous frame, blank on the first) and over v_s (Eq. 5); largest overlap [a_p]; far-field
(O(N^2)) mobility evaluations so far; wall-clock seconds of computing so far."""

def _fmt(x: float | int | None) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return repr(x) if isinstance(x, float) else str(x)


class ObservablesWriter:
    """Append rows to ``observables.csv`` (see :data:`OBSERVABLE_COLUMNS`), flushed per row."""

    def __init__(self, path: str | os.PathLike, params: PhysicalParams, mode: str = "x") -> None:
        self.path = Path(path)
        self.params = params
        new = mode == "x" or not self.path.exists()
        self._fh = open(self.path, mode if mode == "x" else "a", newline="")
        if new:
            self._fh.write(",".join(OBSERVABLE_COLUMNS) + "\n")
            self._fh.flush()

    def write(self, row: Iterable[Any]) -> None:
        self._fh.write(",".join(_fmt(x) for x in row) + "\n")
        self._fh.flush()

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def read_observables(path: str | os.PathLike) -> list[dict[str, float | int | None]]:
    """Rows of ``observables.csv`` as dicts (blank cells are None)."""
    rows = []
    with open(path, newline="") as fh:
        for rec in csv.DictReader(fh):
            row: dict[str, float | int | None] = {}
            for key, value in rec.items():
                if value in ("", None):
                    row[key] = None
                elif key in ("step", "n_far"):
                    row[key] = int(value)
                else:
                    row[key] = float(value)
            rows.append(row)
    return rows


def truncate_observables(path: str | os.PathLike, n_rows: int) -> None:
    """Keep the header and the first ``n_rows`` complete rows of ``observables.csv`` (atomically)."""
    path = Path(path)
    lines = path.read_bytes().split(b"\n")
    complete = lines[1:-1]  # the last piece is empty, or a torn row without its newline: dropped
    if len(complete) < n_rows:
        raise RunFolderError(f"{path} has {len(complete)} rows, fewer than the {n_rows} checkpointed")
    atomic_write(path, b"\n".join([lines[0], *complete[:n_rows]]) + b"\n")


# ----------------------------------------------------------------------------- manifest


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def environment() -> dict[str, Any]:
    """Versions of Python and the packages, the code's git revision, the machine and the thread count."""
    import numba

    from . import __version__

    rev = _git("rev-parse", "HEAD")
    dirty = None
    if rev is not None:
        status = _git("status", "--porcelain")
        dirty = bool(status) if status is not None else None
    return {
        "python": platform.python_version(),
        "powdercloud": __version__,
        "source_sha256": source_hash(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "gsd": _version("gsd"),
        "scipy": _version("scipy"),
        "pydantic": _version("pydantic"),
        "typer": _version("typer"),
        "git_revision": rev,
        "git_dirty": dirty,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "host": socket.gethostname(),
        "numba_threads": numba.get_num_threads(),
    }


def source_hash() -> str:
    """SHA-256 over the package's Python sources (names and contents): which code ran, with or without git."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode() + b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()


def now() -> str:
    """The current time, ISO 8601 with the time zone."""
    return datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")


def write_manifest(run_dir: str | os.PathLike, manifest: dict[str, Any]) -> None:
    """Write ``manifest.json`` atomically."""
    text = json.dumps(manifest, indent=2, allow_nan=False) + "\n"
    atomic_write(Path(run_dir) / MANIFEST, text.encode())


def read_manifest(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's manifest (``path`` is the run folder or the manifest file).

    Raises
    ------
    RunFolderError
        If it is missing, malformed or not a powdercloud manifest.
    """
    path = Path(path)
    if path.is_dir():
        path = path / MANIFEST
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise RunFolderError(f"{path.parent} is not a powdercloud run folder (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{path} is unreadable or malformed ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        raise RunFolderError(f"{path} is not a powdercloud manifest (no \"format\": \"{MANIFEST_FORMAT}\")")
    return data


# ----------------------------------------------------------------------------- reading a run


def read_run(run_dir: str | os.PathLike) -> Trajectory:
    """Rebuild a run's :class:`~powdercloud.simulation.Trajectory` from its manifest and GSD file.

    Frames are dimensionless, as the engine wrote them (positions and velocities are converted back
    from SI, so they may differ from the engine's values in the last bit; times are exact).  The
    configuration holds the radii and the initial positions (frame 0); its name, plane and shape
    parameters come from the manifest.

    Raises
    ------
    RunFolderError
        If the folder has no manifest or no readable trajectory.
    """
    from .config import RunConfig

    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    cfg = RunConfig.model_validate(manifest["config"])
    params = cfg.physics.params()
    setup = manifest["setup"]
    plane = setup["plane"]
    path = run_dir / TRAJECTORY
    if not path.exists():
        raise RunFolderError(f"{run_dir} has no {TRAJECTORY}")
    a_p, v_unit = params.a_p, params.velocity_unit
    frames: list[Frame] = []
    radii = None
    initial = None
    try:
        with _open_gsd(path, "r") as traj:
            for g in traj:
                if radii is None:
                    radii = np.asarray(g.particles.diameter, dtype=np.float64) / 2.0 / a_p
                pos = _from_3d(np.asarray(g.particles.position, dtype=np.float64), plane) / a_p
                vel = _from_3d(np.asarray(g.particles.velocity, dtype=np.float64), plane) / v_unit
                if initial is None:
                    initial = pos
                t = float(g.log[f"{GSD_LOG}/time_reduced"][0])
                overlap = float(g.log[f"{GSD_LOG}/max_overlap"][0]) / a_p
                frames.append(Frame(int(g.configuration.step), t, pos, vel, overlap))
    except RunFolderError:
        raise
    except Exception as exc:
        raise RunFolderError(f"trajectory {path} is unreadable ({exc})") from None
    if radii is None or initial is None:
        raise RunFolderError(f"trajectory {path} has no frames")
    config = Configuration(initial, radii, plane, setup.get("name", cfg.setup.name), dict(setup.get("info", {})))
    return Trajectory(config, params, frames)


# ----------------------------------------------------------------------------- the recorder


class RunLock:
    """An exclusive lock on a run folder (``.lock``, flock), held while a process writes the run."""

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.path = Path(run_dir) / LOCK
        self._fd: int | None = None

    def acquire(self) -> bool:
        """Take the lock; False if another process holds it."""
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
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
        """Whether another process holds the lock now (takes and releases it if free)."""
        if not self.path.exists():
            return False
        if self.acquire():
            self.release()
            return False
        return True


@dataclass
class Progress:
    """What the recorder knows at its last frame (what a checkpoint holds)."""

    frames: int = 0
    wall_s: float = 0.0
    front_x: float = math.nan  # a_p
    front_time: float = math.nan  # units of mu a_p / k_n


class RunRecorder:
    """The run's writer: each frame goes to the GSD file and the table; checkpoints on a wall-clock schedule.

    Parameters
    ----------
    run_dir : Path
    sim : Simulation
        Its state is checkpointed at the frames.
    run_id : str
        Stored in every checkpoint, so one from another run is refused.
    checkpoint_every : float
        Seconds of wall time between checkpoints (taken at the first frame after; 0: every frame).
    resume : Progress, optional
        Where a resumed run stands (files already truncated to ``resume.frames``).
    """

    def __init__(self, run_dir, sim, run_id: str, checkpoint_every: float, resume: Progress | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.sim = sim
        self.run_id = run_id
        self.every = float(checkpoint_every)
        mode = "r+" if resume is not None else "x"
        self.progress = resume or Progress()
        self._wall0 = time.monotonic() - self.progress.wall_s
        self._last_checkpoint = time.monotonic()
        self.checkpointed_frames = self.progress.frames if resume is not None else -1
        self._snapshot: tuple[dict, Progress] | None = None
        self.gsd = GsdWriter(self.run_dir / TRAJECTORY, sim.config, sim.params, mode=mode)
        try:
            self.table = ObservablesWriter(self.run_dir / OBSERVABLES, sim.params, mode=mode)
        except BaseException:
            self.gsd.close()
            raise

    @property
    def wall_s(self) -> float:
        return time.monotonic() - self._wall0

    def __call__(self, frame: Frame) -> None:
        params, radii = self.sim.params, self.sim.config.radii
        self.gsd.append(frame)
        fx = front_position(frame.positions, radii, self.sim.config.plane)
        prev = self.progress
        speed = None
        if math.isfinite(fx) and math.isfinite(prev.front_x) and frame.time > prev.front_time:
            speed = (fx - prev.front_x) * params.a_p / ((frame.time - prev.front_time) * params.time_unit)
        wall = self.wall_s
        self.table.write(
            [
                frame.time * params.time_unit,
                frame.step,
                fx * params.a_p,
                speed,
                None if speed is None else speed / params.v_s,
                frame.max_overlap,
                self.sim.integrator.n_far,
                round(wall, 3),
            ]
        )
        self.progress = Progress(prev.frames + 1, wall, fx, frame.time)
        self._snapshot = (self.sim.state(), self.progress)
        if time.monotonic() - self._last_checkpoint >= self.every:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Write a checkpoint of the last frame (files synced to disk first)."""
        if self._snapshot is None:
            return
        state, progress = self._snapshot
        if progress.frames == self.checkpointed_frames:
            return
        self.gsd.sync()
        self.table.sync()
        payload = {
            "run_id": self.run_id,
            "frames": progress.frames,
            "wall_s": progress.wall_s,
            "front_x": progress.front_x,
            "front_time": progress.front_time,
            "radii": np.ascontiguousarray(self.sim.config.radii),
            "dt": float(self.sim.integrator.dt),
            "written": now(),
            **state,
        }
        write_checkpoint(self.run_dir / CHECKPOINT, payload, keep_previous=self.run_dir / CHECKPOINT_PREV)
        self.checkpointed_frames = progress.frames
        self._last_checkpoint = time.monotonic()
        log.debug("checkpoint at frame %d (t = %.6g s)", progress.frames, state["time"] * self.sim.params.time_unit)

    def close(self) -> None:
        for f in (self.gsd, self.table):
            try:
                f.close()
            except Exception:  # closing after a failed write (e.g. disk full) must not hide that error
                log.debug("closing %s failed", f, exc_info=True)
