"""Analysis of runs: every measurement of the paper per run, and ensemble statistics per (set-up, a_p).

:func:`analyze_trajectory` measures one run (pure: a :class:`~powdercloud.simulation.Trajectory` in,
a JSON-ready dict out).  :func:`analyze_runs` reads run folders (or takes trajectories), groups them by
set-up and particle radius and computes mean and standard deviation across replicas; its
:class:`RunsAnalysis` writes ``analysis.json``.  The figures are drawn from it by
:mod:`powdercloud.figures.runs`.

Sampling: front quantities at every frame; head sizes, head counts, φ_f and the thickness ratio at
the 20 times ``k t_end / 20`` (k = 1..20, the nearest frames; §4.2), φ_f also at t = 0 (§4.3 quotes
the initial angle).  Every point the paper leaves open is read as a :class:`~.readings.Readings`
says (the front speed's window and forefront, the aggregation parts and the smallest head, the
frontal-angle chain, the head sizes between centres or edges).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import facts
from ..progress import track
from . import falling, front, replicas, series
from .readings import DEFAULT, Readings
from .stats import gaussian_fit, linear_fit
from .sweep import as_table, sweep_rows

__all__ = [
    "RunsAnalysis",
    "analyze_trajectory",
    "analyze_runs",
    "group_summary",
    "load_trajectory",
    "run_parameters",
    "forefronts",
    "trajectory_frames",
    "measures_dict",
    "falling_measures",
    "width_vs_radius",
    "json_ready",
]


def json_ready(obj: Any) -> Any:
    """JSON-safe copy: numpy to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


# ----------------------------------------------------------------------------- one run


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


def measures_dict(m: series.RunMeasures) -> dict:
    """A run's :class:`~.series.RunMeasures` in the layout of :func:`analyze_trajectory` (the
    ``front``, ``samples``, ``heads``, ``final_heads``, ``angle`` and ``thickness`` entries)."""
    out: dict[str, Any] = {}
    out["front"] = {"times": m.front.times, "x_front": m.front.x_front, "v_f_over_v_s": m.front.v_f_over_v_s, "half_window": m.front.half_window}
    if not len(m.sample_times):
        return out
    out["samples"] = {"times": m.sample_times, "frames": m.sample_frames}
    if isinstance(m, series.SlopeMeasures):
        h = m.heads
        out["heads"] = {
            "count": h.count.astype(float),
            "n_head_particles": h.n_head_particles.astype(float),
            "w_h": h.w_h,
            "l_h": h.l_h,
            "aspect": h.aspect,
            "v_f_over_v_s": np.asarray(m.front.v_f_over_v_s[m.sample_frames], float),
        }
        f = m.final_heads
        out["final_heads"] = {"count": f.count, "w_h": f.w_h, "l_h": f.l_h, "n_particles": f.n_particles}
    if isinstance(m, series.SectionMeasures):
        out["angle"] = {"times": m.angle.times, "phi_f": m.angle.phi_f, "chain_length": m.angle.chain_length}
        out["thickness"] = {"head": m.thickness.head, "tail": m.thickness.tail, "ratio": m.thickness.ratio}
    return out


def analyze_trajectory(traj, *, samples: int = facts.SAMPLES, readings: Readings = DEFAULT) -> dict:
    """Every measurement of one run (dimensionless lengths in a_p, times in s, speeds over v_s), read
    as ``readings`` says (:func:`~.series.measure_run`).

    Returns
    -------
    dict
        ``setup``, ``plane``, ``a_p`` [m], ``n``, ``t_end`` [s];
        ``front``: ``times`` [s], ``x_front`` [a_p], ``v_f_over_v_s`` at every frame;
        ``samples``: the sample ``times`` [s] and ``frames``;
        for the plane of the slope ``heads`` (per sample: ``count``, ``n_head_particles``, ``w_h``,
        ``l_h``, ``aspect`` of the largest head, ``v_f_over_v_s``) and ``final_heads`` (every head
        at the last frame: ``count``, ``w_h``, ``l_h``, ``n_particles``);
        for the vertical section ``angle`` (``times`` incl. 0, ``phi_f`` [deg], ``chain_length``)
        and ``thickness`` (per sample: ``head``, ``tail`` [a_p], ``ratio``);
        for the falling cloud (plane "free") ``falling``: :func:`falling_measures`.
    """
    if not traj.frames:
        raise ValueError("the trajectory has no frames")
    params, config = traj.params, traj.config
    frames = trajectory_frames(traj, [readings])
    measured = series.measure_run(frames, [readings], samples).under(readings)
    out: dict[str, Any] = {
        "setup": config.name,
        "plane": config.plane,
        "a_p": float(params.a_p),
        "kernel": traj.kernel,
        "n": int(config.n),
        "t_end": float(frames.times[-1]),
        "v_s": float(params.v_s),
        "readings": asdict(readings),
        **measures_dict(measured),
    }
    if config.plane == "free" and out["t_end"] > 0:
        out["falling"] = _falling(traj, frames.times, [frames.positions[k] for k in range(len(frames.times))])
    return out


def falling_measures(traj) -> dict:
    """The falling cloud's series at every frame and its events (:mod:`.falling`).

    Returns
    -------
    dict
        :func:`~.falling.falling_series` (``times`` [s], ``fall`` [R0], ``speed`` over U_s
        (:attr:`~powdercloud.params.PhysicalParams.u_s`), ``leaked``, ``clouds``, ``aspect``,
        ``axis_fraction``), ``radius0`` [a_p] and ``events`` (:class:`~.falling.FallingEvents`, times in s).
    """
    times, pos, _, _ = _frame_arrays(traj)
    return _falling(traj, times, pos)


def _falling(traj, times: np.ndarray, positions: list[np.ndarray]) -> dict:
    """:func:`falling_measures` of frames already read (times [s], positions [a_p])."""
    params = traj.params
    radius0 = float(traj.config.info.get("R") or falling.initial_radius(positions[0]))
    series = falling.falling_series(times, positions, radius0, params.u_s / params.a_p)  # speeds over U_s
    return dict(series, radius0=radius0, events=asdict(falling.falling_events(series)))


# ----------------------------------------------------------------------------- across replicas


def _band(series: list[dict], tkey: str, vkey: str) -> dict:
    b = replicas.ensemble_band([s[tkey] for s in series], [s[vkey] for s in series])
    return {"times": b.times, "mean": b.mean, "std": b.std, "count": b.count}


def group_summary(runs: list[dict]) -> dict:
    """Ensemble statistics of the analyses of replicas of one (set-up, a_p): bands of every measure
    across replicas at matching times, pooled final heads, their Gaussian fit."""
    first = runs[0]
    out: dict[str, Any] = {
        "setup": first["setup"],
        "plane": first["plane"],
        "a_p": first["a_p"],
        "a_p_mm": first["a_p"] * 1e3,
        "n": first["n"],
        "n_replicas": len(runs),
        "t_end": first["t_end"],
        "runs": [r.get("source") for r in runs],
    }
    out["v_f_over_v_s"] = _band([r["front"] for r in runs], "times", "v_f_over_v_s")
    if all("heads" in r for r in runs):
        hd = [dict(r["heads"], times=r["samples"]["times"]) for r in runs]
        out["heads"] = {k: _band(hd, "times", k) for k in ("count", "n_head_particles", "w_h", "l_h", "aspect", "v_f_over_v_s")}
        fin = [r["final_heads"] for r in runs]
        counts = np.array([f["count"] for f in fin], float)
        m, s, _ = replicas.mean_std(counts[:, None])
        widths = replicas.pooled([f["w_h"] for f in fin])
        g = gaussian_fit(widths)
        out["final_heads"] = {
            "count_mean": float(m[0]),
            "count_std": float(s[0]),
            "counts": counts,
            "w_h_all": widths,
            "w_h_mean": g["mean"],
            "w_h_std": g["std"],
            "w_h_gaussian_fit": g,
            "l_h_all": replicas.pooled([f["l_h"] for f in fin]),
        }
        w_over_l = out["heads"]["aspect"]["mean"]
        late = np.asarray(w_over_l, float)[len(w_over_l) // 4 :]
        out["heads"]["aspect_late_mean"] = float(np.nanmean(late)) if np.isfinite(late).any() else float("nan")
    if all("angle" in r for r in runs):
        out["phi_f"] = _band([r["angle"] for r in runs], "times", "phi_f")
        out["chain_length"] = _band([r["angle"] for r in runs], "times", "chain_length")
        td = [dict(r["thickness"], times=r["samples"]["times"]) for r in runs]
        out["thickness"] = {k: _band(td, "times", k) for k in ("head", "tail", "ratio")}
    if all("falling" in r for r in runs):
        fd = [r["falling"] for r in runs]
        out["falling"] = {k: _band(fd, "times", k) for k in ("fall", "speed", "leaked", "clouds", "aspect", "axis_fraction")}
        out["falling"]["events"] = [f["events"] for f in fd]
    return out


def width_vs_radius(groups: list[dict], setup: str) -> dict | None:
    """Mean head width [mm] against a_p [mm] over the groups of ``setup``, with a linear fit (Fig. 9c)."""
    rows = [g for g in groups if g["setup"] == setup and "final_heads" in g]
    if not rows:
        return None
    a_mm = np.array([g["a_p_mm"] for g in rows])
    w_mm = np.array([g["final_heads"]["w_h_mean"] * g["a_p_mm"] for g in rows])
    s_mm = np.array([g["final_heads"]["w_h_std"] * g["a_p_mm"] for g in rows])
    return {"setup": setup, "a_p_mm": a_mm, "w_h_mean_mm": w_mm, "w_h_std_mm": s_mm, "linear_fit_mm": linear_fit(a_mm, w_mm)}


# ----------------------------------------------------------------------------- runs on disk


def load_trajectory(item) -> tuple[Any, str | None]:
    """A Trajectory from a run folder (:func:`powdercloud.runs.read_run`) or a Trajectory given as is,
    and the folder it came from (None for a Trajectory)."""
    if hasattr(item, "frames") and hasattr(item, "config"):
        return item, None
    from ..runs import read_run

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
    result : dict
        ``groups`` (statistics across replicas per group), ``w_h_vs_a_p``, ``paper_reference`` (the
        paper's reported numbers, :data:`powdercloud.facts.REPORTED`) and ``per_run`` (every run's
        :func:`analyze_trajectory`): what ``analysis.json`` holds.
    keys : list of tuple
        The groups' keys (:func:`_group_key`), sorted.
    per_group : dict
        Key to the runs' analyses.
    examples : dict
        Key to the first replica's Trajectory (the one the snapshot figures draw).
    """

    result: dict
    keys: list
    per_group: dict
    examples: dict

    @classmethod
    def from_groups(cls, groups: Sequence[tuple[Sequence[dict], Any]]) -> RunsAnalysis:
        """The analysis of groups already formed: pairs of (the replicas' :func:`analyze_trajectory`
        results, the Trajectory the group's figures draw; its set-up, a_p and kernel key the group)."""
        per_group: dict[tuple, list[dict]] = {}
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
        summaries = [dict(group_summary(per_group[key]), kernel=key[4], parameters={k: parameters[key].get(k) for k in differ}) for key in keys]
        paper_kernel = [g for g in summaries if g["kernel"] == "paper"]  # the paper's w_h(a_p) is for its kernel
        result: dict[str, Any] = {
            "format": "powdercloud-analysis/1",
            "groups": summaries,
            "differing_parameters": differ,
            "w_h_vs_a_p": {s: w for s in ("rectangle", "circle") if (w := width_vs_radius(paper_kernel, s))},
            "paper_reference": {name: asdict(r) for name, r in facts.REPORTED.items()},
            "per_run": [r for key in keys for r in per_group[key]],
        }
        return cls(result, keys, per_group, examples)

    @property
    def groups(self) -> list[dict]:
        """Ensemble statistics per group, in the order of :attr:`keys`."""
        return self.result["groups"]

    def rows(self) -> list[dict]:
        """The main observables per group with intervals over replicas, one row per point of a sweep
        (:func:`powdercloud.analysis.sweep.sweep_rows`)."""
        return sweep_rows(self.result, [self.per_group[key] for key in self.keys])

    def table(self) -> Any:
        """:meth:`rows` as a pandas DataFrame where pandas is installed, else a numpy structured array."""
        return as_table(self.rows())

    def write(self, out_dir: str | os.PathLike, figures: Sequence = ()) -> dict:
        """Write ``analysis.json`` (with the list of ``figures``) into ``out_dir``; return it as read back."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        text = json.dumps(json_ready(dict(self.result, figures=[str(p) for p in figures])), indent=1, allow_nan=False)
        (out_dir / "analysis.json").write_text(text + "\n")
        return json.loads(text)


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
    groups: dict[tuple, tuple[list[dict], Any]] = {}
    for k, item in enumerate(track(run_dirs, "analysing runs", enabled=progress)):
        traj, source = load_trajectory(item)
        res = analyze_trajectory(traj, samples=samples)
        res["source"] = source if source is not None else f"trajectory {k}"
        groups.setdefault(_group_key(traj), ([], traj))[0].append(res)  # the first replica of each group is drawn
    return RunsAnalysis.from_groups(list(groups.values()))
