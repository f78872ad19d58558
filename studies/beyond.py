"""Beyond the paper: hydrodynamics that feel the slope, and 3D clouds on it (docs/beyond.md).

    python studies/beyond.py                  # run what is missing, then write docs/beyond/
    python studies/beyond.py --draw-only      # only analyse the runs there are and draw
    python studies/beyond.py --studies large  # start or continue the N = 20 000 cap (hours), then draw it

Three ensembles, run on Dask like any other (finished members are skipped, interrupted ones resumed):

* ``examples/wall.toml``: the circle and the triangle at a_p = 5 mm, N = 2000, to t = 5 ms, with the
  paper's kernel, the symmetric RPY tensor and RPY corrected for the no-slip slope (``rpy-wall``),
  each kernel from the same packing;
* ``examples/wall_lub.toml``: the near-wall kernel ``rpy-wall-lub`` against the paper's and
  ``rpy-wall``, the circle to 5 ms and the triangle to 1.5 ms, from the same packings
  (``--studies wall_lub``);
* ``examples/clouds3d.toml``: the 3D cap, box and prism at a_p = 5 mm, N = 2000, to t = 5 ms;

and one large run, ``large``: the cap of N = 20 000 to t = 5 ms, 8 h 52 min of two cores, run in four sessions.  Its folder,
``docs/beyond/cap20000``, is committed: its trajectory keeps the frames at 0, 1.25, 2.5, 3.75 and 5
ms (``run.trajectory_every = 25``), its table every frame, and its checkpoint, from which each session
continued it on a new machine; it is finished, so running ``large`` again only draws it.

Writes ``docs/beyond/numbers.json`` (every number docs/beyond.md quotes; a study with no runs here
keeps its numbers) and its figures there: the front speed and the late snapshots of each set-up by
kernel, and 3D snapshots with the heads found in 3D and the front seen from above.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

from powdercloud import figures as F
from powdercloud import runs
from powdercloud.analysis import clouds, heads
from powdercloud.analysis.results import RunAnalysis
from powdercloud.analysis.runs import analyze_trajectory, json_ready
from powdercloud.ensemble import load_spec, run_ensemble
from powdercloud.figures.clouds import fig_cloud_snapshots
from powdercloud.runs import read_run
from powdercloud.runs.files import MANIFEST

ROOT = Path(__file__).resolve().parent.parent
KERNEL_LABEL = {
    "paper": "paper (Eq. 3)",
    "rpy": "RPY, free space",
    "rpy-wall": "RPY with the no-slip slope",
    "rpy-wall-lub": "RPY with the slope, exact near it",
}
SNAPSHOT_FRACTIONS = (0.0, 0.25, 0.5, 1.0)
LARGE = ROOT / "docs" / "beyond" / "cap20000"
LARGE_SETUP, LARGE_OVERRIDES = "cap", {"setup.n": 20000, "run.trajectory_every": 25}
"""The large run: the cap at N = 20 000, to the paper's 5 ms, keeping every 25th frame (every 1.25 ms)."""


def front_numbers(res: RunAnalysis) -> dict:
    """v_f / v_s at the start, its peak (and when) and at the end, from a run's analysis."""
    front = res.measures.front
    t, v = front.times, front.v_f_over_v_s
    k = int(np.nanargmax(v))
    return {
        "v_start": float(v[0]),
        "v_peak": float(v[k]),
        "t_peak_ms": float(t[k] * 1e3),
        "v_end": float(v[-1]),
        "x_front_end_a_p": float(front.x_front[-1] - front.x_front[0]),
    }


def late_mean(values) -> float:
    """Mean over the second half of the samples (NaN-aware)."""
    v = np.asarray(values, float)
    return float(np.nanmean(v[len(v) // 2 :]))


def wall_study(root: Path, out: Path, prefix: str = "wall") -> dict:
    """Front speed, head shape and frontal angle of each set-up by kernel, compared at the latest time
    every kernel's run of the set-up has reached (the paper's end time once all have finished); the
    figures are ``<prefix>_front_speed_<setup>`` and ``<prefix>_snapshots_<setup>``."""
    numbers: dict = {}
    runs: dict[str, list] = {}
    for folder in sorted(root.glob("*-kernel-*/r00")):
        traj = read_run(folder)
        runs.setdefault(traj.config.name, []).append(traj)
    by_setup: dict[str, list] = {}
    for setup, trajs in runs.items():
        t_common = min(t.frames[-1].time for t in trajs)
        for full in trajs:
            traj = replace(full, frames=[f for f in full.frames if f.time <= t_common * (1 + 1e-12)])
            res = analyze_trajectory(traj)
            row = front_numbers(res)
            row["t_end_ms"] = float(traj.times[-1] * 1e3)
            last = traj.frames[-1].positions
            if traj.config.plane == "xy":
                det = heads.find_heads(last)
                shapes = heads.measure_heads(last, det)
                main = max(shapes, key=lambda s: s.n_particles) if shapes else None
                row.update(
                    heads_end=det.n_heads,
                    head_particles_end=det.n_head_particles,
                    w_h_end=main.w_h if main else None,
                    l_h_end=main.l_h if main else None,
                    aspect_late=late_mean(res.slope.heads.aspect),
                )
                mask = det.in_head
            else:
                sec = res.section
                row.update(
                    phi_f_end=float(sec.angle.phi_f[-1]),
                    phi_f_late=late_mean(sec.angle.phi_f[1:]),
                    phi_f_late_std=float(np.nanstd(sec.angle.phi_f[1:][10:])),
                    thickness_ratio_late=late_mean(sec.thickness.ratio),
                    head_thickness_end=float(sec.thickness.head[-1]),
                )
                mask = None
            numbers[f"{setup}/{traj.kernel}"] = row
            by_setup.setdefault(setup, []).append((traj, res, mask))
    for setup, items in by_setup.items():
        curves = [F.Curve(r.measures.front.times, r.measures.front.v_f_over_v_s, label=KERNEL_LABEL.get(t.kernel, t.kernel)) for t, r, _ in items]
        F.fig_front_speed(curves, out / f"{prefix}_front_speed_{setup}", title=f"Front speed ({setup}, $a_p$ = 5 mm), by kernel")
        plane = items[0][0].config.plane
        snaps = [
            F.Snapshot(t.frames[-1].positions, t.config.radii, float(t.times[-1]), head=m, label=KERNEL_LABEL.get(t.kernel, t.kernel))
            for t, _, m in items
        ]
        F.fig_snapshots(
            snaps,
            out / f"{prefix}_snapshots_{setup}",
            plane=plane,
            a_p=items[0][0].params.a_p,
            behind=60.0 if plane == "xy" else 120.0,
            columns=1 if plane == "xz" else len(snaps),
            suptitle=f"{setup} at the end, by kernel" + (" (blue: head particles)" if plane == "xy" else ""),
        )
    return numbers


def cloud_sample(positions: np.ndarray, radii: np.ndarray, time: float) -> tuple[dict, np.ndarray]:
    """What docs/beyond.md quotes of one 3D frame (heads, lobes and clefts, frontal angles in slices,
    height), and the mask of its head particles."""
    found = clouds.find_heads_3d(positions, radii)
    mask = np.zeros(len(positions), bool)
    for h in found:
        mask[h.members] = True
    lc = clouds.lobes_and_clefts(positions, radii)
    _, phi = clouds.slice_angles(positions)
    main = max(found, key=lambda h: h.n_particles) if found else None
    row = {
        "t_ms": float(time * 1e3),
        "heads": len(found),
        "head_particles": int(mask.sum()),
        "main_width": main.width if main else None,
        "main_length": main.length if main else None,
        "main_height": main.height if main else None,
        "lobes": len(lc.lobes),
        "clefts": len(lc.clefts),
        "lobe_spacing": lc.spacing,
        "phi_f_mean": float(np.nanmean(phi)) if len(phi) else None,
        "phi_f_std": float(np.nanstd(phi)) if len(phi) else None,
        "slices": len(phi),
        "height_max": float((positions[:, 2] + radii).max()),
    }
    return row, mask


def cloud_study(root: Path, out: Path) -> dict:
    """3D clouds: front speed, heads, lobes and clefts, frontal angles across the front, snapshots."""
    numbers: dict = {}
    for folder in sorted(root.glob("*/r00")):
        traj = read_run(folder)
        res = analyze_trajectory(traj)
        row = front_numbers(res)
        times = traj.times
        series = []
        snaps = []
        for frac in SNAPSHOT_FRACTIONS:
            k = int(np.argmin(np.abs(times - frac * times[-1])))
            sample, mask = cloud_sample(traj.frames[k].positions, traj.config.radii, times[k])
            series.append(sample)
            snaps.append(F.Snapshot(traj.frames[k].positions, traj.config.radii, float(times[k]), head=mask))
        row["samples"] = series
        numbers[traj.config.name] = row
        fig_cloud_snapshots(snaps, out / f"cloud_{traj.config.name}", a_p=traj.params.a_p)
    return numbers


def run_large(folder: Path) -> None:
    """Start the large run, or continue it from its newest checkpoint (after an interruption, or on a
    new machine from the committed folder).  Stopping it (Ctrl-C: it checkpoints at the next frame)
    is not an error: the study goes on to draw what it has."""
    try:
        if (folder / MANIFEST).exists():
            runs.resume(folder, progress=True)
        else:
            runs.start(LARGE_SETUP, folder, overrides=LARGE_OVERRIDES, progress=True)
    except runs.RunInterrupted as exc:
        print(f"{exc}; drawing it as far as it has run")


def large_study(folder: Path, out: Path) -> dict:
    """The large cap as far as it has run: its cost (wall time, sessions, evaluations), the front
    speed of every frame (from the table), and the 3D samples of the frames its trajectory keeps."""
    if not (folder / MANIFEST).exists():
        return {}
    run = runs.open_run(folder)
    table = run.observables()
    traj = run.trajectory()
    t, v = table["time_s"], table["front_speed_over_v_s"]
    ok = np.isfinite(v)
    k = int(np.nanargmax(v)) if ok.any() else 0
    a_p = run.params.a_p
    row = {
        "n": run.config.setup.n,
        "state": run.state,
        "t_reached_ms": float(t[-1] * 1e3),
        "t_end_ms": float(run.config.run.t_end_ms),
        "frames": len(t),
        "sessions": int(run.status.get("sessions", 1)),
        "wall_s": float(table["wall_s"][-1]),
        "evaluations": float(table["n_far"][-1]),
        "steps": int(np.nansum(table["steps"])),
        "stages_per_step": float(np.nansum(table["steps"] * table["stages_per_step"]) / np.nansum(table["steps"])),
        "v_first": float(v[ok][0]) if ok.any() else None,
        "v_peak": float(v[k]) if ok.any() else None,
        "t_peak_ms": float(t[k] * 1e3),
        "v_last": float(v[ok][-1]) if ok.any() else None,
        "x_front_advance_a_p": float((table["front_x_m"][-1] - table["front_x_m"][0]) / a_p),
        "peak_overlap_a_p": float(np.nanmax(table["peak_overlap_a_p"])),
    }
    samples, snaps = [], []
    for frame in traj.frames:
        sample, mask = cloud_sample(frame.positions, traj.config.radii, frame.time * run.params.time_unit)
        samples.append(sample)
        snaps.append(F.Snapshot(frame.positions, traj.config.radii, float(frame.time * run.params.time_unit), head=mask))
    row["samples"] = samples
    reached = "" if run.state == "finished" else f", run to {row['t_reached_ms']:.3g} of {row['t_end_ms']:g} ms"
    fig_cloud_snapshots(snaps, out / "cloud_cap20000", a_p=a_p)
    F.fig_front_speed(
        [F.Curve(t[ok], v[ok], label=f"cap, N = {row['n']}")],
        out / "cloud_cap20000_front_speed",
        title=f"Front speed of the 3D cap, N = {row['n']}{reached}",
    )
    return row


ENSEMBLE_STUDIES = {"wall": wall_study, "wall_lub": partial(wall_study, prefix="wall_lub"), "clouds3d": cloud_study}
"""The studies of an ensemble (examples/<name>.toml), each analysing the ensemble's folder."""
STUDIES = (*ENSEMBLE_STUDIES, "large")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "ensembles", help="where the ensembles' folders go")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "beyond", help="where numbers.json and the figures go")
    ap.add_argument("--draw-only", action="store_true", help="run nothing; analyse the runs there are")
    ap.add_argument(
        "--studies",
        nargs="+",
        choices=STUDIES,
        default=["wall", "clouds3d"],
        help="which studies to run and draw (default wall clouds3d; large took 8 h 52 min; it continues from its folder, or only draws it when finished)",
    )
    ap.add_argument("--workers", type=int, default=None, help="worker processes of the local Dask cluster")
    args = ap.parse_args()
    specs = {name: load_spec(ROOT / "examples" / f"{name}.toml") for name in ENSEMBLE_STUDIES if name in args.studies}
    if not args.draw_only:
        for spec in specs.values():
            status = run_ensemble(spec, args.runs / spec.name, workers=args.workers, progress=True)
            print(status.table())
        if "large" in args.studies:
            run_large(LARGE)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "numbers.json"
    numbers = json.loads(path.read_text()) if path.exists() else {}
    found = {name: ENSEMBLE_STUDIES[name](args.runs / spec.name, args.out) for name, spec in specs.items()}
    if "large" in args.studies:
        found["large"] = large_study(LARGE, args.out)
    for name, result in found.items():
        if result:
            numbers[name] = result
        else:
            print(f"{name}: no runs here; its numbers in {path} are kept")
    path.write_text(json.dumps(json_ready(numbers), indent=1) + "\n")
    print(json.dumps(json_ready({k: numbers[k] for k in found if k in numbers}), indent=1))


if __name__ == "__main__":
    main()
