"""The figures of a set of analysed runs: the paper's Figs. 2-10 laid out from a
:class:`~powdercloud.analysis.runs.RunsAnalysis`, and :func:`report_runs`, which analyses run
folders, draws them and writes ``analysis.json`` (``powdercloud analyze``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import facts
from ..analysis import angle as angle_mod
from ..analysis import heads, replicas
from ..analysis.replicas import Band
from ..analysis.results import AnalysisFile, GroupAnalysis, RunAnalysis, read_analysis
from ..analysis.runs import RunsAnalysis, analyze_runs
from ..analysis.sweep import swept, write_csv
from .curves import Scatter, fig9a_head_size, fig9b_width_histogram, fig9c_width_vs_radius, fig_front_speed, fig_head_size_vs_speed
from .falling import fig_falling_cloud
from .kit import Curve, Snapshot, default_behind, figure_formats
from .paper import (
    fig2_induced_field,
    fig3_setups,
    fig4_circle,
    fig5b_velocity_vectors,
    fig6_rectangle,
    fig7_triangle,
    fig8_heads,
    fig10_frontal_angle,
    fig_snapshots,
)
from .sweep import fig_sweep

__all__ = ["draw_analysis", "report_runs", "SNAPSHOT_FRACTIONS", "CAPTIONS"]

SNAPSHOT_FRACTIONS = {
    "circle": (0.0, 0.2, 0.49, 1.0),  # Fig. 4: t = 0, 1, 2.45, 5 ms of 5 ms
    "rectangle": (0.0, 0.2, 1.0),  # Fig. 6a-c: 0, 1, 5 ms
    "triangle": (0.0, 0.4, 1.0),  # Fig. 7a-c: 0, 2, 5 ms
}
"""Fractions of t_end of the snapshot panels, as the paper's figures."""
OWN_SNAPSHOT_FRACTIONS = (0.0, 0.5, 1.0)
"""Fractions of t_end of the snapshot panels of a set-up of one's own."""
FALLING_SNAPSHOT_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Fractions of the fall of a falling cloud's side views."""
VECTOR_FRACTION = 0.49  # Fig. 5b is Fig. 4c
HEAD_EXAMPLE_FRACTION = 0.49  # Fig. 8
ANGLE_EXAMPLE_FRACTION = 0.4  # Fig. 10a, as Fig. 7b


_SCALED = "against t v_s/a_p, on which every radius is one dimensionless problem (the paper's time in ms on top where one radius is drawn)"
_NO_T0 = "t = 0 is not drawn: there the speed is a one-sided difference from rest"
CAPTIONS = {
    "fig02_induced_field": "Fig. 2: the velocity that the force on one particle (black arrow) induces around it, paper kernel "
    "(Eq. 3); arrows give its direction, colours log10 of its magnitude.",
    "fig03_setups": "Fig. 3: the initial set-ups of one replica (a_p = 5 mm where run): (a) circle and (b) rectangle in the "
    "plane of the slope, (c) triangle in the vertical section.",
    "fig04_circle": "Fig. 4: the circle at t/t_end = 0, 0.2, 0.49, 1 (the paper's 0, 1, 2.45, 5 ms at a_p = 5 mm), every panel "
    "on one length scale, so that the head's shrinkage shows. Blue: head particles by n′; none at t = 0, "
    "where the packing is the initial condition.",
    "fig05a_front_speed_circle": f"Fig. 5a: v_f/v_s of the circle, mean ± std over replicas, {_SCALED}; {_NO_T0}.",
    "fig05b_velocity_vectors": "Fig. 5b: velocities relative to the front, (v_x − v_f, v_y), at 0.49 t_end; pale blue: head particles.",
    "fig06abc_rectangle": "Fig. 6a–c: the rectangle at t/t_end = 0, 0.2, 1 on one length scale. Blue: head particles by n′; none at t = 0.",
    "fig06d_front_speed_rectangle": f"Fig. 6d: v_f/v_s of the rectangle, mean ± std over replicas, {_SCALED}; {_NO_T0}.",
    "fig07abc_triangle": "Fig. 7a–c: the triangle in the vertical section at t/t_end = 0, 0.4, 1 on one length scale. (b) is "
    "shaded as the paper's: white v_x < v_f, grey v_x ≥ v_f, darker faster (its scale in the panel; v_f "
    "of the first layer's forefront). (a) and (c) are not shaded (sand).",
    "fig07d_front_speed_triangle": f"Fig. 7d: v_f/v_s of the triangle (the first layer's forefront), mean ± std over "
    f"replicas, {_SCALED}; {_NO_T0}, while the first layer's forefront passes from one "
    "particle to another.",
    "fig08_heads": "Fig. 8: heads by (a) n and (b) n′ at 0.49 t_end; (c) the four target particles (green) of each head, with its w_h and l_h.",
    "fig09a_head_size": f"Fig. 9a: w_h/a_p and l_h/a_p of the circle's largest head, mean ± std over replicas at the 20 sample times, {_SCALED}.",
    "fig09b_width_histogram": "Fig. 9b: the rectangle's head widths at t_end, pooled over replicas, per radius; dashed: the "
    "Gaussian fitted to a_p = 5 mm.",
    "fig09c_width_vs_radius": "Fig. 9c: w_h against a_p (the rectangle's, mean ± std of Fig. 9b) with a linear fit. The paper "
    "sets its widths beside the experiments of Nohguchi et al. (2009); its text gives no numbers "
    "for them and we have no data, so the experimental points and their fit are not drawn.",
    "fig10_frontal_angle": f"Fig. 10: (a) the frontal-angle chain at 0.4 t_end (green: the forefront particle, vermillion: "
    f"the chain, blue: left out; dashed: the least-squares line), (b) the search half-disk of "
    f"3 a_p, (c) φ_f, mean ± std over replicas, {_SCALED}; dotted: the paper's 90° and 60°.",
    "head_size_vs_speed": "§3.1–3.2: v_f/v_s against the number of head particles at every sample of every replica; colour: a_p, marker: set-up.",
}
"""The caption of each figure of :func:`draw_analysis`, by file stem."""

_FIGURE_A_P = facts.FIGURE_A_P_MM * 1e-3
"""The radius of the paper's snapshots and of its Fig. 9b fit [m]."""


def _snapshots(tr, fractions: Sequence[float]) -> list[Snapshot]:
    """Snapshot panels of a trajectory at the frames nearest ``fractions`` of its end time: positions,
    radii, time, and in the plane of the slope its heads (none at t = 0: the packing has no head)."""
    times = np.asarray(tr.times)
    out = []
    for frac in fractions:
        k = int(replicas.nearest_frames(times, [frac * times[-1]])[0])
        p = tr.frames[k].positions
        head = heads.find_heads(p).in_head if tr.config.plane == "xy" and frac > 0 else None
        out.append(Snapshot(p, tr.config.radii, float(times[k]), head=head, plane=tr.config.plane))
    return out


def _representative(keys: list[tuple], setup: str) -> tuple | None:
    """The group drawn for snapshots: the paper's a_p = 5 mm if present, else the largest radius."""
    cand = [k for k in keys if k[1] == setup]
    if not cand:
        return None
    same = [k for k in cand if abs(k[2] - _FIGURE_A_P) < 1e-9]
    return same[0] if same else max(cand, key=lambda k: k[2])


def _label(a_p: float, kernel: str = "paper") -> str:
    """Legend label of a group: its radius, and its kernel where not the paper's."""
    return f"$a_\\mathrm{{p}}$ = {a_p * 1e3:g} mm" + ("" if kernel == "paper" else f", kernel {kernel}")


def _curve(band: Band, g: GroupAnalysis) -> Curve:
    """A band over the replicas of group ``g`` as a curve of its radius."""
    return Curve(band.times, band.mean, band.std, _label(g.a_p, g.kernel), g.a_p, g.v_s)


def _v_f_at(res: RunAnalysis, t: float) -> float:
    """v_f / v_s of a run's analysis at the frame nearest time ``t`` [s] (the drawn trajectory may hold
    only some of the run's frames, e.g. one read from a summary)."""
    front = res.measures.front
    return float(front.v_f_over_v_s[int(np.argmin(np.abs(front.times - t)))])


def draw_analysis(analysis: RunsAnalysis, out_dir: str | os.PathLike, formats: Sequence[str] = (".png", ".pdf")) -> list[Path]:
    """Draw every paper figure the analysed runs allow into ``out_dir`` (in ``formats``); return the files.

    Snapshots show the first replica of the representative group of each set-up (a_p = 5 mm if
    present, else the largest radius); bands and statistics use every group.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    keys, examples, per_group, groups = analysis.keys, analysis.examples, analysis.per_group, analysis.groups
    files: list[Path] = []

    def save(fig_fn, name, *args, **kwargs):
        with figure_formats(*formats):
            fig_fn(*args, path=out_dir / name, **kwargs)
        files.extend(out_dir / f"{name}{ext}" for ext in formats)

    save(fig2_induced_field, "fig02_induced_field")
    # Fig. 3: initial states of one replica per set-up
    setups = []
    for name in facts.SETUPS:
        key = _representative(keys, name)
        if key is not None:
            tr = examples[key]
            setups.append(
                Snapshot(
                    tr.frames[0].positions,
                    tr.config.radii,
                    plane=tr.config.plane,
                    title=f"{name} ({_label(tr.params.a_p, tr.kernel)})",
                    a_p=tr.params.a_p,
                )
            )
    if setups:
        save(fig3_setups, "fig03_setups", setups)
    # front-speed bands per set-up
    by_setup: dict[str, list[GroupAnalysis]] = {}
    for g in groups:
        if g.plane != "free":  # a cloud in unbounded fluid has no front down a slope
            by_setup.setdefault(g.setup, []).append(g)
    names = {"circle": "fig05a_front_speed_circle", "rectangle": "fig06d_front_speed_rectangle", "triangle": "fig07d_front_speed_triangle"}
    for setup, gs in by_setup.items():
        save(fig_front_speed, names.get(setup, f"front_speed_{setup}"), [_curve(g.v_f_over_v_s, g) for g in gs], title=f"Front speed ({setup})")
    # snapshots
    for setup in facts.SETUPS:
        key = _representative(keys, setup)
        if key is None:
            continue
        tr = examples[key]
        a_p = float(tr.params.a_p)
        times = np.asarray(tr.times)
        t_end = times[-1]
        radii = tr.config.radii
        res = per_group[key][0]
        snaps = _snapshots(tr, SNAPSHOT_FRACTIONS[setup])
        if setup == "triangle":  # Fig. 7b's shading of the panels between the first and the last
            for i in range(1, len(snaps) - 1):
                k = int(replicas.nearest_frames(times, [snaps[i].time])[0])
                snaps[i] = replace(snaps[i], velocities=tr.frames[k].velocities, v_f=_v_f_at(res, times[k]) * tr.params.v_s_dimensionless)
        behind = default_behind(tr.frames[0].positions)
        if setup == "circle":
            save(fig4_circle, "fig04_circle", snaps, behind=behind, a_p=a_p)
            k = int(replicas.nearest_frames(times, [VECTOR_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            vf = _v_f_at(res, times[k]) * tr.params.v_s_dimensionless
            det = heads.find_heads(p)
            save(
                fig5b_velocity_vectors,
                "fig05b_velocity_vectors",
                p,
                radii,
                tr.frames[k].velocities,
                vf,
                head=det.in_head,
                v_s=tr.params.v_s_dimensionless,
                behind=0.6 * behind,
                time=times[k],
                a_p=a_p,
            )
            k = int(replicas.nearest_frames(times, [HEAD_EXAMPLE_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            dn = heads.find_heads(p, index="n")
            dp = heads.find_heads(p)
            save(fig8_heads, "fig08_heads", p, radii, dn.in_head, dp.in_head, heads.measure_heads(p, dp), behind=0.6 * behind, time=times[k], a_p=a_p)
        elif setup == "rectangle":
            save(fig6_rectangle, "fig06abc_rectangle", snaps, behind=behind, a_p=a_p)
        else:
            save(fig7_triangle, "fig07abc_triangle", snaps, behind=behind, a_p=a_p)
            k = int(replicas.nearest_frames(times, [ANGLE_EXAMPLE_FRACTION * t_end])[0])
            p = tr.frames[k].positions
            angles = [_curve(g.section.phi_f, g) for g in by_setup.get("triangle", []) if g.section is not None]
            save(fig10_frontal_angle, "fig10_frontal_angle", p, radii, angle_mod.frontal_angle(p), angles, time=times[k], a_p=a_p)
    # set-ups of one's own (a file, a Configuration built in Python): their snapshots at t = 0, t_end / 2, t_end
    for setup in dict.fromkeys(k[1] for k in keys if k[1] not in facts.SETUPS):
        key = _representative(keys, setup)
        if key is None:
            continue
        tr = examples[key]
        if tr.config.plane in ("xy", "xz"):
            heads_note = " (blue: head particles)" if tr.config.plane == "xy" else ""
            save(
                fig_snapshots,
                f"snapshots_{setup}",
                _snapshots(tr, OWN_SNAPSHOT_FRACTIONS),
                plane=tr.config.plane,
                a_p=float(tr.params.a_p),
                behind=default_behind(tr.frames[0].positions),
                columns=len(OWN_SNAPSHOT_FRACTIONS),
                suptitle=f"{'initial state from a file' if setup == 'file' else setup}{heads_note}",
            )
        elif tr.config.plane == "free" and (measures := per_group[key][0].falling) is not None:  # a falling cloud: side views and its measurements
            picks = [int(np.nanargmin(np.abs(measures.fall - f * np.nanmax(measures.fall)))) for f in FALLING_SNAPSHOT_FRACTIONS]  # NaN: dispersed
            snaps = [Snapshot(tr.frames[k].positions, tr.config.radii, float(tr.times[k]), fall=float(measures.fall[k])) for k in picks]
            save(fig_falling_cloud, f"falling_{setup}", snaps, measures, measures.radius0)
    # Fig. 9
    circ = [(g, g.heads) for g in by_setup.get("circle", []) if g.heads is not None]
    if circ:
        save(fig9a_head_size, "fig09a_head_size", [_curve(h.w_h, g) for g, h in circ], [_curve(h.l_h, g) for g, h in circ])
    rect = [(g, g.final_heads) for g in by_setup.get("rectangle", []) if g.final_heads is not None]
    if rect:
        widths = {_label(g.a_p, g.kernel): f.w_h_all for g, f in rect}
        fit = _label(_FIGURE_A_P) if any(abs(g.a_p - _FIGURE_A_P) < 1e-9 for g, _ in rect) else None
        save(fig9b_width_histogram, "fig09b_width_histogram", widths, fit_label=fit, radii={_label(g.a_p, g.kernel): g.a_p for g, _ in rect})
        wr = analysis.widths.get("rectangle")  # the paper kernel's groups
        if wr is not None:
            save(fig9c_width_vs_radius, "fig09c_width_vs_radius", wr.a_p_mm, wr.w_h_mean_mm, wr.w_h_std_mm)
    slope = [(g, [r.slope for r in per_group[key]]) for g, key in zip(groups, keys) if g.plane == "xy"]
    if slope:
        points = [
            Scatter(
                np.concatenate([m.heads.n_head_particles for m in runs]),
                np.concatenate([m.front.v_f_over_v_s[m.sample_frames] for m in runs]),
                f"{g.setup}, {_label(g.a_p, g.kernel)}",
                g.a_p,
            )
            for g, runs in slope
        ]
        save(fig_head_size_vs_speed, "head_size_vs_speed", points)
    return files


def report_runs(
    run_dirs: Sequence, out_dir: str | os.PathLike, *, figures: bool = True, samples: int = facts.SAMPLES, progress: bool = False
) -> AnalysisFile:
    """Analyse runs, draw the figures and write ``analysis.json`` into ``out_dir``; return the analysis.

    Also written: ``sweep.csv``, the main observables per group of replicas with their 95 % intervals
    (:mod:`powdercloud.analysis.sweep`; also under ``table`` in the analysis), and where the groups
    are points of a sweep, ``sweep.png``, each observable against the swept parameter.  The files an
    earlier analysis in ``out_dir`` wrote (its ``analysis.json`` lists them) are removed first, so
    that no figure of before stays beside the new ones.

    Parameters
    ----------
    run_dirs : sequence
        Run folders or Trajectory objects; replicas of the same set-up and a_p are pooled.
    out_dir : path
        Created if needed.
    figures : bool
        Whether to draw the figures (PNG and PDF).
    samples : int
        Number of sample times for head sizes and angles (the paper's 20).
    progress : bool
        Show the analysis's progress (:func:`~powdercloud.analysis.runs.analyze_runs`).
    """
    analysis = analyze_runs(run_dirs, samples=samples, progress=progress)
    _remove_previous(Path(out_dir))
    files = draw_analysis(analysis, out_dir) if figures else []
    rows = analysis.rows()
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    files.append(write_csv(rows, Path(out_dir) / "sweep.csv"))
    if figures and (parameters := swept(analysis.differing_parameters)):
        fig_sweep(rows, parameters, path=Path(out_dir) / "sweep")
        files.extend(Path(out_dir) / f"sweep{ext}" for ext in (".png", ".pdf"))
    return analysis.write(out_dir, files, rows)


def _remove_previous(out_dir: Path) -> None:
    """Remove the files an earlier analysis wrote into ``out_dir`` (the figures its analysis.json
    lists, its sweep table and figure, the file itself), and nothing outside ``out_dir``."""
    if not (out_dir / "analysis.json").is_file():
        return
    try:
        listed = read_analysis(out_dir).figures
    except (ValueError, KeyError, TypeError, OSError):
        listed = ()
    root = out_dir.resolve()
    for name in (*listed, "sweep.csv", "sweep.png", "sweep.pdf", "analysis.json"):
        path = out_dir / Path(name).name  # by name, in out_dir only
        if path.resolve().parent == root and path.is_file() and not path.is_symlink():
            path.unlink()
