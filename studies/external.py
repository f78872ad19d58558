"""External forces: the paper's circle parting around an obstacle, and running out onto a gentler slope
(docs/external.md).

    python studies/external.py              # run what is missing into runs/external/, then write docs/external/
    python studies/external.py --draw-only  # only measure the runs there are and draw

Three runs of the circle at a_p = 5 mm, N = 300, to t = 0.8 ms (a minute or two each on two cores):

* ``obstacle``: ``examples/obstacle.toml``, a rigid vertical cylinder (R = 40 mm) standing on the
  slope 300 mm down from the cloud's centre (``powdercloud.external:cylinder``);
* ``runout``: ``examples/runout.toml``, the slope turns from 45° to 10° at x0 = 300 mm
  (``powdercloud.external:slope_change``);
* ``plain``: the same circle with neither (the reference of both).

Writes ``docs/external/numbers.json`` (every number docs/external.md quotes) and two figures there:
``obstacle.png`` (snapshots of the flow parting around the cylinder, each particle coloured by the
side of the cloud it started on) and ``runout.png`` (the front's position and speed against time,
with and without the run-out).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.patches import Circle

from powdercloud import runs
from powdercloud.analysis.runs import json_ready
from powdercloud.config import load_config
from powdercloud.figures import kit
from powdercloud.runs.files import MANIFEST

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SNAPSHOT_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
LATE = 0.25
"""The last quarter of a run: where the run-out's front speed is measured."""


def configs() -> dict[str, dict]:
    """The three runs' configurations (``plain`` is the run-out's without its force)."""
    obstacle = load_config(EXAMPLES / "obstacle.toml").to_dict()
    runout = load_config(EXAMPLES / "runout.toml").to_dict()
    plain = {k: v for k, v in runout.items() if k != "forces"}
    return {"obstacle": obstacle, "runout": runout, "plain": plain}


def run_missing(root: Path, overrides: dict) -> None:
    """Start or continue each run in ``root/<name>``; finished ones are left as they are."""
    for name, config in configs().items():
        folder = root / name
        if (folder / MANIFEST).exists():
            runs.resume(folder, progress=True)
        else:
            runs.start(config, folder, overrides=overrides, progress=True)


def _force_params(run: runs.Run, function: str) -> dict:
    """The parameters of a run's force ``powdercloud.external:<function>``."""
    return next(f.params for f in run.config.forces if f.function == f"powdercloud.external:{function}")


def obstacle_study(folder: Path, out: Path) -> dict:
    """Snapshots of the flow around the cylinder, and how the particles passed it: on which side, how
    many touched it, and the clear band it leaves behind it at the end."""
    run = runs.open_run(folder)
    traj = run.trajectory()
    a_p = traj.params.a_p
    cyl = _force_params(run, "cylinder")
    centre, radius = np.array(cyl["centre_mm"]) * 1e-3, cyl["radius_mm"] * 1e-3
    pos = traj.positions  # (F, N, 2) [m]
    rho = np.linalg.norm(pos - centre, axis=2)
    touched = (rho < radius + traj.radii).any(axis=0)
    started_right = pos[0, :, 1] > centre[1]
    end = pos[-1]
    beyond = end[:, 0] > centre[0]
    behind = beyond & (end[:, 0] < centre[0] + 4 * radius)
    numbers = {
        "n": int(traj.config.n),
        "t_end_ms": round(float(traj.times[-1] * 1e3), 9),
        "radius_mm": cyl["radius_mm"],
        "centre_mm": list(cyl["centre_mm"]),
        "touched": int(touched.sum()),
        "beyond_at_end": int(beyond.sum()),
        "crossed_the_axis": int(np.sum(beyond & ((end[:, 1] > centre[1]) != started_right))),
        "clear_half_width_behind_mm": float(np.min(np.abs(end[behind, 1] - centre[1])) * 1e3) if behind.any() else None,
    }
    frames = [round(f * (len(traj.frames) - 1)) for f in SNAPSHOT_FRACTIONS]
    fig = kit.new_figure(7.0, 3.6)
    axes = fig.subplots(1, len(frames), sharex=True, sharey=True)
    colours = np.where(started_right, kit.PALETTE[0], kit.PALETTE[1])
    radii = traj.config.radii
    every = pos.reshape(-1, 2) / a_p
    for ax, k in zip(axes, frames):
        kit.draw_particles(ax, kit.display_coordinates(pos[k] / a_p, "xy"), radii, colours, scale=a_p * 1e3, linewidth=0.1)
        ax.add_patch(Circle(tuple(centre[::-1] * 1e3), radius * 1e3, color="k", zorder=2))
        kit.fit_view(ax, every, np.tile(radii, len(pos)), a_p * 1e3, "xy")
        ax.set_title(kit.time_label(traj.times[k]), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("$y$ [mm]", fontsize=8)
    axes[0].set_ylabel("$x$, down the slope [mm]", fontsize=8)
    with kit.figure_formats(".png"):
        kit.save_figure(fig, out / "obstacle", dpi=110)
    return numbers


def _front(run: runs.Run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time [s], front position [m] and front speed / v_s of every frame."""
    obs = run.observables()
    return obs["time_s"], obs["front_x_m"], obs["front_speed_over_v_s"]


def runout_study(runout: Path, plain: Path, out: Path) -> dict:
    """The front with and without the run-out: position and speed against time, and the late front
    speeds' ratio against that of an isolated sphere, sin(theta_2) / sin(theta_1)."""
    with_it, without = runs.open_run(runout), runs.open_run(plain)
    change = _force_params(with_it, "slope_change")
    x0 = change["x0_mm"] * 1e-3
    ratio_sphere = math.sin(math.radians(change["theta2_deg"])) / math.sin(with_it.params.theta)
    curves, numbers = (
        {},
        {"x0_mm": change["x0_mm"], "theta1_deg": with_it.params.theta_deg, "theta2_deg": change["theta2_deg"], "sphere_speed_ratio": ratio_sphere},
    )
    for label, run in (("without run-out", without), ("with run-out", with_it)):
        t, x, v = _front(run)
        late = t >= (1 - LATE) * t[-1]
        curves[label] = (t, x, v)
        key = "runout" if run is with_it else "plain"
        numbers[key] = {"x_front_end_mm": float(x[-1] * 1e3), "v_late_over_v_s": float(np.nanmean(v[late]))}
        crossed = np.flatnonzero(x > x0)
        numbers[key]["t_front_at_x0_ms"] = float(t[crossed[0]] * 1e3) if len(crossed) else None
    numbers["late_speed_ratio"] = numbers["runout"]["v_late_over_v_s"] / numbers["plain"]["v_late_over_v_s"]
    fig = kit.new_figure(7.0, 2.8)
    ax_x, ax_v = fig.subplots(1, 2)
    for style, (label, (t, x, v)) in zip(kit.series_styles([None] * len(curves)), curves.items()):
        ax_x.plot(t * 1e3, x * 1e3, color=style.color, label=label)
        ax_v.plot(t * 1e3, v, color=style.color, label=label)
    ax_x.axhline(x0 * 1e3, color="k", lw=0.8, ls="--")
    ax_x.text(0.0, x0 * 1e3, f" slope {with_it.params.theta_deg:g}° → {change['theta2_deg']:g}°", va="bottom", fontsize=8)
    ax_x.set(xlabel="$t$ [ms]", ylabel="front position $x_f$ [mm]")
    ax_v.set(xlabel="$t$ [ms]", ylabel="front speed $v_f / v_s$")
    ax_x.legend(frameon=False, fontsize=8)
    with kit.figure_formats(".png"):
        kit.save_figure(fig, out / "runout", dpi=110)
    return numbers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "external", help="where the three run folders go")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "external", help="where numbers.json and the figures go")
    ap.add_argument("--draw-only", action="store_true", help="run nothing; measure and draw the runs there are")
    args = ap.parse_args()
    if not args.draw_only:
        run_missing(args.runs, {})
    args.out.mkdir(parents=True, exist_ok=True)
    numbers = {
        "obstacle": obstacle_study(args.runs / "obstacle", args.out),
        "runout": runout_study(args.runs / "runout", args.runs / "plain", args.out),
    }
    (args.out / "numbers.json").write_text(json.dumps(json_ready(numbers), indent=1) + "\n")
    print(json.dumps(json_ready(numbers), indent=1))


if __name__ == "__main__":
    main()
