"""Analysis of runs: every measurement of the paper per run, and ensemble statistics per (set-up, a_p).

:func:`analyze_trajectory` measures one run (pure: a :class:`~powdercloud.simulation.Trajectory` in,
a :class:`~.results.RunAnalysis` record out).  :func:`analyze_runs` reads run folders (or takes
trajectories), groups them so that only replicas pool and computes their statistics
(:class:`~.results.GroupAnalysis`); its :class:`RunsAnalysis` writes ``analysis.json``
(:class:`~.results.AnalysisFile`).  The figures are drawn from it by :mod:`powdercloud.figures.runs`.

Sampling: front quantities at every frame; head sizes, head counts, φ_f and the thickness ratio at
the 20 times ``k t_end / 20`` (k = 1..20, the nearest frames; §4.2), φ_f also at t = 0 (§4.3 quotes
the initial angle).  Every point the paper leaves open is read as a :class:`~.readings.Readings`
says (the front speed's window and forefront, the aggregation parts and the smallest head, the
frontal-angle chain, the head sizes between centres or edges).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .. import facts
from ..progress import track
from . import falling, front, series
from .falling import FallingSeries
from .readings import DEFAULT, Readings
from .record import json_ready
from .results import AnalysisFile, GroupAnalysis, RunAnalysis, WidthFit, group_analysis, read_analysis, width_vs_radius
from .sweep import as_table, sweep_rows

__all__ = [
    "RunsAnalysis",
    "analyze_trajectory",
    "analyze_runs",
    "load_trajectory",
    "run_parameters",
    "forefronts",
    "trajectory_frames",
    "falling_measures",
    "json_ready",
]


def _frame_arrays(traj) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray]:
    times = np.asarray(traj.times, dtype=np.float64)  # s
    pos = [np.asarray(f.positions, dtype=np.float64) for f in traj.frames]  # a_p
    vel = [np.asarray(f.velocities, dtype=np.float64) for f in traj.frames]  # k_n / mu
    return times, pos, vel, np.asarray(traj.config.radii, dtype=np.float64)


def forefronts(positions, radii: np.ndarray, plane: str, readings: Readings = DEFAULT) -> np.ndarray:
    """x of the forefront of each frame's positions [a_p]: the paper's (the first layer's in the
    cross-section) or, with ``readings.front = "flow"``, the whole flow's."""
    if readings.front == "flow":
        return np.array([float(np.max(p[:, 0])) for p in positions])
    return np.array([front.front_position(p, radii, plane) for p in positions])


def trajectory_frames(traj, readings: Sequence[Readings] = (DEFAULT,)) -> series.FrameSet:
    """A Trajectory's frames for :func:`~.series.measure_run`, with the forefronts ``readings`` need."""
    times, pos, _, radii = _frame_arrays(traj)
    t_red = np.array([f.time for f in traj.frames], dtype=np.float64)
    fronts: dict[str, np.ndarray] = {r.front: forefronts(pos, radii, traj.config.plane, r) for r in readings}
    return series.FrameSet(times, dict(enumerate(pos)), radii, traj.config.plane, fronts, (t_red, 1.0, traj.params.v_s_dimensionless))


def analyze_trajectory(traj, *, samples: int = facts.SAMPLES, readings: Readings = DEFAULT, source: str | None = None) -> RunAnalysis:
    """Every measurement of one run (lengths in a_p, times in s, speeds over v_s), read as
    ``readings`` says (:func:`~.series.measure_run`), and for a falling cloud (plane "free") its
    :func:`falling_measures`.

    Raises
    ------
    ValueError
        For a trajectory without frames.
    """
    if not traj.frames:
        raise ValueError("the trajectory has no frames")
    params, config = traj.params, traj.config
    frames = trajectory_frames(traj, [readings])
    t_end = float(frames.times[-1])
    fall = _falling(traj, frames.times, [frames.positions[k] for k in range(len(frames.times))]) if config.plane == "free" and t_end > 0 else None
    return RunAnalysis(
        config.name,
        config.plane,
        float(params.a_p),
        traj.kernel,
        int(config.n),
        t_end,
        float(params.v_s),
        asdict(readings),
        source,
        series.measure_run(frames, [readings], samples).under(readings),
        fall,
    )


def falling_measures(traj, rule: falling.ClusterRule = falling.DEFAULT_RULE) -> FallingSeries:
    """The falling cloud's series at every frame and its events (:func:`~.falling.falling_series`:
    ``times`` [s], ``fall`` [R0], ``speed`` over U_s (:attr:`~powdercloud.params.PhysicalParams.u_s`),
    ``radius0`` [a_p], the events' times in s), by the clustering's ``rule``."""
    times, pos, _, _ = _frame_arrays(traj)
    return _falling(traj, times, pos, rule)


def _falling(traj, times: np.ndarray, positions: list[np.ndarray], rule: falling.ClusterRule = falling.DEFAULT_RULE) -> FallingSeries:
    """:func:`falling_measures` of frames already read (times [s], positions [a_p])."""
    params = traj.params
    radius0 = float(traj.config.info.get("R") or falling.initial_radius(positions[0]))
    return falling.falling_series(times, positions, radius0, params.u_s / params.a_p, rule)  # speeds over U_s


# ----------------------------------------------------------------------------- runs on disk


def load_trajectory(item) -> tuple[Any, str | None]:
    """A Trajectory from a run folder (:func:`powdercloud.runs.read_run`) or a Trajectory given as is,
    and the folder it came from (None for a Trajectory)."""
    if hasattr(item, "frames") and hasattr(item, "config"):
        return item, None
    from ..runs import RunFolderError, open_run, read_run

    untrusted = open_run(item).check().untrusted
    if untrusted:
        raise RunFolderError(f"{item} is not analysed, since its files disagree: {untrusted[0]}")
    return read_run(item), str(item)


def run_parameters(traj) -> dict[str, Any]:
    """Every parameter of a run but its random stream: what its replicas share and two points of a
    sweep do not (the set-up and its shape, N, the plane, the physics in SI, the method, the external forces)."""
    m = traj.method
    out: dict[str, Any] = {"setup": traj.config.name, "plane": traj.config.plane, "n": int(traj.config.n)}
    out.update({f"shape.{k}": v for k, v in sorted(traj.config.info.items())})
    out.update({f"physics.{k}": v for k, v in asdict(traj.params).items()})
    out.update({"method.kernel": m.kernel, "method.backend": m.backend, "method.integrator": m.integrator, "method.dt_s": m.dt_s})
    out.update({f"method.backend.{k}": v for k, v in sorted(m.backend_options.items())})
    out.update({f"method.integrator.{k}": v for k, v in sorted(m.integrator_options.items())})
    out.update({f"forces.{k}": f"{f['function']} {json.dumps(f['params'], sort_keys=True)}" for k, f in enumerate(traj.forces)})
    return out


def _group_key(traj) -> tuple:
    """``(order, setup, a_p, kernel order, kernel, every other parameter)``: runs pool as replicas only
    when every parameter but their random stream is the same (:func:`run_parameters`)."""
    return (
        facts.setup_order(traj.config.name),
        traj.config.name,
        round(float(traj.params.a_p), 12),
        traj.kernel != "paper",
        traj.kernel,
        json.dumps(run_parameters(traj), sort_keys=True, default=str),
    )


@dataclass
class RunsAnalysis:
    """The analysis of a set of runs, grouped so that only replicas pool: runs whose every parameter
    but their random stream is the same (:func:`run_parameters`); each group names the parameters in
    which the groups differ (``parameters``).

    Attributes
    ----------
    groups : list of GroupAnalysis
        Statistics across replicas per group, in the order of :attr:`keys`.
    differing_parameters : list of str
        The parameters in which the groups differ.
    keys : list of tuple
        The groups' keys (:func:`_group_key`), sorted.
    per_group : dict
        Key to the runs' :class:`~.results.RunAnalysis`.
    examples : dict
        Key to the first replica's Trajectory (the one the snapshot figures draw).
    """

    groups: list[GroupAnalysis]
    differing_parameters: list[str]
    keys: list
    per_group: dict
    examples: dict

    @classmethod
    def from_groups(cls, groups: Sequence[tuple[Sequence[RunAnalysis], Any]]) -> RunsAnalysis:
        """The analysis of groups already formed: pairs of (the replicas' :class:`~.results.RunAnalysis`,
        the Trajectory the group's figures draw; its set-up, a_p and kernel key the group)."""
        per_group: dict[tuple, list[RunAnalysis]] = {}
        examples: dict[tuple, Any] = {}
        for analyses, example in groups:
            key = _group_key(example)
            per_group.setdefault(key, []).extend(analyses)
            examples.setdefault(key, example)
        if not per_group:
            raise ValueError("no runs to analyse")
        keys = sorted(per_group)
        parameters = {key: json.loads(key[-1]) for key in keys}
        differ = sorted({name for p in parameters.values() for name in p if len({json.dumps(q.get(name)) for q in parameters.values()}) > 1})
        summaries = [group_analysis(per_group[key], key[4], {k: parameters[key].get(k) for k in differ}) for key in keys]
        return cls(summaries, differ, keys, per_group, examples)

    @property
    def widths(self) -> dict[str, WidthFit]:
        """w_h against a_p of the paper kernel's groups, per set-up that has heads (Fig. 9c)."""
        paper_kernel = [g for g in self.groups if g.kernel == "paper"]
        return {s: w for s in ("rectangle", "circle") if (w := width_vs_radius(paper_kernel, s)) is not None}

    def rows(self) -> list[dict]:
        """The main observables per group with intervals over replicas, one row per point of a sweep
        (:func:`powdercloud.analysis.sweep.sweep_rows`)."""
        return sweep_rows(self.groups, [self.per_group[key] for key in self.keys], self.differing_parameters)

    def table(self) -> Any:
        """:meth:`rows` as a pandas DataFrame where pandas is installed, else a numpy structured array."""
        return as_table(self.rows())

    def file(self, figures: Sequence = (), table: Sequence[dict] = ()) -> AnalysisFile:
        """The record of ``analysis.json`` (:class:`~.results.AnalysisFile`)."""
        return AnalysisFile(
            tuple(self.groups),
            tuple(self.differing_parameters),
            self.widths,
            {name: asdict(r) for name, r in facts.REPORTED.items()},
            tuple(r for key in self.keys for r in self.per_group[key]),
            tuple(table),
            tuple(str(p) for p in figures),
        )

    def write(self, out_dir: str | os.PathLike, figures: Sequence = (), table: Sequence[dict] = ()) -> AnalysisFile:
        """Write ``analysis.json`` into ``out_dir`` (with the list of ``figures`` and the sweep ``table``); return it as read back."""
        return read_analysis(self.file(figures, table).write(out_dir))


def analyze_runs(run_dirs: Sequence, *, samples: int = facts.SAMPLES, progress: bool = False) -> RunsAnalysis:
    """Analyse runs (folders or Trajectory objects), replicas grouped (:class:`RunsAnalysis`), with ensemble statistics.

    Parameters
    ----------
    run_dirs : sequence
        Run folders (read with :func:`powdercloud.runs.read_run`) or Trajectory objects.
    samples : int
        Number of sample times for head sizes and angles (the paper's 20).
    progress : bool
        Show how many runs are analysed and the time left (:func:`powdercloud.progress.track`).

    Raises
    ------
    ValueError
        If there are no runs.
    """
    groups: dict[tuple, tuple[list[RunAnalysis], Any]] = {}
    for k, item in enumerate(track(run_dirs, "analysing runs", enabled=progress)):
        traj, source = load_trajectory(item)
        res = analyze_trajectory(traj, samples=samples, source=source if source is not None else f"trajectory {k}")
        groups.setdefault(_group_key(traj), ([], traj))[0].append(res)  # the first replica of each group is drawn
    return RunsAnalysis.from_groups(list(groups.values()))
