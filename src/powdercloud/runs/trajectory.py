"""The trajectory file: frames in GSD (HOOMD schema, double precision, SI units; OVITO reads it),
and a run read back from its folder.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..params import PhysicalParams
from ..simulation import Frame, Trajectory
from ..state import Configuration, get_plane
from .errors import RunFolderError
from .files import TRAJECTORY, fsync_path, replaced_atomically
from .manifest import read_manifest

__all__ = ["GSD_LOG", "GsdWriter", "keeps_frame", "kept_frames", "gsd_frame_count", "truncate_gsd", "select_gsd_frames", "read_run"]

log = logging.getLogger(__name__)

GSD_LOG = "powdercloud"
"""Prefix of the run's quantities in the GSD ``log/`` chunks."""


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

    def __init__(self, path: str | os.PathLike, config: Configuration, params: PhysicalParams, mode: str = "x", flush_every: float = 5.0) -> None:
        self.flush_every = float(flush_every)
        self._flushed = time.monotonic()
        self.path = Path(path)
        self.plane = config.geometry
        self.a_p = params.a_p
        self.v_unit = params.velocity_unit
        self.t_unit = params.time_unit
        self.diameter = 2.0 * config.radii * params.a_p
        self._r_max = float(config.radii.max())
        self._traj = _open_gsd(self.path, mode)

    def append(self, frame: Frame) -> None:
        import gsd.hoomd

        pos = self.plane.to_3d(frame.positions)
        reach = np.abs(pos).max(axis=0) + self._r_max + 1.0  # units of a_p
        box = 2.0 * reach * self.a_p
        g = gsd.hoomd.Frame()
        g.configuration.step = int(frame.step)
        if self.plane.layer:  # the plane of the slope: a 2D system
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
        g.particles.velocity = self.plane.to_3d(frame.velocities) * self.v_unit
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


def keeps_frame(index: int, every: int, last: int) -> bool:
    """Whether the trajectory keeps a run's frame ``index``: every ``every``-th one (frame 0 included)
    and the run's last, ``last``, so that a thinned trajectory still starts and ends where the run does."""
    return index % every == 0 or index == last


def kept_frames(frames: int, every: int, last: int) -> int:
    """How many of a run's first ``frames`` frames (indices 0 .. frames - 1) the trajectory keeps."""
    if frames <= 0:
        return 0
    count = (frames - 1) // every + 1
    if frames - 1 >= last and last % every:
        count += 1
    return count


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
    total = gsd_frame_count(path)
    if total < n_frames:
        raise RunFolderError(f"trajectory {path} has {total} frames, fewer than the {n_frames} checkpointed")
    if total > n_frames:
        select_gsd_frames(path, range(n_frames))


def select_gsd_frames(path: str | os.PathLike, frames: Iterable[int]) -> None:
    """Keep only the listed frames (indices into the file, increasing) of a GSD file, their chunks
    copied bit for bit; the copy replaces the file atomically.

    Raises
    ------
    RunFolderError
        If the file cannot be read.
    """
    import gsd.fl

    path = Path(path)
    try:
        src = gsd.fl.open(str(path), "r")
    except Exception as exc:
        raise RunFolderError(f"trajectory {path} is unreadable ({exc})") from None
    try:
        names = src.find_matching_chunk_names("")
        with replaced_atomically(path) as tmp:
            with gsd.fl.open(str(tmp), "w", application=src.application, schema=src.schema, schema_version=list(src.schema_version)) as dst:
                for f in frames:
                    for name in names:
                        if src.chunk_exists(frame=f, name=name):
                            dst.write_chunk(name, src.read_chunk(frame=f, name=name))
                    dst.end_frame()
            fsync_path(tmp)
    finally:
        src.close()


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
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    cfg = manifest.config
    params = cfg.physics.params()
    setup = manifest.setup
    plane = setup.plane
    geometry = get_plane(plane)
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
                pos = geometry.from_3d(np.asarray(g.particles.position, dtype=np.float64)) / a_p
                vel = geometry.from_3d(np.asarray(g.particles.velocity, dtype=np.float64)) / v_unit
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
    config = Configuration(initial, radii, plane, setup.title, dict(setup.info))
    return Trajectory(config, params, frames, method=manifest.method, forces=manifest.forces)
