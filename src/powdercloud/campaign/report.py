"""The campaign's report: every claim of the paper tested as stated, under every combination of the
readings of its words, on the discovery replicas, on the held-out confirmation replicas, and on both.

:func:`write_report` takes run summaries (:mod:`.summary`), groups them into cases
(:func:`~.cases.group_cases`; replicas only, never two sweep points), measures each summary once under
every reading its claims need (:func:`~.cache.measure_cases`: cached, in parallel), evaluates every
claim of :mod:`~powdercloud.campaign.claims` on every case it is about, for the discovery replicas (0 .. K-1), the
confirmation replicas (K and later: seeds disjoint from the first K, run after the rules were frozen,
:mod:`.freeze`) and all of them, and writes ``report.md``, a self-contained ``report.html`` (figures
embedded; it opens from disk), ``report.json`` (every number, interval and verdict of every
combination), the appendix ``report_grid.md`` (the verdict of every combination of readings) and the
figures (``report_figures/``).  The verdict words and rules are those of
:mod:`powdercloud.analysis.verdicts`: agree, differ, inconclusive (the interval is too wide to
decide), reading-dependent (the combinations of readings disagree).  Where the report gives a cause
for a difference, it comes from ``notes.toml`` (``[notes] key = "text"``), written after looking at
the results, and says whether it was measured or is a hypothesis.
"""

from __future__ import annotations

import base64
import html
import json
import logging
import math
import os
import platform
import sys
from collections.abc import Sequence
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .. import facts
from ..analysis import verdicts as V
from ..analysis.readings import ALTERNATIVES, DEFAULT, Readings
from ..analysis.results import RunAnalysis
from ..analysis.runs import RunsAnalysis, json_ready
from ..figures import kit
from ..figures.runs import CAPTIONS, draw_analysis
from ..integrators import DEFAULT_INTEGRATOR
from ..runs.files import atomic_write
from ..runs.manifest import Environment
from .cache import ONE_BLAS_THREAD, measure_cases
from .cases import Case, group_cases
from .checks import Check, checks
from .claims import grid_of
from .discussion import Difference, Meaning, paired_effect, physical_meaning, setup_reading, step_verdicts
from .evaluate import RowSets, evaluate_all
from .freeze import FROZEN, rules_hash
from .outcomes import TOLERANCE_SCALES, Row
from .summary import RunSummary

log = logging.getLogger("powdercloud")

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["write_report"]


def _analyses(case: Case, readings: Readings) -> list[RunAnalysis]:
    """The replicas of ``case`` as run analyses (for the figures)."""
    return [
        RunAnalysis(
            case.setup,
            s.manifest.setup.plane,
            float(s.params.a_p),
            case.kernel,
            int(len(s.radii)),
            float(m.front.times[-1]),
            float(s.params.v_s),
            asdict(readings),
            s.key,
            m,
        )
        for s, m in zip(case.summaries, case.measured(readings))
    ]


# ----------------------------------------------------------------------------- figures


def _save(fig, path: Path) -> Path:
    fig.savefig(path.with_suffix(".png"), dpi=150)
    return path.with_suffix(".png")


def _band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.nanmean(curves, axis=0), np.nanstd(curves, axis=0, ddof=1) if len(curves) > 1 else np.zeros(curves.shape[1])


def _beyond_figures(cases: dict[str, Case], out: Path, readings: Readings) -> dict[str, Path]:
    files: dict[str, Path] = {}
    paper = [c for c in cases.values() if c.paper]
    for setup in facts.SETUPS:  # front speed against t / t_end and against t v_s / a_p
        cs = [c for c in paper if c.setup == setup]
        if not cs:
            continue
        fig = kit.new_figure(9.0, 3.4)
        ax1, ax2 = fig.subplots(1, 2)
        for c, style in zip(cs, kit.series_styles([c.a_p_mm * 1e-3 for c in cs])):
            runs = c.measured(readings)
            t = runs[0].front.times
            m, s = _band(np.stack([r.front.v_f_over_v_s for r in runs]))
            v_s = c.summaries[0].params.v_s
            for ax, x in ((ax1, t / t[-1]), (ax2, t * v_s / (c.a_p_mm * 1e-3))):  # t = 0 left out, as in Figs. 5a, 6d, 7d
                ax.plot(x[1:], m[1:], color=style.color, linestyle=style.linestyle, lw=1.4, label=f"$a_p$ = {c.a_p_mm:g} mm")
                ax.fill_between(x[1:], (m - s)[1:], (m + s)[1:], color=style.color, alpha=0.25, lw=0)
        ax1.set_xlabel(r"$t/t_\mathrm{end}$")
        ax2.set_xlabel(r"$t\,v_s/a_p$")
        for ax in (ax1, ax2):
            ax.set_ylabel(r"$v_f/v_s$")
            ax.legend(frameon=False, fontsize=8)
        fig.suptitle(f"Front speed ({setup}), mean ± std over replicas, against t/t_end and against t v_s/a_p", fontsize=10)
        files[f"speed_scaled_{setup}"] = _save(fig, out / f"speed_scaled_{setup}")
    fig = kit.new_figure(9.0, 3.4)  # the heads' local order psi6 (the crystallisation of §4.3)
    for ax, setup in zip(fig.subplots(1, 2), ("circle", "triangle")):
        cs = [c for c in paper if c.setup == setup]
        for c, style in zip(cs, kit.series_styles([c.a_p_mm * 1e-3 for c in cs])):
            psi = np.asarray([s.extras["psi6_head"] for s in c.summaries], float)
            t = np.asarray(c.summaries[0].extras["times"])
            mean, std = np.nanmean(psi, axis=0), np.nanstd(psi, axis=0)
            ax.errorbar(t / t[-1], mean, yerr=std, ms=3, lw=1, capsize=2, label=f"$a_p$ = {c.a_p_mm:g} mm", **style.kwargs)
        ax.set_xlabel(r"$t/t_\mathrm{end}$")
        ax.set_ylabel(r"$\langle|\psi_6|\rangle$ of the head")
        ax.set_ylim(0, 1)
        ax.set_title(f"{setup} ({'heads by n′' if setup == 'circle' else 'head region'}), mean ± std over replicas", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(frameon=False, fontsize=8)
    files["psi6"] = _save(fig, out / "psi6_heads")
    early = [c for c in paper if c.setup == "triangle" and any(len(r.early_angle.times) >= 5 for r in c.section_measured(readings))]
    if early:  # the course of phi_f before the first sample, in the replicas that keep those frames
        fig = kit.new_figure(4.8, 3.4)
        ax = fig.subplots()
        for c, style in zip(early, kit.series_styles([c.a_p_mm * 1e-3 for c in early])):
            kept = [r for r in c.section_measured(readings) if len(r.early_angle.times) >= 5]
            t = np.concatenate([[0.0], kept[0].early_angle.times]) / kept[0].front.times[-1]
            phi = np.stack([np.concatenate([r.angle.phi_f[:1], r.early_angle.phi_f]) for r in kept])
            ax.errorbar(
                t,
                np.nanmean(phi, axis=0),
                yerr=np.nanstd(phi, axis=0),
                ms=3,
                lw=1,
                capsize=2,
                label=f"$a_p$ = {c.a_p_mm:g} mm ({len(kept)} replicas)",
                **style.kwargs,
            )
        ax.axhline(60.0, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel(r"$t/t_\mathrm{end}$")
        ax.set_ylabel(r"$\phi_f$ [°]")
        ax.legend(frameon=False, fontsize=8)
        ax.set_title("φ_f before the first sample, mean ± std over replicas", fontsize=9)
        files["early_phi"] = _save(fig, out / "early_phi")
    controls = [c for c in cases.values() if c.kernel == "none"]
    if controls:
        fig = kit.new_figure(3.2 * len(controls), 3.2)
        axes = np.atleast_1d(fig.subplots(1, len(controls)))
        for ax, c in zip(axes, controls):  # start grey, end vermillion: not the head's blue, as no head is marked
            first = c.summaries[0]
            plane = first.manifest.setup.plane
            shown = [pos - [pos[:, 0].max(), 0] if plane == "xy" else pos for pos in (first.positions[0], first.positions[-1])]
            for pos, colour in zip(shown, (kit.PLAIN_COLOUR, kit.PALETTE[1])):
                kit.draw_particles(ax, kit.display_coordinates(pos, plane), first.radii, colour, scale=1.0, linewidth=0.0)
            both = np.concatenate(shown)
            kit.set_view(ax, *kit.view_box(both, np.concatenate([first.radii, first.radii]), plane, min_aspect=kit.MIN_ASPECT), 1.0, plane)
            kit.label_axes(ax, plane, kit.length_scale(None)[1])
            ax.set_title(f"{c.setup} without drag", fontsize=9)
        fig.suptitle("Without drag: the first replica at the start (grey) and at the end (vermillion)", fontsize=10)
        files["controls"] = _save(fig, out / "no_drag_controls")
    return files


BEYOND_CAPTIONS = {
    **{
        f"speed_scaled_{setup}": f"v_f/v_s of the {setup}, mean ± std over replicas, against t/t_end and against t v_s/a_p "
        f"(t = 0, a one-sided difference from rest, left out)."
        for setup in facts.SETUPS
    },
    "psi6_heads": "The heads' local hexagonal order ⟨|ψ6|⟩ (the crystallisation of §4.3), mean ± std over replicas, against t/t_end.",
    "early_phi": "φ_f of the triangle from t = 0 to the first sample (0.05 t_end), every frame, mean ± std over the replicas "
    "that keep those frames (the confirmation replicas); the dotted line is 60°.",
    "no_drag_controls": "The set-ups without drag (kernel none): the first replica at the start (grey) and at the end "
    "(vermillion), in units of a_p; each particle falls alone.",
}
"""The captions of the report's figures beyond the paper's, by file stem."""


def _caption(p: Path) -> str:
    """The caption of the figure in file ``p``: :data:`~powdercloud.figures.runs.CAPTIONS` or :data:`BEYOND_CAPTIONS`."""
    return CAPTIONS.get(p.stem) or BEYOND_CAPTIONS.get(p.stem, p.stem)


def _md_figure(p: Path, rel: str) -> str:
    return f"![{p.stem}]({rel})\n\n*{_caption(p)}*\n"


def _paper_figures(cases: dict[str, Case], out: Path, readings: Readings) -> list[Path]:
    paper = [c for c in cases.values() if c.paper]
    if not paper:
        return []
    analysis = RunsAnalysis.from_groups([(_analyses(c, readings), c.summaries[0].trajectory()) for c in paper])
    return draw_analysis(analysis, out, formats=(".png",))  # the committed report shows PNGs only


# ----------------------------------------------------------------------------- tables


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _counts(row: Row) -> str:
    total = sum(row.counts.values())
    return ", ".join(f"{v} {n}" for v, n in row.counts.items()) + f" (of {total})"


def _tolerance(row: Row) -> str:
    if row.tolerance == "none":
        return "no tolerance"
    if row.tolerance == "robust":
        return "robust"
    return "; ".join(f"×{s:g}: {row.by_scale[s]}" for s in TOLERANCE_SCALES if s != 1.0)


def _claim_rows(sets: RowSets) -> list[list[str]]:
    pooled = sets.pooled
    out = []
    for key, r in pooled.items():
        d, c = sets.discovery.get(key), sets.confirmation.get(key)
        n = f"{d.n if d else 0} + {c.n if c else 0}"
        out.append([r.quantity, r.paper, r.ours, n, d.verdict if d else "—", c.verdict if c else "—", r.verdict, _counts(r), _tolerance(r), r.rule])
    return out


def _grid_lines(sets: RowSets) -> list[str]:
    """The appendix: every combination of readings of every row, under each replica set."""
    lines = [
        "# Appendix: every combination of the readings",
        "",
        "Each claim of `report.md` on each case under every combination of the readings it depends on (the options "
        "not named are at their defaults; docs/model.md, 'Readings'). Verdicts on the discovery replicas, the confirmation "
        "replicas and both; ours on both; the verdict at half and one and a half times the rule's tolerance on both.",
        "",
    ]
    for key, r in sets.pooled.items():
        lines += [f"## {r.quantity}", "", f"Rule: {r.rule}. Across the combinations: {r.verdict} ({_counts(r)}).", ""]
        by = {name: {json.dumps(p.readings, sort_keys=True): p for p in rows[key].grid} for name, rows in sets.items() if key in rows}
        table = []
        for p in r.grid:
            label = ", ".join(f"{k}={v}" for k, v in p.readings.items()) or "default"
            k = json.dumps(p.readings, sort_keys=True)
            table.append(
                [
                    label,
                    p.ours,
                    *(by[name][k].verdict if name in by else "—" for name in ("discovery", "confirmation")),
                    p.verdict,
                    " / ".join(p.by_scale[s] for s in TOLERANCE_SCALES if s != 1.0),
                ]
            )
        lines += [_md_table(["readings", "ours (all replicas)", "discovery", "confirmation", "all", "×0.5 / ×1.5"], table), ""]
    return lines


def _check_rows(found: list[Check]) -> list[list[str]]:
    return [[c.what, c.value, "yes" if c.consistent else "no", c.why] for c in found]


def _effect_rows(effects: list[Difference]) -> list[list[str]]:
    return [
        [d.case, d.quantity, d.default.text(), d.other.text(), f"{d.difference.text()} ({d.pairs} pairs)", "yes" if d.resolved else "no"]
        for d in effects
    ]


def _meaning_rows(meanings: list[Meaning]) -> list[list[str]]:
    return [
        [
            f"{m.a_p_mm:g}",
            f"{m.v_s:.3g}",
            f"{m.v_f_peak:.3g}",
            f"{m.re_s:.2g}",
            f"{m.re_f:.2g}",
            f"{m.st_f:.2g}",
            f"{m.mach_f:.2g}",
            f"{m.tau_p:.3g}",
            f"{m.t_end * 1e3:g}",
        ]
        for m in meanings
    ]


READINGS_TEXT = [
    ["aggregation", "parts", "n′_max per connected part of Eq. 6's graph, or over the whole flow"],
    ["min_head", "13", "smallest head: one full counting disk (a 'large dense particle cluster', §1), or none"],
    [
        "front_test",
        "on",
        "a head is 'at the moving front' (§1): a candidate hidden behind other material over more than half its width is not one; or every candidate is",
    ],
    ["merge_distance", "8", "groups of head particles of one part closer than the reach of n′ (8 a_p) are one head; or none is joined"],
    ["self_count", "included", "Eq. 6's sums include the particle itself (r_ii = 0 < 4 a_p); or not"],
    ["chain", "outermost", "the frontal-angle chain's next particle: smallest angle, or nearest"],
    ["speed_window", "frame", "front speed over one frame interval, or over one sample interval"],
    ["front", "paper", "cross-section: the first layer's forefront (§3.3), or the whole flow's"],
    ["sizes", "centres", "head sizes between target centres, or to their edges"],
]
"""The readings table of the report (docs/model.md, 'Readings', argues each default)."""


def _readings_rows() -> list[list[str]]:
    return [[name, default, ", ".join(map(str, ALTERNATIVES[name])), what] for name, default, what in READINGS_TEXT]


def _notes(path: Path) -> dict[str, str]:
    if not path.exists():
        return {}
    return dict(tomllib.loads(path.read_text()).get("notes", {}))


# ----------------------------------------------------------------------------- the documents


def _twins(cases: dict[str, Case], other: Case) -> Case | None:
    """The paper's case of the same set-up and size as ``other``."""
    return next((c for c in cases.values() if c.paper and (c.setup, c.a_p_mm) == (other.setup, other.a_p_mm)), None)


@threadpool_limits.wrap(**ONE_BLAS_THREAD)
def write_report(
    summaries: Sequence[RunSummary],
    report_dir: str | os.PathLike,
    *,
    spec=None,
    notes: str | os.PathLike | None = None,
    discovery: int = facts.REPLICAS,
    readings: Readings = DEFAULT,
    cache: str | os.PathLike | None = None,
    workers: int | None = None,
    progress: bool = False,
    title: str = "Reproducing Niiya, Awazu & Nishimori (2020)",
) -> dict:
    """Write ``report.md``, ``report.html``, ``report_grid.md``, ``report.json`` and ``report_figures/`` into ``report_dir``.

    Parameters
    ----------
    summaries : sequence of RunSummary
        Finished runs of the campaign (any subset of it).
    report_dir : path
    spec : EnsembleSpec, optional
        The campaign (its size is stated).
    notes : path, optional
        A TOML file of ``[notes]`` explaining differences by row key (default
        ``report_dir/campaign/notes.toml``).
    discovery : int
        Replicas 0 .. discovery - 1 of a case are its discovery set, the later ones its confirmation set.
    readings : Readings
        The base readings (the "ours" column; every combination is evaluated about them).
    cache, workers, progress
        As for :func:`~.cache.measure_cases`.

    Returns
    -------
    dict
        The numbers of the report (``report.json``).
    """
    out = Path(report_dir)
    figdir = out / "report_figures"
    figdir.mkdir(parents=True, exist_ok=True)
    cases = group_cases(summaries)
    measure_cases(
        list(cases.values()), {s: grid_of(s, readings) for s in {c.setup for c in cases.values()}}, cache=cache, workers=workers, progress=progress
    )
    log.info("report: testing the paper's claims on %d cases under every combination of readings", len(cases))
    sets = evaluate_all(cases, discovery, readings, cache=cache, workers=workers, progress=progress)
    rows = list(sets.pooled.values())
    found = checks(cases)
    pairs = [(twin, c) for c in cases.values() if not c.paper and c.kernel == "paper" and (twin := _twins(cases, c)) is not None]
    methods = [(t, c) for t, c in pairs if c.integrator != DEFAULT_INTEGRATOR or c.summaries[0].manifest.config.run.integrator_options]
    shapes = [(t, c) for t, c in pairs if (t, c) not in methods]
    effects = {c.name: paired_effect(t, c, readings) for t, c in methods}
    steps = {c.name: step_verdicts(t, c, cache) for t, c in methods}
    readings_of_setups = {c.name: setup_reading(t, c, readings) for t, c in shapes}
    meanings = physical_meaning([c for c in cases.values() if c.paper and c.setup == "circle"], readings)
    explained = _notes(Path(notes) if notes is not None else out / "campaign" / "notes.toml")
    log.info("report: drawing the figures into %s", figdir)
    beyond = _beyond_figures(cases, figdir, readings)
    paper_figs = _paper_figures(cases, figdir, readings)
    walls = {c.name: [s.manifest.status.wall_s or 0.0 for s in c.summaries] for c in cases.values()}
    env = summaries[0].manifest.environment if summaries else Environment()
    counts = {name: {v: sum(r.verdict == v for r in part.values()) for v in V.VERDICTS} for name, part in sets.items()}
    end_times_ms = ", ".join(f"{facts.SIZES[a].t_end * 1e3:g}" for a in facts.RADII_MM)
    total_h = sum(map(sum, walls.values())) / 3600
    current = rules_hash()
    frozen = f"frozen as {FROZEN.hash} at tag {FROZEN.tag} ({FROZEN.date})" if FROZEN.hash else "not frozen yet"
    same = "the rules applied are the frozen ones" if current == FROZEN.hash else "the rules applied differ from the frozen ones"
    header_lines = [
        f"Generated {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} by `powdercloud reproduce` from {len(summaries)} run "
        f"summaries; code {env.powdercloud or '?'} (git {(env.git_revision or '?')[:10]}), {env.platform or platform.platform()}, "
        f"numba threads per run {env.numba_threads or '?'}.",
        f"Campaign: {spec.name if spec else 'runs given'}; N = {facts.N}, the paper's end times ({end_times_ms} ms), the paper's kernel, "
        f"the default integrator; the paper has {facts.REPLICAS} replicas per case. Discovery: replicas 0–{discovery - 1}; "
        f"confirmation: replicas {discovery} and later (seeds disjoint from the discovery ones), "
        + ("run after the rules were frozen." if sets.confirmation else "not run yet."),
        f"Rules and readings: hash {current}; {frozen}; {same}. Base readings: {readings.label}. Computing time: {total_h:.2f} h of "
        "single runs in all.",
        "Verdicts (each row under every combination of its readings): "
        + "; ".join(f"{name} " + ", ".join(f"{counts[name][v]} {v}" for v in V.VERDICTS) for name, part in sets.items() if part)
        + ".",
        "Regime: the comparison tests the paper's dimensionless model (γ → 0, overdamped Stokes flow). In SI the model's front "
        "speeds for millimetre particles in air are far outside its own assumptions (Re_p, St and Ma in 'What the numbers mean "
        "physically'): the numbers describe the dimensionless problem, not polystyrene beads in air.",
    ]
    claim_header = [
        "quantity",
        "paper",
        "ours (all replicas, base readings; 95 % interval)",
        "replicas (discovery + confirmation)",
        "discovery",
        "confirmation",
        "all",
        "combinations of readings (all)",
        "at ×0.5 / ×1.5 the tolerance",
        "rule",
    ]
    claims_table = _claim_rows(sets)
    changed = [
        [r.quantity, r.verdict, sets.confirmation[k].verdict, sets.pooled[k].verdict]
        for k, r in sets.discovery.items()
        if k in sets.confirmation and sets.confirmation[k].verdict != r.verdict
    ]
    unresolved = [[r.quantity, r.verdict, r.ours, str(r.n), str(r.needed) if r.needed else "—"] for r in rows if r.verdict == V.INCONCLUSIVE]
    diffs = [[r.quantity, r.verdict, explained.get(r.key, "not explained yet")] for r in rows if r.verdict != V.AGREE]
    check_header = ["check", "value", "consistent", "why it cannot fail"]
    effect_header = ["case", "quantity", "default (same replicas)", "other", "other − default, same packings", "difference resolved"]
    meaning_header = [
        "a_p [mm]",
        "v_s [m/s]",
        "peak v_f (circle) [m/s]",
        "Re_p at v_s",
        "Re_p at peak v_f",
        "St at peak v_f",
        "Ma at peak v_f (air)",
        "τ_p = 2ρ_p a_p²/9μ [s]",
        "t_end [ms]",
    ]
    case_rows = [[c.label, str(c.n), f"{np.mean(walls[c.name]) / 60:.1f} min"] for c in cases.values()]
    effect_rows = [[name, *row[1:]] for name in effects for row in _effect_rows(effects[name])]
    step_rows = [[name, v.claim, v.default, v.other, f"{v.changed} of {v.combinations}"] for name in steps for v in steps[name]]
    shape_rows = [
        [name, d.quantity, d.default.text(), d.other.text() + f" ({d.other.n} replica{'s' if d.other.n != 1 else ''})", f"{d.difference.value:.3g}"]
        for name in readings_of_setups
        for d in readings_of_setups[name]
    ]
    data = {
        "readings": asdict(readings),
        "rules": {"hash": current, "frozen": asdict(FROZEN), "same": current == FROZEN.hash},
        "discovery_replicas": discovery,
        "rows": [r.to_dict() for r in rows],
        "sets": {name: [r.to_dict() for r in part.values()] for name, part in sets.items()},
        "checks": [asdict(c) for c in found],
        "integrator_effect": [{**asdict(d), "resolved": d.resolved} for ds in effects.values() for d in ds],
        "step_verdicts": {name: [asdict(v) for v in vs] for name, vs in steps.items()},
        "setup_readings": [asdict(d) for ds in readings_of_setups.values() for d in ds],
        "physical_meaning": [asdict(m) for m in meanings],
        "cases": case_rows,
        "total_wall_h": total_h,
        "n_runs": len(summaries),
        "verdicts": counts,
    }
    atomic_write(out / "report.json", (json.dumps(json_ready(data), indent=1) + "\n").encode())
    (out / "report_grid.md").write_text("\n".join(_grid_lines(sets)))
    res = [r for m in meanings for r in (m.re_s, m.re_f) if math.isfinite(r) and r > 0]
    sup = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
    exponent = lambda r: str(math.floor(math.log10(r))).translate(sup)  # noqa: E731
    re_range = f"10{exponent(min(res))} to 10{exponent(max(res))}" if res else "large"
    meaning_text = (
        "The model is overdamped Stokes flow, and its results depend on one number, γ (Eq. 11). In SI they are speeds of "
        "hundreds to thousands of metres a second for millimetre particles in air: the particle Reynolds numbers above are "
        f"{re_range}, where the drag is not Stokes drag (Re_p ≪ 1); the Stokes numbers say that a particle would need many "
        "times the time it takes to move its own radius to forget its velocity, where the model takes it to forget it at once; and "
        "the front outruns the speed of sound. So the numbers do not describe polystyrene beads in air; they describe the γ → 0 "
        "limit of soft, heavy spheres in a viscous fluid, in units of a_p and v_s, where every size is the same dimensionless "
        "problem. What carries over is the pattern (a crescent head, a wavy front, a head–tail profile) and how it scales, not the "
        "speeds. docs/model.md ('Where the dimensionless problem holds') lists particle and fluid pairs for which it would."
    )

    def rel(p: Path) -> str:
        return os.path.relpath(p, out)

    sections = [
        (
            "The paper's claims",
            [
                "Each row is evaluated under every combination of the readings it depends on: agree or differ only "
                "where every combination says so, reading-dependent where they disagree (the appendix, "
                "[report_grid.md](report_grid.md), gives every combination). The discovery replicas were seen "
                "before the rules were frozen; the confirmation replicas were run after.",
                "",
                _md_table(claim_header, claims_table),
            ],
            [_html_table(claim_header, claims_table)],
        ),
        (
            "What the confirmation changed",
            [
                _md_table(["quantity", "discovery", "confirmation", "all"], changed)
                if changed
                else ("No row's verdict changed." if sets.confirmation else "The confirmation replicas have not been run yet.")
            ],
            [_html_table(["quantity", "discovery", "confirmation", "all"], changed) if changed else "<p>No row's verdict changed.</p>"],
        ),
        (
            "Rows the replicas do not resolve",
            [
                "Inconclusive on all the replicas; the replicas that would resolve the base readings' "
                "interval if it narrows as 1/√R about the same estimate.",
                "",
                _md_table(["quantity", "verdict", "ours", "replicas", "replicas needed"], unresolved) if unresolved else "None.",
            ],
            [_html_table(["quantity", "verdict", "ours", "replicas", "replicas needed"], unresolved) if unresolved else "<p>None.</p>"],
        ),
        (
            "Where we do not agree, and what we think causes it",
            [_md_table(["quantity", "verdict", "cause (measured, or a hypothesis)"], diffs) if diffs else "Nowhere."],
            [_html_table(["quantity", "verdict", "cause (measured, or a hypothesis)"], diffs) if diffs else "<p>Nowhere.</p>"],
        ),
        (
            "The readings of the paper's words",
            [
                "Each measurement that depends on a point the paper leaves open is made under every "
                "combination of the readings it depends on (docs/model.md, 'Readings', argues each "
                "default from the paper's words).",
                "",
                _md_table(["reading", "default", "other", "what it reads"], _readings_rows()),
            ],
            [_html_table(["reading", "default", "other", "what it reads"], _readings_rows())],
        ),
        (
            "The set-ups' other readings",
            [
                "The rectangle with W its full width and the triangle with D its base (their own packings, few replicas: numbers, not verdicts).",
                "",
                _md_table(["case", "quantity", "default reading", "other reading", "difference of means"], shape_rows)
                if shape_rows
                else "Not run yet.",
            ],
            [
                _html_table(["case", "quantity", "default reading", "other reading", "difference of means"], shape_rows)
                if shape_rows
                else "<p>Not run yet.</p>"
            ],
        ),
        (
            "Checks that cannot fail",
            [
                "These hold by construction; they show that the runs are consistent, not that they agree with the paper.",
                "",
                _md_table(check_header, _check_rows(found)),
            ],
            [_html_table(check_header, _check_rows(found))],
        ),
        (
            "Does the method shape the head?",
            [
                "Explicit Euler at its stable step, and the default integrator (damped Runge–Kutta–"
                "Chebyshev) with half its displacement bound, against the default, from the same packings.",
                "",
                _md_table(effect_header, effect_rows) if effect_rows else "Not run yet.",
                "",
                "Can the method change a verdict? The claims on the same replicas with each method, under every combination of their readings:",
                "",
                _md_table(["case", "claim", "default", "other", "combinations whose verdict changed"], step_rows) if step_rows else "Not run yet.",
            ],
            [
                _html_table(effect_header, effect_rows) if effect_rows else "<p>Not run yet.</p>",
                _html_table(["case", "claim", "default", "other", "combinations whose verdict changed"], step_rows) if step_rows else "",
            ],
        ),
        (
            "What the numbers mean physically",
            [_md_table(meaning_header, _meaning_rows(meanings)), "", meaning_text],
            [_html_table(meaning_header, _meaning_rows(meanings)), f"<p>{html.escape(meaning_text)}</p>"],
        ),
        ("Beyond the paper", [_md_figure(p, rel(p)) for p in beyond.values()], None),
        (
            "Cases",
            [_md_table(["case", "replicas", "mean wall time per run"], case_rows)],
            [_html_table(["case", "replicas", "mean wall time per run"], case_rows)],
        ),
        ("The paper's figures", [_md_figure(p, rel(p)) for p in paper_figs], None),
        (
            "How to reproduce",
            [
                "```bash",
                "powdercloud reproduce                 # the campaign; picks up from docs/campaign",
                "powdercloud reproduce --report-only   # this report from the committed summaries alone",
                "powdercloud reproduce --report-only --reading min_head=1   # other base readings",
                "```",
            ],
            None,
        ),
    ]
    md = [f"# {title}", "", *[f"{line}  " for line in header_lines], ""]
    for name, lines, _ in sections:
        md += [f"## {name}", "", *lines, ""]
    (out / "report.md").write_text("\n".join(md))

    def img(p: Path) -> str:
        data64 = base64.b64encode(p.read_bytes()).decode()
        return f'<figure><img alt="{html.escape(p.stem)}" src="data:image/png;base64,{data64}"><figcaption>{html.escape(_caption(p))}</figcaption></figure>'

    style = (
        "body{font-family:system-ui,sans-serif;max-width:76rem;margin:2rem auto;padding:0 1rem;line-height:1.45}"
        "table{border-collapse:collapse;margin:1rem 0;font-size:.85rem}td,th{border:1px solid #ccc;padding:.3rem .5rem;vertical-align:top}"
        "th{background:#f3f3f3}img{max-width:100%}figure{margin:1rem 0}figcaption{font-size:.8rem;color:#666}"
    )
    images = {"Beyond the paper": [img(p) for p in beyond.values()], "The paper's figures": [img(p) for p in paper_figs]}
    body = [f"<h1>{html.escape(title)}</h1>", *[f"<p>{html.escape(line)}</p>" for line in header_lines]]
    for name, lines, html_parts in sections:
        if name == "How to reproduce":
            body += [f"<h2>{name}</h2>", "<pre>" + html.escape("\n".join(lines[1:-1])) + "</pre>"]
            continue
        body += [f"<h2>{html.escape(name)}</h2>", *(html_parts if html_parts is not None else images[name])]
    page = f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{style}</style></head><body>{''.join(body)}</body></html>"
    (out / "report.html").write_text(page)
    return data
