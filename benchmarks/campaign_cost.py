"""What the campaign's runs cost with the default integrator (RKC), against explicit Euler at its default
step, from the committed run summaries (docs/campaign/) alone.

    python benchmarks/campaign_cost.py [--summaries docs/campaign]

Per case (set-up, a_p, kernel; N = 2000, the paper's end time): replicas, RKC far-field evaluations
(mean), the evaluations explicit Euler makes at its default step (t_end / dt, one per step), their
ratio, RKC steps and stages per step, and the mean wall time of a replica.  The evaluation counts
are exact (the integrator's own counters); the wall times are those of the campaign's runs, made two
at a time on the machine's two cores (one thread each), so they are what a user of
``powdercloud reproduce`` waits, not idle-machine timings.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from powdercloud.campaign.summary import load_summary
from powdercloud.integrators import ExplicitEuler


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--summaries", type=Path, default=Path(__file__).resolve().parent.parent / "docs" / "campaign")
    args = ap.parse_args()
    cases: dict[str, list] = defaultdict(list)
    for path in sorted(args.summaries.glob("*/r*.npz")):
        cases[path.parent.name].append(load_summary(path))
    if not cases:
        raise SystemExit(f"no run summaries under {args.summaries}")
    print("| case | replicas | t_end [ms] | RKC evaluations | Euler evaluations (dt) | gain | RKC steps, stages/step | wall per replica |")
    print("|---|---|---|---|---|---|---|---|")
    for case, summaries in cases.items():
        res = summaries[0].manifest.resolved
        t_end = res.t_end_s / res.time_unit_s
        dt = ExplicitEuler.default_dt(res.plane)
        n_far = np.array([s.observables["n_far"][-1] for s in summaries], float)
        steps = np.array([np.nansum(np.asarray(s.observables["steps"], float)) for s in summaries])
        stages = np.array(
            [np.nansum(np.asarray(s.observables["steps"], float) * np.asarray(s.observables["stages_per_step"], float)) for s in summaries]
        )
        wall = np.array([s.manifest.status.wall_s for s in summaries], float)
        euler = t_end / dt
        print(
            f"| {case} | {len(summaries)} | {res.t_end_s * 1e3:g} | {n_far.mean():.0f} ± {n_far.std():.0f} | {euler:.0f} ({dt:g}) | "
            f"{euler / n_far.mean():.1f}x | {steps.mean():.0f}, {stages.sum() / steps.sum():.1f} | "
            f"{wall.mean():.0f} s ({wall.min():.0f}–{wall.max():.0f}) |"
        )


if __name__ == "__main__":
    main()
