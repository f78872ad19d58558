"""The wall study to matched displacement: the no-slip slope over replicas, roughness and friction
(docs/beyond.md, "The wall study to matched displacement").

    python studies/wall.py              # run what is missing of both ensembles, then analyse and draw
    python studies/wall.py --draw-only  # analyse the runs there are
    python studies/wall.py --advance 4  # the circles extended to four radii and measured there too

Two ensembles, run on Dask like any other (finished members are skipped, interrupted ones resumed):
``examples/wall_matched.toml`` (the circle and the triangle at a_p = 5 mm, N = 2000, with
``rpy-wall-lub`` and ``rpy-wall``, three replicas) and ``examples/wall_variants.toml`` (``rpy-wall-lub``
with the roughness gap at 0.001 and 0.1 a, and with Coulomb friction 0.5 on the slope contact; and the
control, the paper's kernel on the same circles, with frames close enough to catch its two radii).

The rules (docs/beyond.md says how the crescent's came to be what it is):

* **Matched displacement (circle).** Each run is analysed over [0, t_2], t_2 the first frame at which
  its front (the readings' default, the foremost particle) has advanced two initial radii R0 of the
  circle (R0 = 68 a_p at N = 2000); the head series' 20 samples are spread over that span. A circle
  whose run ends before it gets there is extended in place until it does (:func:`extend_to_matched`;
  ``--draw-only`` does not, and a run that never gets there is analysed to its end with ``reached`` false).
* **A crescent forms** when the largest head at t_2 is at least three times as wide as thick
  (w_h / l_h >= 3; the paper's crescent is about 4, §4.2). Each wall case is also compared with the
  control replica by replica (the same packings): the paired differences of w_h / l_h, of the largest
  head's share of N and of the mean front speed at t_2.
* **Several heads form** when two or more heads are found at half or more of the samples of the
  second half of the span.
* **The head-tail structure persists (triangle)** when the head is more than twice as thick as the
  tail (the paper's "more than twice", §3.3) at every sample of the second half of the run.

Intervals: mean over replicas and Student's t interval at 95 % (three replicas: a bootstrap interval
is the replicas' range and covers too little), with every replica's value.

Writes the ``wall_matched`` entry of ``docs/beyond/numbers.json`` (the other entries are kept) and the
figures ``docs/beyond/matched_front_circle.png``, ``matched_speed_circle.png``,
``matched_snapshots_circle.png`` and ``matched_triangle.png``.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import stats

from powdercloud import figures as F
from powdercloud import runs
from powdercloud.analysis import heads
from powdercloud.analysis.results import RunAnalysis
from powdercloud.analysis.runs import analyze_trajectory, forefronts, json_ready
from powdercloud.ensemble import load_spec, run_ensemble
from powdercloud.figures.kit import figure_formats, new_figure, save_figure, series_styles
from powdercloud.mobility.wall_lub import MIN_GAP
from powdercloud.runs import Run, read_run
from powdercloud.runs.files import MANIFEST
from powdercloud.simulation import Frame, Trajectory

ROOT = Path(__file__).resolve().parent.parent
ENSEMBLES = ("wall_matched", "wall_variants")
ADVANCE = 2.0
"""The matched displacement: the front's advance in initial radii of the circle."""
CRESCENT_ASPECT = 3.0
CONTROL = "circle/paper"
"""The free-space control the wall cases are paired with."""
PAIRED = ("aspect_end", "main_share_end", "v_f_mean")
HEAD_TAIL = 2.0
"""The paper's "more than twice": head over tail thickness (§3.3)."""


class Drawn(NamedTuple):
    """What the figures draw of one run: the run, its analysis (to matched displacement for the
    circle), its front at every frame [a_p], the last frame analysed and its head particles."""

    traj: Trajectory
    res: RunAnalysis
    x_front: np.ndarray
    frame: Frame
    mask: np.ndarray | None


def roughness(traj) -> float | None:
    """The roughness gap of a run's near-wall kernel [a], or None for another kernel."""
    return traj.method.backend_options.get("min_gap", MIN_GAP) if traj.kernel == "rpy-wall-lub" else None


def forefront(traj) -> np.ndarray:
    """x of the front at every frame [a_p], by the default readings (as the analysis finds it)."""
    return forefronts([f.positions for f in traj.frames], traj.config.radii, traj.config.plane)


def case_label(traj) -> str:
    """The case of a run: its kernel, and the roughness and friction where they are not the default."""
    parts = [traj.kernel]
    gap = roughness(traj)
    if gap is not None and gap != MIN_GAP:
        parts.append(f"roughness {gap:g} a")
    if traj.params.slope_friction:
        parts.append(f"friction {traj.params.slope_friction:g}")
    return ", ".join(parts)


def matched_frame(advance: np.ndarray, target: float) -> int | None:
    """The first frame whose front advance reaches ``target``; None if none does."""
    hit = np.flatnonzero(advance >= target)
    return int(hit[0]) if len(hit) else None


def crossing_ms(times: np.ndarray, advance: np.ndarray, k: int | None, target: float) -> float:
    """When the advance reached ``target`` [ms], linear between the frames about frame ``k`` (the
    last frame's time if it never did)."""
    if k is None or k == 0:
        return float(times[-1 if k is None else 0] * 1e3)
    return float(np.interp(target, advance[k - 1 : k + 1], times[k - 1 : k + 1]) * 1e3)


def paired(cases: dict) -> None:
    """Each wall circle's :data:`PAIRED` measures less the control's, replica by replica (the same
    packings), as intervals in its ``against_control``."""
    control = cases.get(CONTROL)
    if control is None:
        return
    by_replica = {name.rsplit("/", 1)[1]: row for name, row in control["runs"].items()}
    for key, case in cases.items():
        if case["setup"] != "circle" or key == CONTROL:
            continue
        pairs = [(row, by_replica[name.rsplit("/", 1)[1]]) for name, row in case["runs"].items() if name.rsplit("/", 1)[1] in by_replica]
        case["against_control"] = {m: interval([float(a[m] - b[m]) for a, b in pairs]) for m in PAIRED}


def late(values) -> float:
    """Mean over the second half of the samples (NaN-aware)."""
    v = np.asarray(values, float)
    return float(np.nanmean(v[len(v) // 2 :])) if np.isfinite(v[len(v) // 2 :]).any() else math.nan


def circle_row(traj, advance: float = ADVANCE) -> tuple[dict, Drawn]:
    """What the study measures of one circle run at the displacement ``advance`` [R0], and what the
    figures draw."""
    r0 = float(traj.config.info["R"])
    x = forefront(traj)
    k = matched_frame((x - x[0]) / r0, advance)
    frames = traj.frames if k is None else traj.frames[: k + 1]
    res = analyze_trajectory(replace(traj, frames=frames))
    front, hs = res.measures.front, res.slope.heads
    last = frames[-1].positions
    det = heads.find_heads(last)
    shapes = heads.measure_heads(last, det)
    main = max(shapes, key=lambda s: s.n_particles) if shapes else None
    share = (main.n_particles / traj.config.n) if main else math.nan
    aspect = main.w_h / main.l_h if main else math.nan
    second = hs.count[len(hs.count) // 2 :]
    v = front.v_f_over_v_s
    row = {
        "reached": k is not None,
        "t_match_ms": crossing_ms(traj.times, (x - x[0]) / r0, k, advance),
        "advance_R0": float((x[len(frames) - 1] - x[0]) / r0),
        "R0_a_p": r0,
        "v_f_first": float(v[np.isfinite(v)][0]),
        "v_f_mean": float(np.nanmean(v[1:])),
        "v_f_end": float(np.nanmean(v[-5:])),
        "heads_end": int(det.n_heads),
        "main_share_end": float(share),
        "w_h_end": main.w_h if main else math.nan,
        "l_h_end": main.l_h if main else math.nan,
        "aspect_end": float(aspect),
        "aspect_late": late(hs.aspect),
        "one_head_share": float(np.mean(hs.count == 1)),
        "several_heads_share": float(np.mean(second >= 2)),
        "crescent": bool(main is not None and aspect >= CRESCENT_ASPECT),
        "several_heads": bool(np.mean(second >= 2) >= 0.5),
    }
    return row, Drawn(traj, res, x, frames[-1], det.in_head)


def triangle_row(traj) -> tuple[dict, Drawn]:
    """What the study measures of one triangle run: front, frontal angle and head-tail thickness."""
    res = analyze_trajectory(traj)
    sec, front = res.section, res.measures.front
    ratio = np.asarray(sec.thickness.ratio, float)
    second = ratio[len(ratio) // 2 :]
    row = {
        "t_end_ms": float(traj.times[-1] * 1e3),
        "advance_a_p": float(front.x_front[-1] - front.x_front[0]),
        "v_f_end": float(np.nanmean(front.v_f_over_v_s[-5:])),
        "phi_f_late": late(sec.angle.phi_f[1:]),
        "thickness_ratio_late": late(ratio),
        "thickness_ratio_min_late": float(np.nanmin(second)),
        "head_thickness_end": float(sec.thickness.head[-1]),
        "head_tail": bool(np.all(second > HEAD_TAIL)),
    }
    return row, Drawn(traj, res, front.x_front, traj.frames[-1], None)


def interval(values: list) -> dict:
    """Mean over replicas and Student's t interval at 95 %; a yes/no measure as its count."""
    if values and isinstance(values[0], bool):
        return {"yes": int(sum(values)), "of": len(values)}
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    out = {"mean": float(v.mean()) if len(v) else math.nan, "low": math.nan, "high": math.nan, "values": values}
    if len(v) >= 2:
        half = stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v))
        out.update(low=float(v.mean() - half), high=float(v.mean() + half))
    return out


def extend_to_matched(root: Path, advance: float = ADVANCE) -> None:
    """Extend in place each finished circle run of the ensemble folder ``root`` whose front has not yet
    advanced ``advance`` initial radii (:func:`extend_run`)."""
    for folder in sorted(root.glob("*/r[0-9][0-9]")):
        extend_run(folder, advance)


def extend_run(folder: Path, advance: float = ADVANCE, tries: int = 3) -> None:
    """Extend the finished circle run in ``folder`` in place, if its front has not yet advanced
    ``advance`` initial radii: to the time its speed over its last five frames says it needs, a tenth
    more, on its frame grid (bit-identical to a run made that long at once), until it has."""
    for _ in range(tries):
        if not ((folder / MANIFEST).exists() and Run(folder).state == "finished"):
            return
        traj = read_run(folder)
        if traj.config.name != "circle":
            return
        x = forefront(traj) / float(traj.config.info["R"])
        t = traj.times
        if matched_frame(x - x[0], advance) is not None:
            return
        speed = (x[-1] - x[-6]) / (t[-1] - t[-6])  # [R0 / s]
        frame = t[1] - t[0]
        later = t[-1] + 1.1 * (advance - (x[-1] - x[0])) / speed
        runs.resume(folder, t_end_ms=math.ceil(later / frame) * frame * 1e3, progress=True)


def measure(root: Path, advance: float = ADVANCE) -> tuple[dict, dict]:
    """Every case of the ensemble folder ``root`` (the circles at the displacement ``advance`` [R0]):
    its rows per replica and their intervals, and for the figures each case's runs, analyses, last
    frames and head masks."""
    cases: dict[str, dict] = {}
    drawn: dict[str, list] = {}
    for folder in sorted(root.glob("*/r[0-9][0-9]")):
        if not ((folder / MANIFEST).exists() and Run(folder).state == "finished"):
            continue  # a run still under way is left for the next time
        traj = read_run(folder)
        setup = traj.config.name
        row, kept = circle_row(traj, advance) if setup == "circle" else triangle_row(traj)
        key = f"{setup}/{case_label(traj)}"
        case = cases.setdefault(key, {"setup": setup, "kernel": traj.kernel, "replicas": 0, "runs": {}})
        case["min_gap_a"] = roughness(traj)
        case["slope_friction"] = traj.params.slope_friction
        case["replicas"] += 1
        case["runs"][str(folder.relative_to(root))] = row
        drawn.setdefault(key, []).append(kept)
    for case in cases.values():
        rows = list(case["runs"].values())
        case["measures"] = {name: interval([r[name] for r in rows]) for name in rows[0]}
    return cases, drawn


def fig_advance(drawn: dict, path: Path) -> None:
    """The circle's front advance in initial radii against time, every replica, by case."""
    keys = [k for k in drawn if k.startswith("circle/")]
    fig = new_figure(5.6, 3.8)
    ax = fig.add_subplot()
    for key, style in zip(keys, series_styles([None] * len(keys))):
        for j, d in enumerate(drawn[key]):
            advance = (d.x_front - d.x_front[0]) / d.traj.config.info["R"]
            ax.plot(d.traj.times * 1e3, advance, color=style.color, linestyle=style.linestyle, lw=1.2, label=key[7:] if j == 0 else None)
    ax.axhline(ADVANCE, color="0.4", lw=0.8, linestyle=":")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel(r"front advance / $R_0$")
    ax.set_title("Circle on the no-slip slope ($a_p$ = 5 mm, N = 2000): every replica", fontsize=10)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def fig_cases(drawn: dict, out: Path) -> None:
    """The wall circles' front speed by case (mean and spread over replicas, to matched displacement),
    the circles' snapshots at matched displacement (replica 0), and the triangle's last frames."""
    curves = []
    for key, items in drawn.items():
        if not key.startswith("circle/") or key == CONTROL:
            continue  # the control runs at 50-60 v_s: numbers.json has it
        n = min(len(d.res.measures.front.times) for d in items)
        v = np.array([d.res.measures.front.v_f_over_v_s[:n] for d in items])
        curves.append(F.Curve(items[0].res.measures.front.times[:n], np.nanmean(v, 0), np.nanstd(v, 0) if len(v) > 1 else None, label=key[7:]))
    F.fig_front_speed(curves, out / "matched_speed_circle", title="Circle on the no-slip slope, to two radii (mean ± sd, 3 replicas)")
    for setup, plane in (("circle", "xy"), ("triangle", "xz")):
        snaps = [
            F.Snapshot(d.frame.positions, d.traj.config.radii, float(d.frame.time * d.traj.params.time_unit), head=d.mask, label=key.split("/", 1)[1])
            for key, (d, *_) in drawn.items()
            if key.startswith(setup + "/")
        ]
        if snaps:
            fig = F.fig_snapshots(
                snaps,
                None,
                plane=plane,
                a_p=5e-3,
                behind=None if plane == "xy" else 120.0,
                columns=len(snaps) if plane == "xy" else 1,
                suptitle=f"{setup}, replica 0, " + ("at two initial radii of advance (blue: head)" if plane == "xy" else "at the end"),
            )
            save_figure(fig, out / ("matched_snapshots_circle" if setup == "circle" else "matched_triangle"), dpi=100)  # many panels


def _cell(m: dict, digits: int = 2) -> str:
    """``mean [low, high]`` of an interval, or ``yes of n`` of a count."""
    if "yes" in m:
        return f"{m['yes']} of {m['of']}"
    if not math.isfinite(m["low"]):
        return f"{m['mean']:.{digits}f}"
    return f"{m['mean']:.{digits}f} [{m['low']:.{digits}f}, {m['high']:.{digits}f}]"


CIRCLE_COLUMNS = (
    ("reached", "reached", 0),
    ("t at {R} [ms]", "t_match_ms", 2),
    ("v_f/v_s first", "v_f_first", 2),
    ("v_f/v_s mean", "v_f_mean", 2),
    ("v_f/v_s at {R}", "v_f_end", 2),
    ("largest head's share of N", "main_share_end", 2),
    ("w_h/l_h at {R}", "aspect_end", 2),
    ("crescent", "crescent", 0),
    ("several heads", "several_heads", 0),
)
TRIANGLE_COLUMNS = (
    ("front advance [a_p]", "advance_a_p", 0),
    ("v_f/v_s at the end", "v_f_end", 1),
    ("late φ_f [deg]", "phi_f_late", 1),
    ("late head/tail thickness", "thickness_ratio_late", 1),
    ("its least, late", "thickness_ratio_min_late", 1),
    ("head-tail persists", "head_tail", 0),
)


def table(cases: dict, setup: str, advance: float = ADVANCE) -> str:
    """The cases of one set-up as a markdown table (mean [95 % interval] over replicas), the circles at
    the displacement ``advance`` [R0]."""
    columns = CIRCLE_COLUMNS if setup == "circle" else TRIANGLE_COLUMNS
    head = " | ".join(c[0].format(R=f"{advance:g} R0") for c in columns)
    lines = ["| case | replicas | " + head + " |", "|---" * (len(columns) + 2) + "|"]
    for key, c in cases.items():
        if c["setup"] == setup:
            cells = [_cell(c["measures"][name], digits) for _, name, digits in columns]
            lines.append(f"| {key.split('/', 1)[1]} | {c['replicas']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def paired_table(cases: dict, advance: float = ADVANCE) -> str:
    """Each wall circle less the control, replica by replica, as a markdown table."""
    lines = [f"| case | pairs | Δ w_h/l_h at {advance:g} R0 | Δ largest head's share | Δ mean v_f/v_s |", "|---|---|---|---|---|"]
    for key, c in cases.items():
        if "against_control" in c:
            d = c["against_control"]
            lines.append(f"| {key.split('/', 1)[1]} | {len(d['aspect_end']['values'])} | " + " | ".join(_cell(d[m]) for m in PAIRED) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "ensembles", help="where the ensembles' folders go")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "beyond", help="where numbers.json and the figures go")
    ap.add_argument("--draw-only", action="store_true", help="run nothing; analyse the runs there are")
    ap.add_argument("--workers", type=int, default=None, help="worker processes of the local Dask cluster")
    ap.add_argument(
        "--advance",
        type=float,
        default=ADVANCE,
        help=f"the matched displacement in initial radii (default {ADVANCE:g}); another writes wall_matched_<it>R0 and no figures",
    )
    args = ap.parse_args()
    key = "wall_matched" if args.advance == ADVANCE else f"wall_matched_{args.advance:g}R0"
    specs = [load_spec(ROOT / "examples" / f"{name}.toml") for name in ENSEMBLES]
    if not args.draw_only:
        for spec in specs:
            print(run_ensemble(spec, args.runs / spec.name, workers=args.workers, progress=True).table())
            extend_to_matched(args.runs / spec.name, args.advance)
    cases, drawn = {}, {}
    for spec in specs:
        found, figs = measure(args.runs / spec.name, args.advance)
        cases.update(found)
        drawn.update(figs)
    if not cases:
        raise SystemExit(f"no runs of {', '.join(ENSEMBLES)} under {args.runs}; run them first (python studies/wall.py)")
    paired(cases)
    args.out.mkdir(parents=True, exist_ok=True)
    if key == "wall_matched":
        with figure_formats(".png"):
            fig_advance(drawn, args.out / "matched_front_circle")
            fig_cases(drawn, args.out)
    path = args.out / "numbers.json"
    numbers = json.loads(path.read_text()) if path.exists() else {}
    numbers[key] = cases
    path.write_text(json.dumps(json_ready(numbers), indent=1) + "\n")
    print(
        table(cases, "circle", args.advance),
        paired_table(cases, args.advance),
        table(cases, "triangle"),
        f"wrote {path} ({key}: {len(cases)} cases)",
        sep="\n\n",
    )


if __name__ == "__main__":
    main()
