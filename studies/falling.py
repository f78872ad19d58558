"""The falling cloud: a ball of N particles settling in unbounded fluid, against the literature
(docs/falling.md).

    python studies/falling.py              # run what is missing into runs/falling/, then write docs/falling/
    python studies/falling.py --draw-only  # only measure the runs there are and draw
    python studies/falling.py --threads 1  # where the cores are shared: numba's threads then wait on each
                                           # other (at N = 300, 10x slower on two busy cores)

The set-up ``sphere`` (plane "free": no slope, gravity along -z), the paper's particles (a_p = 5 mm,
polydispersity 5 %, the paper kernel), volume fraction 0.05, for N = 300, 1000 and 3000 over
several seeds (:data:`ENSEMBLES`), each for the time it would take to fall :data:`FALL` initial
radii at its initial speed, times its :data:`SPANS` (it slows as it leaks, and falls less); frames
every FALL / FRAMES R0 at every N, so that a longer run repeats a shorter one frame for frame.  The step bound
(:func:`step_bound`) holds the relative displacement of neighbours per step to the integrator's
``delta`` at the cloud's internal shear; :data:`CHECK` runs the first N = 300 cloud again with
half that bound, the convergence check the page quotes.

Writes ``docs/falling/falling.json`` (every number docs/falling.md quotes: per run its fall speed,
leaked share, torus and breakup; per N their means) and two figures there: ``falling_shapes.png``
(one cloud of each N from the side as it falls) and ``falling_series.png`` (the ensemble means
against the fall).

The runs' hours survive a new machine without their trajectories: each finished run's measures and
snapshots go to ``docs/falling/runs/<name>.npz`` (:class:`Measured`, committed: 0.03 MB at N = 300,
0.22 MB at N = 3000).  A run with a summary that matches its planned config is neither run again nor
read; a run the plan changes (more spans, another step) is run or extended and measured anew.
Changing the measures themselves (the clustering's rule) or the snapshots (:data:`SNAPSHOT_FALLS`)
needs the runs, since a summary keeps what it was written with: delete the summaries and run again.
"""

from __future__ import annotations

import argparse
import io
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numba
import numpy as np

from powdercloud import runs, setups
from powdercloud.analysis import falling
from powdercloud.analysis.falling import FallingSeries
from powdercloud.analysis.replicas import ensemble_band
from powdercloud.analysis.runs import falling_measures, json_ready
from powdercloud.analysis.verdicts import bootstrap
from powdercloud.figures.falling import FallingMeans, fig_falling_cloud, fig_falling_series
from powdercloud.figures.kit import Snapshot
from powdercloud.integrators.rkc import DEFAULT_DELTA
from powdercloud.params import PhysicalParams
from powdercloud.runs.files import MANIFEST, atomic_write
from powdercloud.validation.references import ball_speedup

ROOT = Path(__file__).resolve().parent.parent
ENSEMBLES = {300: 4, 1000: 3, 3000: 5}
"""N and the number of seeds of each."""
FALL = 300.0
"""How far a cloud would fall at its initial speed [R0] in one span of its run."""
FRAMES = 200
"""Frames per span (a frame each FALL / FRAMES R0)."""
SPANS = {300: 1, 1000: 3, 3000: 5}
"""The length of each N's runs in spans of FALL: the larger clouds hold together longer (in one span
an N = 1000 cloud had not broken up, an N = 3000 one not even become a torus; in two, two of three
N = 1000 clouds and both N = 3000 ones had not broken up; in three, the N = 3000 ones still had
not)."""
CHECK = {"n": 300, "seed": 0, "step_factor": 0.5}
"""The convergence check: this cloud again with the step bound times ``step_factor``."""
SNAPSHOT_FALLS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Snapshots of the shapes figure, as fractions of the fall."""
SUMMARIES = ROOT / "docs" / "falling" / "runs"
"""Where each finished run's :class:`Measured` is kept (``<name>.npz``; commit them): ``runs`` under the
study's ``--out``."""
SUMMARY_FORMAT = ("powdercloud-falling-summary", 1)
"""The format of those files, written and read."""


def step_bound(n: int, radius0: float, params: PhysicalParams) -> float:
    """The step bound [s] of a cloud of N particles and radius R0 [a_p]: the time in which the
    cloud's internal shear, U/R0 with U its Hadamard-Rybczynski speed, moves neighbours one mean
    spacing d0 = R0 N^(-1/3) apart by ``delta`` a_p: ``dt = delta R0 / (U d0)``."""
    return DEFAULT_DELTA * n ** (1 / 3) / _speed(n, radius0, params)


def t_end(n: int, radius0: float, params: PhysicalParams) -> float:
    """The time [s] of a fall of :data:`FALL` R0 at the cloud's initial speed (one span)."""
    return FALL * radius0 / _speed(n, radius0, params)


def _speed(n: int, radius0: float, params: PhysicalParams) -> float:
    """The cloud's Hadamard-Rybczynski speed at finite N [a_p / s]."""
    return ball_speedup(n, radius0) * params.u_s / params.a_p


def plan() -> dict[str, dict]:
    """Every run: folder name -> its config (as ``powdercloud.runs.start`` takes it)."""
    params = PhysicalParams()
    out = {}
    for n, seeds in ENSEMBLES.items():
        radius0 = setups.sphere(n, params=params).info["R"]
        dt, span = step_bound(n, radius0, params), t_end(n, radius0, params)
        for seed in range(seeds):
            config = {
                "setup": {"name": "sphere", "n": n, "seed": seed},
                "run": {"t_end_ms": SPANS.get(n, 1) * span * 1e3, "frame_interval_ms": span * 1e3 / FRAMES, "dt_s": dt},
            }
            out[f"n{n}-s{seed}"] = config
            if n == CHECK["n"] and seed == CHECK["seed"]:
                fine = {**config, "run": {**config["run"], "dt_s": dt * CHECK["step_factor"]}}
                out[f"n{n}-s{seed}-fine"] = fine
    return out


def run_missing(root: Path, summaries: Path = SUMMARIES) -> None:
    """Start or continue each run in ``root/<name>`` that has no summary of its planned config in
    ``summaries``: finished ones are left as they are, or extended where the plan's end is later (frame
    for frame the longer run)."""
    for name, config in plan().items():
        if _kept(summaries / f"{name}.npz", config) is not None:
            continue
        folder = root / name
        if (folder / MANIFEST).exists():
            runs.resume(folder, t_end_ms=config["run"]["t_end_ms"], progress=True)
        else:
            runs.start(config, folder, progress=True)


@dataclass(frozen=True)
class Measured:
    """What the study keeps of one finished run.

    Attributes
    ----------
    config : dict
        The planned config it ran (:func:`plan`'s).
    series : FallingSeries
        Its falling measures (:func:`powdercloud.analysis.runs.falling_measures`).
    radius_max : float
        Its largest particle radius [a_p].
    snapshots : tuple of Snapshot
        Its frames at :data:`SNAPSHOT_FALLS` of the fall it was followed over (positions [a_p]).
    """

    config: dict
    series: FallingSeries
    radius_max: float
    snapshots: tuple[Snapshot, ...]


def measured_run(folder: Path, config: dict) -> Measured:
    """The :class:`Measured` of the finished run in ``folder``, planned as ``config``."""
    traj = runs.read_run(folder)
    m = falling_measures(traj)
    shown = _followed(m)
    snaps = []
    for frac in SNAPSHOT_FALLS:
        k = int(np.argmin(np.abs(shown.fall - frac * shown.fall.max())))
        snaps.append(Snapshot(traj.frames[k].positions, traj.config.radii, float(traj.times[k]), fall=float(shown.fall[k])))
    return Measured(config, m, float(traj.config.radii.max()), tuple(snaps))


def write_measured(measured: Measured, path: Path) -> None:
    """Keep ``measured`` in ``path`` (an ``.npz``: the config, series and snapshots' times as JSON, exact
    to the last digit; the snapshots' positions and the radii as float32, for the figure only)."""
    meta = {
        "format": list(SUMMARY_FORMAT),
        "config": measured.config,
        "series": measured.series.to_dict(),
        "radius_max": measured.radius_max,
        "snapshots": [{"time": s.time, "fall": s.fall} for s in measured.snapshots],
    }
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
        positions=np.stack([s.positions for s in measured.snapshots]).astype(np.float32),
        radii=np.asarray(measured.snapshots[0].radii, dtype=np.float32),
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, buffer.getvalue())


def load_measured(path: Path) -> Measured:
    """The :class:`Measured` kept in ``path`` by :func:`write_measured`.

    Raises
    ------
    ValueError
        If the file is not a summary of this format.
    """
    with np.load(path, allow_pickle=False) as npz:
        meta = json.loads(npz["meta"].tobytes().decode())
        if tuple(meta.get("format", ())) != SUMMARY_FORMAT:
            raise ValueError(f"{path} is not a falling-cloud summary of format {SUMMARY_FORMAT}; delete it and measure its run again")
        positions, radii = npz["positions"].astype(np.float64), npz["radii"].astype(np.float64)
    snaps = tuple(Snapshot(p, radii, s["time"], fall=s["fall"]) for p, s in zip(positions, meta["snapshots"], strict=True))
    return Measured(meta["config"], FallingSeries.from_dict(meta["series"]), float(meta["radius_max"]), snaps)


def _kept(path: Path, config: dict) -> Measured | None:
    """The summary in ``path`` if there is one and it is of ``config``."""
    if not path.exists():
        return None
    kept = load_measured(path)
    return kept if kept.config == config else None


def measure(root: Path, summaries: Path = SUMMARIES) -> dict[str, Measured]:
    """Every planned run's :class:`Measured`: its summary where it has one of its planned config, else
    measured from its finished run in ``root`` (and kept as its summary if the run reached its planned
    end; a shorter run, as ``--draw-only`` finds one before its extension, is measured and not kept)."""
    out = {}
    for name, config in plan().items():
        kept = _kept(summaries / f"{name}.npz", config)
        folder = root / name
        if kept is not None:
            out[name] = kept
        elif (folder / MANIFEST).exists() and (run := runs.Run(folder)).state == "finished":
            out[name] = measured_run(folder, config)
            if math.isclose(run.config.t_end_ms, config["run"]["t_end_ms"], rel_tol=1e-9):
                write_measured(out[name], summaries / f"{name}.npz")
    return out


def _interval(values: list[float]) -> dict:
    est = bootstrap(values, lambda v: float(np.mean(v)))
    return {"mean": est.value, "low": est.low, "high": est.high, "values": values}


def summarise(measured: dict[str, Measured]) -> dict:
    """Per run and per N: the numbers docs/falling.md quotes, and ``leak_exponent``, the slope of
    log(leaked share by 100 R0) against log N over the means per N."""
    per_run, per_n = {}, {}
    for name, kept in measured.items():
        n, m = int(name.split("-")[0][1:]), kept.series
        centres = m.radius0 - kept.radius_max  # the ball the centres fill
        at_torus = m.events.torus_fall
        f = _followed(m)
        per_run[name] = {
            "n": n,
            "radius0": m.radius0,
            "speed_initial": falling.initial_speed(m),
            "speed_reference": ball_speedup(n, centres),
            "leaked_at_100": float(np.interp(100.0, f.fall, f.leaked)),
            "leaked_end": float(m.leaked[-1]),
            "fall_end": float(f.fall[-1]),
            "aspect_at_torus": float(np.interp(at_torus, f.fall, f.aspect)) if math.isfinite(at_torus) else math.nan,
            **m.events.to_dict(),
        }
    for n in ENSEMBLES:
        rows = [r for k, r in per_run.items() if r["n"] == n and not k.endswith("-fine")]
        if not rows:
            continue
        per_n[str(n)] = {
            key: _interval([r[key] for r in rows])
            for key in ("speed_initial", "speed_reference", "leaked_at_100", "leaked_end", "torus_fall", "breakup_fall", "aspect_at_torus")
        }
        per_n[str(n)]["runs"] = len(rows)
        per_n[str(n)]["broke_up"] = sum(math.isfinite(r["breakup_fall"]) for r in rows)
        per_n[str(n)]["tori"] = sum(math.isfinite(r["torus_fall"]) for r in rows)
    sizes = [int(n) for n in per_n]
    leak = [per_n[str(n)]["leaked_at_100"]["mean"] for n in sizes]
    scaling = float(np.polyfit(np.log(sizes), np.log(leak), 1)[0]) if len(sizes) >= 2 else math.nan
    return {
        "fall": FALL,
        "spans": {str(k): SPANS.get(k, 1) for k in ENSEMBLES},
        "ensembles": {str(k): v for k, v in ENSEMBLES.items()},
        "per_run": per_run,
        "per_n": per_n,
        "leak_exponent": scaling,
    }


SERIES = ("times", "fall", "speed", "leaked", "clouds", "aspect", "axis_fraction")
"""The per-frame measures of :func:`powdercloud.analysis.falling.falling_series`."""


def _followed(m: FallingSeries) -> FallingSeries:
    """A run's :data:`SERIES` while there is a cloud to follow: up to the first frame where none is
    left (the fall is NaN once the cloud has dispersed, :func:`powdercloud.analysis.falling.falling_series`)."""
    gone = ~np.isfinite(m.fall)
    end = int(np.argmax(gone)) if gone.any() else len(gone)
    return replace(m, **{k: getattr(m, k)[:end] for k in SERIES})


def _mean_series(ms: list[FallingSeries], label: str) -> FallingMeans:
    """The mean and spread over runs of each measure against the fall, over the span every run reached
    (:func:`powdercloud.analysis.replicas.ensemble_band`, the fall as abscissa)."""
    fs = [_followed(m) for m in ms]
    bands = {
        key: ensemble_band([f.fall for f in fs], [getattr(f, key) for f in fs], ddof=0)
        for key in ("speed", "leaked", "aspect", "axis_fraction", "clouds")
    }
    fall = next(iter(bands.values())).times
    return FallingMeans(label, fall, {k: b.mean for k, b in bands.items()}, {k: b.std for k, b in bands.items()})


def draw(measured: dict[str, Measured], out: Path) -> None:
    """The shapes figure (the first seed of each N) and the series figure (the means per N)."""
    for n in ENSEMBLES:
        kept = measured.get(f"n{n}-s0")
        if kept is None:
            continue
        fig_falling_cloud(
            kept.snapshots,
            _followed(kept.series),
            kept.series.radius0,
            title=f"A falling cloud of N = {n} (colours: its clusters; grey: leaked)",
            path=out / f"falling_shapes_n{n}",
        )
    groups = []
    for n in ENSEMBLES:
        ms = [kept.series for k, kept in measured.items() if k.startswith(f"n{n}-") and not k.endswith("-fine")]
        if ms:
            groups.append(_mean_series(ms, f"N = {n} ({len(ms)} seeds)"))
    if groups:
        fig_falling_series(groups, path=out / "falling_series")


def study_arguments(description: str, runs_folder: str) -> argparse.Namespace:
    """The command line of a falling-cloud study: ``--draw-only``, ``--runs`` (default
    runs/<runs_folder>), ``--out`` (default docs/falling) and ``--threads`` (numba's threads, set here)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--draw-only", action="store_true", help="measure the runs there are (and draw); run nothing")
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / runs_folder, help="where the runs are")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "falling", help="where the numbers and figures go")
    parser.add_argument("--threads", type=int, default=None, help="numba threads of each run (default: numba's, all cores)")
    args = parser.parse_args()
    if args.threads is not None:
        numba.set_num_threads(args.threads)
    return args


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "falling")
    summaries = args.out / SUMMARIES.name
    if not args.draw_only:
        run_missing(args.runs, summaries)
    measured = measure(args.runs, summaries)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "falling.json").write_text(json.dumps(json_ready(summarise(measured)), indent=1) + "\n")
    draw(measured, args.out)
    print(f"wrote {args.out / 'falling.json'} and the figures there ({len(measured)} runs; their summaries in {summaries})")


if __name__ == "__main__":
    main()
