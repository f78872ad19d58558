"""Compact summaries of finished runs: what any reading of the paper needs, small enough to commit,
so that hours of computing survive a new machine without the trajectories.

One ``.npz`` per run, ``<summaries>/<case>/r<k>.npz``, holding

* ``meta``: JSON of the run's manifest, its analysis under the default readings
  (:func:`~powdercloud.analysis.runs.analyze_trajectory`) and its extra measurements
  (:func:`.measures.measure_extras`), both taken when it was written, and the summary's format;
* ``obs/<column>``: the observables table (every frame: time, front position and speed, overlaps,
  far-field evaluations, steps), and ``flow_front_x``: the x of the whole flow's forefront at every
  frame [a_p] (the table's front is the paper's, the first layer's in the cross-section, so this
  keeps the other reading of the front speed);
* the frames any reading needs (:func:`kept_frames`): t = 0, every frame up to 0.05 t_end (summaries
  written before 2026-12-23 lack those but the last, the first sample), the paper's 20 sample times
  (:data:`powdercloud.facts.SAMPLES`) with the last frame, and the instants the snapshot figures
  draw; for each, ``times_s``, ``steps``, the positions and the velocities, and once the ``radii``.

Precision.  Positions are kept relative to each frame's forefront, quantised to 2^-10 a_p (about
1e-3 a_p, a thousandth of the shortest length a reading uses: the 3 a_p of the frontal-angle search
and the 4 a_p of Eq. 6) as 32-bit integers stored as two 16-bit planes, which compress to 60 % of
float32.  Velocities are kept in units of v_s as float16 (relative error 5e-4, far below the
1 % a shading by v_x − v_f or a vector plot resolves).  Radii are float32 (1e-7 a_p).  A summary of
a replica of the paper's N = 2000 is about 0.35 MB.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import replicas
from ..analysis.results import RunAnalysis, run_analysis
from ..analysis.runs import analyze_trajectory, json_ready
from ..params import PhysicalParams
from ..runs import Run
from ..runs.files import atomic_write
from ..runs.manifest import Manifest
from ..simulation import Frame, Trajectory
from ..state import Configuration
from .measures import measure_extras

__all__ = [
    "SNAPSHOT_FRACTIONS",
    "EARLY_FRACTION",
    "SUMMARY_FORMAT",
    "POSITION_QUANTUM",
    "RunSummary",
    "kept_frames",
    "write_summary",
    "load_summary",
    "summary_path",
]

SNAPSHOT_FRACTIONS = (0.2, 0.4, 0.49)
"""Fractions of t_end the snapshot and velocity figures draw besides t = 0 and the sample times (Figs. 4,
5b, 6, 7, 8, 10: 1 ms, 2 ms and 2.45 ms of a 5 ms run)."""
EARLY_FRACTION = 0.05
"""Every frame up to this fraction of t_end is kept (the first sample's time: 5 frames of the campaign's 100)."""
SUMMARY_FORMAT = ("powdercloud-summary", 2)
"""The summary format written and read (format 1 kept frames for replica 0 only)."""
POSITION_QUANTUM = 2.0**-10
"""The step of the stored positions [a_p]."""


def summary_path(root: str | os.PathLike, key: str) -> Path:
    """Where the summary of member ``<case>/r<k>`` lives under ``root``."""
    return Path(root) / f"{key}.npz"


def kept_frames(times: np.ndarray, samples: Sequence[int]) -> np.ndarray:
    """The frames a summary keeps: 0, every frame in (0, :data:`EARLY_FRACTION` t_end] (the early rise
    and the early course of φ_f, before the first sample), the analysis ``samples`` (frame indices) and
    the last, and those nearest to :data:`SNAPSHOT_FRACTIONS` of the run, in order."""
    t = np.asarray(times, dtype=np.float64)
    snaps = replicas.nearest_frames(t, [f * float(t[-1]) for f in SNAPSHOT_FRACTIONS])
    early = np.flatnonzero((t > 0) & (t <= EARLY_FRACTION * float(t[-1]) * (1 + 1e-9)))
    return np.unique(np.array([0, len(t) - 1, *early, *samples, *snaps], dtype=np.int64))


@dataclass(frozen=True)
class RunSummary:
    """A run's summary, read back.

    Attributes
    ----------
    key : str
        ``<case>/r<k>``.
    manifest : Manifest
        The run's manifest (config, resolved, setup, status, environment).
    analysis : RunAnalysis
        Its analysis under the default readings, at full precision
        (:func:`~powdercloud.analysis.runs.analyze_trajectory` when it was written).
    extras : dict
        Its extra measurements (:func:`.measures.measure_extras`).
    observables : dict of ndarray
        The observables table, by column.
    flow_front_x : ndarray
        x of the whole flow's forefront particle at every frame [a_p].
    frames : ndarray of int
        Indices of the kept frames in the run (:func:`kept_frames`).
    times_s : ndarray
        Their times [s].
    steps : ndarray of int
    positions : ndarray, shape (F, N, D)
        Their positions [a_p], in the run's coordinates (to :data:`POSITION_QUANTUM`).
    velocities : ndarray, shape (F, N, D)
        Their velocities [k_n / mu] (to a relative 5e-4).
    radii : ndarray, shape (N,)
        [a_p]
    path : Path
        The file it was read from.
    digest : str
        SHA-256 of the file's bytes (what the measurement cache is keyed by).
    """

    key: str
    manifest: Manifest
    analysis: RunAnalysis
    extras: dict
    observables: dict
    flow_front_x: np.ndarray
    frames: np.ndarray
    times_s: np.ndarray
    steps: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    path: Path
    digest: str

    @property
    def case(self) -> str:
        return self.key.rsplit("/", 1)[0]

    @property
    def params(self) -> PhysicalParams:
        return self.manifest.config.physics.params()

    def frame(self, k: int) -> int:
        """The row of run frame ``k`` among the kept frames.

        Raises
        ------
        KeyError
            If the summary does not keep frame ``k``.
        """
        rows = np.flatnonzero(self.frames == k)
        if not len(rows):
            raise KeyError(f"the summary of {self.key} keeps frames {list(self.frames)}, not {k}")
        return int(rows[0])

    def trajectory(self) -> Trajectory:
        """The kept frames as a Trajectory (overlaps NaN), for the analyses and figures."""
        setup = self.manifest.setup
        tu = self.params.time_unit
        frames = [
            Frame(int(self.steps[i]), float(self.times_s[i] / tu), self.positions[i], self.velocities[i], float("nan"))
            for i in range(len(self.frames))
        ]
        config = Configuration(self.positions[0], self.radii, setup.plane, setup.name, dict(setup.info))
        return Trajectory(config, self.params, frames, method=self.manifest.method)


def _quantised(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions relative to each frame's forefront as two 16-bit planes of 32-bit steps, and the fronts."""
    front = positions[:, :, 0].max(axis=1)
    rel = positions.copy()
    rel[:, :, 0] -= front[:, None]
    q = np.round(rel / POSITION_QUANTUM)
    if np.abs(q).max(initial=0) >= 2**31:
        raise ValueError("a flow wider than 2^21 a_p cannot be summarised at the position quantum")
    q = q.astype(np.int64)
    return (q >> 16).astype(np.int16), (q & 0xFFFF).astype(np.uint16), front


def _restored(high: np.ndarray, low: np.ndarray, front: np.ndarray) -> np.ndarray:
    q = (high.astype(np.int64) << 16) | low.astype(np.int64)
    pos = q * POSITION_QUANTUM
    pos[:, :, 0] += np.asarray(front, dtype=np.float64)[:, None]
    return pos


def write_summary(run: Run, member: Any = None, *, root: str | os.PathLike) -> str:
    """Write the summary of a finished run (an ``after`` hook of :func:`powdercloud.ensemble.run_ensemble`).

    Parameters
    ----------
    run : Run
        A finished run.
    member : Member, optional
        Its ensemble member (names the file); default the run folder's last two parts.
    root : path
        The summaries folder.

    Returns
    -------
    str
        The file written.
    """
    key = member.key if member is not None else "/".join(run.path.parts[-2:])
    traj = run.trajectory()
    analysis = analyze_trajectory(traj)
    times = np.asarray(traj.times)
    samples = [int(k) for k in analysis.measures.sample_frames]
    keep = kept_frames(times, samples)
    extras = measure_extras(
        {int(k): traj.frames[k].positions for k in keep}, {int(k): float(times[k]) for k in keep}, samples, traj.config.radii, traj.config.plane
    )
    positions = np.stack([traj.frames[k].positions for k in keep])
    high, low, front = _quantised(positions)
    v_s = traj.params.v_s_dimensionless
    meta = {
        "format": list(SUMMARY_FORMAT),
        "key": key,
        "manifest": run.manifest.to_dict(),
        "analysis": analysis.to_dict(),
        "extras": extras,
        "front_x": front,
    }
    arrays: dict[str, np.ndarray] = {f"obs/{column}": np.asarray(values) for column, values in run.observables().items()}
    arrays.update(
        meta=np.frombuffer(json.dumps(json_ready(meta), allow_nan=False).encode(), dtype=np.uint8),
        flow_front_x=np.array([float(np.max(f.positions[:, 0])) for f in traj.frames]),
        frames=keep,
        times_s=times[keep],
        steps=np.array([traj.frames[k].step for k in keep], dtype=np.int64),
        positions_high=high,
        positions_low=low,
        radii=np.asarray(traj.config.radii, dtype=np.float32),
        velocities=(np.stack([traj.frames[k].velocities for k in keep]) / v_s).astype(np.float16),
    )
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle
    path = summary_path(root, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, buf.getvalue())
    return str(path)


def load_summary(path: str | os.PathLike) -> RunSummary:
    """Read a summary written by :func:`write_summary`.

    Raises
    ------
    ValueError
        For a file of another format (format 1 summaries: run the campaign again to replace them).
    """
    raw = Path(path).read_bytes()
    with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
        meta = json.loads(npz["meta"].tobytes().decode())
        if tuple(meta.get("format", ())) != SUMMARY_FORMAT:
            raise ValueError(
                f"{path} is a run summary of format {meta.get('format', 1)}, not {SUMMARY_FORMAT[1]}; "
                "summarise the run again (powdercloud reproduce runs what has no summary)"
            )
        obs = {name.split("/", 1)[1]: npz[name] for name in npz.files if name.startswith("obs/")}
        manifest = Manifest.from_dict(meta["manifest"], f"the manifest in {path}")
        positions = _restored(npz["positions_high"], npz["positions_low"], meta["front_x"])
        v_s = manifest.config.physics.params().v_s_dimensionless
        return RunSummary(
            key=meta["key"],
            manifest=manifest,
            analysis=run_analysis(meta["analysis"]),
            extras=meta["extras"],
            observables=obs,
            flow_front_x=npz["flow_front_x"],
            frames=npz["frames"],
            times_s=npz["times_s"],
            steps=npz["steps"],
            positions=positions,
            velocities=npz["velocities"].astype(np.float64) * v_s,
            radii=npz["radii"].astype(np.float64),
            path=Path(path),
            digest=hashlib.sha256(raw).hexdigest(),
        )
