"""The falling cloud's rules tested: its torus and breakup distances with the clustering's thresholds
varied, and a dilute series that separates N from a/R0 (docs/falling.md, "The rules varied").

    python studies/falling_rules.py              # runs what is missing into runs/falling_rules/, then writes docs/falling/rules.json
    python studies/falling_rules.py --draw-only  # only measures the runs there are

The series (:data:`SERIES`): N = 300, five seeds, at the volume fraction of docs/falling.md (0.05) and
at :data:`DILUTE` (the same particles in a ball 5^(1/3) times as wide, so a/R0 falls by that factor
at the same N), each run for the fall of studies/falling.py (one span: 300 initial radii at its
initial speed) with its step bound; and N = 1000 at :data:`DILUTE`, three seeds, three spans, as its
counterpart at 0.05 in docs/falling.md (the same seeds).  Every run is measured under every pair of
the thresholds :data:`MAJOR_FRACTIONS` (the share of N a cluster needs to be a part of the cloud) and
:data:`LINK_SPACINGS` (the clustering's linking length in initial mean spacings); the defaults are
0.1 and 2.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
from falling import FALL, FRAMES, step_bound, study_arguments, t_end  # studies/ is the script's folder

from powdercloud import runs, setups
from powdercloud.analysis.falling import ClusterRule
from powdercloud.analysis.runs import falling_measures, json_ready
from powdercloud.analysis.verdicts import bootstrap
from powdercloud.params import PhysicalParams
from powdercloud.runs.files import MANIFEST

DILUTE = 0.01
"""The dilute series' volume fraction (the default clouds' is 0.05)."""
MAJOR_FRACTIONS = (0.05, 0.1, 0.2)
"""Shares of N that make a major cluster."""
LINK_SPACINGS = (1.5, 2.0, 3.0)
"""Linking lengths in initial mean spacings d0."""


SERIES = {"n300-phi0.05": (300, 0.05, 5, 1), f"n300-phi{DILUTE:g}": (300, DILUTE, 5, 1), f"n1000-phi{DILUTE:g}": (1000, DILUTE, 3, 3)}
"""Each series: label -> (N, volume fraction, seeds, spans of FALL)."""


def plan() -> dict[str, dict]:
    """Every run: folder name -> its config (as ``powdercloud.runs.start`` takes it)."""
    params = PhysicalParams()
    out = {}
    for label, (n, fraction, seeds, spans) in SERIES.items():
        for seed in range(seeds):
            radius0 = setups.sphere(n, params=params, seed=seed).info["R"] * (0.05 / fraction) ** (1 / 3)
            span = t_end(n, radius0, params)
            out[f"{label}-s{seed}"] = {
                "setup": {"name": "sphere", "n": n, "seed": seed, "size_mm": radius0 * params.a_p * 1e3},
                "run": {"t_end_ms": spans * span * 1e3, "frame_interval_ms": span * 1e3 / FRAMES, "dt_s": step_bound(n, radius0, params)},
            }
    return out


def run_missing(root: Path) -> None:
    """Start each run of :func:`plan` not yet in ``root``, or continue it where it was stopped."""
    for name, config in plan().items():
        folder = root / name
        if not (folder / MANIFEST).exists():
            runs.start(config, folder, progress=True)
        elif runs.Run(folder).state != "finished":
            runs.resume(folder, progress=True)


def _interval(values: list[float]) -> dict:
    """Mean over seeds with its 95 % bootstrap interval; NaN where a seed has no such event."""
    finite = [v for v in values if math.isfinite(v)]
    if len(finite) < 2:
        return {"mean": float(np.mean(finite)) if finite else math.nan, "low": math.nan, "high": math.nan, "events": len(finite), "values": values}
    est = bootstrap(finite, lambda v: float(np.mean(v)))
    return {"mean": est.value, "low": est.low, "high": est.high, "events": len(finite), "values": values}


def measure(root: Path) -> dict:
    """Torus and breakup falls [R0] of every finished run under every rule, and their means per series."""
    per_run: dict[str, dict] = {}
    for name in plan():
        folder = root / name
        if not ((folder / MANIFEST).exists() and runs.Run(folder).state == "finished"):
            continue
        traj = runs.read_run(folder)
        per_run[name] = {"a_over_R0": 1.0 / float(traj.config.info["R"]), "volume_fraction": float(traj.config.info["volume_fraction"])}
        for major, link in itertools.product(MAJOR_FRACTIONS, LINK_SPACINGS):
            events = falling_measures(traj, ClusterRule(link_spacings=link, major_fraction=major)).events
            per_run[name][f"major{major:g}-link{link:g}"] = {"torus_fall": events.torus_fall, "breakup_fall": events.breakup_fall}
    series = {}
    for label, (n, fraction, _, spans) in SERIES.items():
        names = [k for k in per_run if k.startswith(f"{label}-s")]
        if not names:
            continue
        rules = {}
        for major, link in itertools.product(MAJOR_FRACTIONS, LINK_SPACINGS):
            key = f"major{major:g}-link{link:g}"
            rules[key] = {event: _interval([per_run[k][key][event] for k in names]) for event in ("torus_fall", "breakup_fall")}
        a_over_r0 = float(np.mean([per_run[k]["a_over_R0"] for k in names]))
        series[label] = {"n": n, "volume_fraction": fraction, "fall": spans * FALL, "runs": len(names), "a_over_R0": a_over_r0, "rules": rules}
    return {"major_fractions": MAJOR_FRACTIONS, "link_spacings": LINK_SPACINGS, "per_run": per_run, "series": series}


def table(summary: dict) -> str:
    """The means over seeds as a markdown table (torus / breakup fall [R0], events of seeds)."""
    lines = ["| series | major share | link [d0] | torus at [R0] | breakup at [R0] |", "|---|---|---|---|---|"]
    for label, s in summary["series"].items():
        for key, r in s["rules"].items():
            major, link = key.removeprefix("major").split("-link")
            cells = []
            for event in ("torus_fall", "breakup_fall"):
                e = r[event]
                cells.append(f"{e['mean']:.0f} [{e['low']:.0f}, {e['high']:.0f}] ({e['events']} of {s['runs']})")
            lines.append(f"| {label} (a/R0 = {s['a_over_R0']:.3f}) | {major} | {link} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "falling_rules")
    if not args.draw_only:
        run_missing(args.runs)
    summary = measure(args.runs)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rules.json").write_text(json.dumps(json_ready(summary), indent=1) + "\n")
    print(table(summary))
    print(f"wrote {args.out / 'rules.json'} ({len(summary['per_run'])} runs)")


if __name__ == "__main__":
    main()
