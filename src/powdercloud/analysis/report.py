"""Analysis of runs: every measurement of the paper per run, ensemble statistics per (set-up, a_p),
``analysis.json`` and the figures.

:func:`analyze_trajectory` measures one run (pure: a :class:`~powdercloud.simulation.Trajectory` in,
a JSON-ready dict out).  :func:`analyze_runs` reads run folders (or takes trajectories), groups them by
set-up and particle radius, computes mean and standard deviation across replicas, writes
``analysis.json`` and every figure into ``out_dir`` and returns the analysis.  :func:`make_movie`
animates one run.

Sampling: front quantities at every frame; head sizes, head counts, φ_f and the thickness ratio at
the 20 times ``k t_end / 20`` (k = 1..20, the nearest frames; §4.2), φ_f also at t = 0 (§4.3 quotes
the initial angle).  The front speed uses centred differences over ±h frames with
``h = max(1, round(0.01 F))`` for F frames (a window of about 2 % of the run).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import angle as angle_mod
from . import ensemble, front, heads

__all__ = ["PAPER_REFERENCE", "analyze_trajectory", "analyze_runs", "make_movie", "speed_half_window", "SNAPSHOT_FRACTIONS"]

PAPER_REFERENCE = {
    "circle_v_f_over_v_s_range": [30, 70],
    "rectangle_v_f_over_v_s_range": [20, 28],
    "circle_w_h_over_l_h": 4.0,
    "rectangle_head_count": {"1.0": [17.20, 1.69], "2.5": [13.95, 1.94], "5.0": [14.85, 1.35]},
    "triangle_phi_f_deg": "from about 90 toward 60",
    "triangle_thickness_ratio": "front more than twice the rear",
}
"""Numbers the paper reports, for comparison in analysis.json (a_p keys in mm; count as [mean, std])."""

SNAPSHOT_FRACTIONS = {
    "circle": (0.0, 0.2, 0.49, 1.0),  # Fig. 4: t = 0, 1, 2.45, 5 ms of 5 ms
    "rectangle": (0.0, 0.2, 1.0),  # Fig. 6a-c: 0, 1, 5 ms
    "triangle": (0.0, 0.4, 1.0),  # Fig. 7a-c: 0, 2, 5 ms
}
VECTOR_FRACTION = 0.49  # Fig. 5b is Fig. 4c
HEAD_EXAMPLE_FRACTION = 0.49  # Fig. 8
ANGLE_EXAMPLE_FRACTION = 0.4  # Fig. 10a, as Fig. 7b
SETUP_ORDER = {"circle": 0, "rectangle": 1, "triangle": 2}


def speed_half_window(n_frames: int) -> int:
    """Half-width of the front-speed stencil in frames: max(1, round(0.01 F))."""
    return max(1, int(round(0.01 * n_frames)))


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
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


def analyze_trajectory(traj, *, samples: int = ensemble.SAMPLES, half_window: int | None = None) -> dict:
    """Every measurement of one run (dimensionless lengths in a_p, times in s, speeds over v_s).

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
        and ``thickness`` (per sample: ``head``, ``tail`` [a_p], ``ratio``).
    """
    if not traj.frames:
        raise ValueError("the trajectory has no frames")
    params, config = traj.params, traj.config
    plane = config.plane
    times, pos, vel, radii = _frame_arrays(traj)
    t_red = np.array([f.time for f in traj.frames], dtype=np.float64)
    h = speed_half_window(len(times)) if half_window is None else int(half_window)
    x_front = np.array([front.front_position(p, radii, plane) for p in pos])
    v_rel = front.normalized_front_speed(t_red, x_front, params.v_s_dimensionless, h) if len(times) > 1 else np.full(len(times), np.nan)
    t_end = float(times[-1])
    out: dict[str, Any] = {
        "setup": config.name,
        "plane": plane,
        "a_p": float(params.a_p),
        "n": int(config.n),
        "t_end": t_end,
        "v_s": float(params.v_s),
        "front": {"times": times, "x_front": x_front, "v_f_over_v_s": v_rel, "half_window": h},
    }
    if t_end <= 0:
        return out
    st = ensemble.sample_times(t_end, samples)
    idx = ensemble.nearest_frames(times, st)
    out["samples"] = {"times": st, "frames": idx}
    if plane == "xy":
        rows = {k: [] for k in ("count", "n_head_particles", "w_h", "l_h", "aspect", "v_f_over_v_s")}
        for k in idx:
            det = heads.find_heads(pos[k])
            shapes = heads.measure_heads(pos[k], det)
            main = max(shapes, key=lambda s: s.n_particles) if shapes else None
            rows["count"].append(det.n_heads)
            rows["n_head_particles"].append(det.n_head_particles)
            rows["w_h"].append(main.w_h if main else np.nan)
            rows["l_h"].append(main.l_h if main else np.nan)
            rows["aspect"].append(main.aspect if main else np.nan)
            rows["v_f_over_v_s"].append(v_rel[k])
        out["heads"] = {k: np.asarray(v, float) for k, v in rows.items()}
        det = heads.find_heads(pos[-1])
        shapes = heads.measure_heads(pos[-1], det)
        out["final_heads"] = {
            "count": det.n_heads,
            "w_h": np.array([s.w_h for s in shapes]),
            "l_h": np.array([s.l_h for s in shapes]),
            "n_particles": np.array([s.n_particles for s in shapes]),
        }
    elif plane == "xz":
        aidx = np.concatenate([[0], idx])
        phi, length = [], []
        for k in aidx:
            fa = angle_mod.frontal_angle(pos[k])
            phi.append(fa.phi_f)
            length.append(len(fa.chain))
        out["angle"] = {"times": times[aidx], "phi_f": np.asarray(phi), "chain_length": np.asarray(length)}
        th = [angle_mod.thickness_ratio(pos[k], radii) for k in idx]
        out["thickness"] = {
            "head": np.array([t.head for t in th]),
            "tail": np.array([t.tail for t in th]),
            "ratio": np.array([t.ratio for t in th]),
        }
    return out


# ----------------------------------------------------------------------------- ensembles


def _band(series: list[dict], tkey: str, vkey: str) -> dict:
    b = ensemble.ensemble_band([s[tkey] for s in series], [s[vkey] for s in series])
    return {"times": b.times, "mean": b.mean, "std": b.std, "count": b.count}


def _group_summary(runs: list[dict]) -> dict:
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
        m, s, _ = ensemble.mean_std(counts[:, None])
        widths = ensemble.pooled([f["w_h"] for f in fin])
        from ..figures import gaussian_fit

        g = gaussian_fit(widths)
        out["final_heads"] = {
            "count_mean": float(m[0]),
            "count_std": float(s[0]),
            "counts": counts,
            "w_h_all": widths,
            "w_h_mean": g["mean"],
            "w_h_std": g["std"],
            "w_h_gaussian_fit": g,
            "l_h_all": ensemble.pooled([f["l_h"] for f in fin]),
        }
        w_over_l = out["heads"]["aspect"]["mean"]
        late = np.asarray(w_over_l, float)[len(w_over_l) // 4 :]
        out["heads"]["aspect_late_mean"] = float(np.nanmean(late)) if np.isfinite(late).any() else float("nan")
    if all("angle" in r for r in runs):
        out["phi_f"] = _band([r["angle"] for r in runs], "times", "phi_f")
        out["chain_length"] = _band([r["angle"] for r in runs], "times", "chain_length")
        td = [dict(r["thickness"], times=r["samples"]["times"]) for r in runs]
        out["thickness"] = {k: _band(td, "times", k) for k in ("head", "tail", "ratio")}
    return out


def _width_vs_radius(groups: list[dict], setup: str) -> dict | None:
    rows = [g for g in groups if g["setup"] == setup and "final_heads" in g]
    if not rows:
        return None
    from ..figures import linear_fit

    a_mm = np.array([g["a_p_mm"] for g in rows])
    w_mm = np.array([g["final_heads"]["w_h_mean"] * g["a_p_mm"] for g in rows])
    s_mm = np.array([g["final_heads"]["w_h_std"] * g["a_p_mm"] for g in rows])
    return {"setup": setup, "a_p_mm": a_mm, "w_h_mean_mm": w_mm, "w_h_std_mm": s_mm, "linear_fit_mm": linear_fit(a_mm, w_mm)}


# ----------------------------------------------------------------------------- runs on disk


def _load(item):
    """A Trajectory from a run folder (``powdercloud.io.read_run``) or a Trajectory given as is."""
    if hasattr(item, "frames") and hasattr(item, "config"):
        return item, None
    from ..io import read_run

    return read_run(item), str(item)


def _group_key(traj) -> tuple:
    return (SETUP_ORDER.get(traj.config.name, 99), traj.config.name, round(float(traj.params.a_p), 12))


def analyze_runs(run_dirs: Sequence, out_dir: str | os.PathLike, *, figures: bool = True, samples: int = ensemble.SAMPLES) -> dict:
    """Analyse runs, write ``analysis.json`` and the figures into ``out_dir``; return the analysis.

    Parameters
    ----------
    run_dirs : sequence
        Run folders (read with :func:`powdercloud.io.read_run`) or Trajectory objects.
    out_dir : path
        Created if needed.
    figures : bool
        Whether to draw the figures (PNG and PDF).
    samples : int
        Number of sample times for head sizes and angles (the paper's 20).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    per_group: dict[tuple, list[dict]] = {}
    examples: dict[tuple, Any] = {}
    for k, item in enumerate(run_dirs):
        traj, source = _load(item)
        res = analyze_trajectory(traj, samples=samples)
        res["source"] = source if source is not None else f"trajectory {k}"
        key = _group_key(traj)
        per_group.setdefault(key, []).append(res)
        if key not in examples:
            examples[key] = traj  # the first replica of each group is drawn
    if not per_group:
        raise ValueError("no runs to analyse")
    groups = [_group_summary(per_group[key]) for key in sorted(per_group)]
    keys = sorted(per_group)
    result: dict[str, Any] = {
        "format": "powdercloud-analysis/1",
        "groups": groups,
        "w_h_vs_a_p": {s: _width_vs_radius(groups, s) for s in ("rectangle", "circle") if _width_vs_radius(groups, s)},
        "paper_reference": PAPER_REFERENCE,
        "per_run": [r for key in keys for r in per_group[key]],
        "figures": [],
    }
    if figures:
        result["figures"] = [str(p) for p in _draw_all(groups, keys, examples, per_group, out_dir)]
    text = json.dumps(_clean(result), indent=1, allow_nan=False)
    (out_dir / "analysis.json").write_text(text + "\n")
    return json.loads(text)


# ----------------------------------------------------------------------------- figures of a set of runs


def _representative(keys: list[tuple], setup: str) -> tuple | None:
    """The group drawn for snapshots: a_p = 5 mm if present, else the largest radius."""
    cand = [k for k in keys if k[1] == setup]
    if not cand:
        return None
    five = [k for k in cand if abs(k[2] - 5e-3) < 1e-9]
    return five[0] if five else max(cand, key=lambda k: k[2])


def _label(a_p: float) -> str:
    return f"$a_\\mathrm{{p}}$ = {a_p * 1e3:g} mm"


def _behind(traj) -> float:
    ext = np.ptp(np.asarray(traj.frames[0].positions), axis=0)
    return 1.2 * float(max(ext.max(), 20.0))


def _draw_all(groups, keys, examples, per_group, out_dir: Path) -> list[Path]:
    from .. import figures as F

    files: list[Path] = []

    def save(fig_fn, name, *args, **kwargs):
        fig_fn(*args, path=out_dir / name, **kwargs)
        files.extend([out_dir / f"{name}.png", out_dir / f"{name}.pdf"])

    save(F.fig2_induced_field, "fig02_induced_field")
    # Fig. 3: initial states of one replica per set-up
    setups = []
    for name in ("circle", "rectangle", "triangle"):
        key = _representative(keys, name)
        if key is not None:
            tr = examples[key]
            setups.append({"positions": tr.frames[0].positions, "radii": tr.config.radii, "plane": tr.config.plane,
                           "title": f"{name} ({_label(tr.params.a_p)})", "a_p": tr.params.a_p})
    if setups:
        save(F.fig3_setups, "fig03_setups", setups)
    # front-speed bands per set-up
    by_setup: dict[str, list[dict]] = {}
    for g in groups:
        by_setup.setdefault(g["setup"], []).append(g)
    names = {"circle": "fig05a_front_speed_circle", "rectangle": "fig06d_front_speed_rectangle", "triangle": "fig07d_front_speed_triangle"}
    for setup, gs in by_setup.items():
        curves = [{"times": g["v_f_over_v_s"]["times"], "mean": g["v_f_over_v_s"]["mean"], "std": g["v_f_over_v_s"]["std"],
                   "label": _label(g["a_p"])} for g in gs]
        save(F.fig_front_speed, names.get(setup, f"front_speed_{setup}"), curves, title=f"Front speed ({setup})")
    # snapshots
    for setup in ("circle", "rectangle", "triangle"):
        key = _representative(keys, setup)
        if key is None:
            continue
        tr = examples[key]
        a_p = float(tr.params.a_p)
        times = np.asarray(tr.times)
        t_end = times[-1]
        radii = tr.config.radii
        res = per_group[key][0]
        snaps = []
        for frac in SNAPSHOT_FRACTIONS[setup]:
            k = int(ensemble.nearest_frames(times, [frac * t_end])[0])
            p = tr.frames[k].positions
            s = {"positions": p, "radii": radii, "time": times[k]}
            if tr.config.plane == "xy":
                s["head"] = heads.find_heads(p).in_head
            elif setup == "triangle" and 0 < frac < 1:
                s["velocities"] = tr.frames[k].velocities
                s["v_f"] = res["front"]["v_f_over_v_s"][k] * tr.params.v_s_dimensionless
            snaps.append(s)
        behind = _behind(tr)
        if setup == "circle":
            save(F.fig4_circle, "fig04_circle", snaps, behind=behind, a_p=a_p)
            k = int(ensemble.nearest_frames(times, [VECTOR_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            vf = res["front"]["v_f_over_v_s"][k] * tr.params.v_s_dimensionless
            det = heads.find_heads(p)
            save(F.fig5b_velocity_vectors, "fig05b_velocity_vectors", p, radii, tr.frames[k].velocities, vf,
                 head=det.in_head, v_s=tr.params.v_s_dimensionless, behind=0.6 * behind, time=times[k], a_p=a_p)
            k = int(ensemble.nearest_frames(times, [HEAD_EXAMPLE_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            dn = heads.find_heads(p, index="n")
            dp = heads.find_heads(p)
            targets = [dict(s.targets, w_h=s.w_h, l_h=s.l_h) for s in heads.measure_heads(p, dp)]
            save(F.fig8_heads, "fig08_heads", p, radii, dn.in_head, dp.in_head, targets, behind=0.6 * behind, time=times[k], a_p=a_p)
        elif setup == "rectangle":
            save(F.fig6_rectangle, "fig06abc_rectangle", snaps, behind=behind, a_p=a_p)
        else:
            save(F.fig7_triangle, "fig07abc_triangle", snaps, behind=behind, a_p=a_p)
            k = int(ensemble.nearest_frames(times, [ANGLE_EXAMPLE_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            fa = angle_mod.frontal_angle(p)
            series = [{"times": g["phi_f"]["times"], "mean": g["phi_f"]["mean"], "std": g["phi_f"]["std"], "label": _label(g["a_p"])}
                      for g in by_setup.get("triangle", []) if "phi_f" in g]
            save(F.fig10_frontal_angle, "fig10_frontal_angle", p, radii, fa, series, time=times[k], a_p=a_p)
    # Fig. 9
    circ = [g for g in by_setup.get("circle", []) if "heads" in g]
    if circ:
        series = [{"times": g["heads"]["w_h"]["times"], "w_mean": g["heads"]["w_h"]["mean"], "w_std": g["heads"]["w_h"]["std"],
                   "l_mean": g["heads"]["l_h"]["mean"], "l_std": g["heads"]["l_h"]["std"], "label": _label(g["a_p"])} for g in circ]
        save(F.fig9a_head_size, "fig09a_head_size", series)
    rect = [g for g in by_setup.get("rectangle", []) if "final_heads" in g]
    if rect:
        widths = {_label(g["a_p"]): g["final_heads"]["w_h_all"] for g in rect}
        fit = _label(5e-3) if any(abs(g["a_p"] - 5e-3) < 1e-9 for g in rect) else None
        save(F.fig9b_width_histogram, "fig09b_width_histogram", widths, fit_label=fit)
        wr = _width_vs_radius(groups, "rectangle")
        save(F.fig9c_width_vs_radius, "fig09c_width_vs_radius", wr["a_p_mm"], wr["w_h_mean_mm"], wr["w_h_std_mm"])
    xy = [(key, per_group[key]) for key in keys if per_group[key][0]["plane"] == "xy"]
    if xy:
        series = []
        for key, runs in xy:
            n = np.concatenate([r["heads"]["n_head_particles"] for r in runs])
            v = np.concatenate([r["heads"]["v_f_over_v_s"] for r in runs])
            series.append({"n_head": n, "v_f": v, "label": f"{key[1]}, {_label(key[2])}"})
        save(F.fig_head_size_vs_speed, "head_size_vs_speed", series)
    return files


# ----------------------------------------------------------------------------- movie


def make_movie(run_dir, path: str | os.PathLike, *, fps: int = 10, max_frames: int = 200, color_heads: bool = True) -> Path:
    """Animate one run (a folder, or a Trajectory) into ``path`` (.mp4 or .gif); heads coloured in x–y."""
    from ..figures import render_movie

    traj, _ = _load(run_dir)
    n = len(traj.frames)
    take = np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int))
    pos = np.stack([traj.frames[k].positions for k in take])
    masks = None
    if color_heads and traj.config.plane == "xy":
        masks = [heads.find_heads(p).in_head for p in pos]
    return render_movie(np.asarray(traj.times)[take], pos, traj.config.radii, path, plane=traj.config.plane,
                        heads=masks, fps=fps, behind=_behind(traj), a_p=float(traj.params.a_p))
