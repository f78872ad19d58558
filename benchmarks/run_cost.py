"""Where a whole run's time goes: its wall time against its far-field evaluations alone, for the
paper's nine cases, this tree against a baseline revision side by side in one run.

    python benchmarks/run_cost.py                          # the nine cases, N = 2000, against HEAD~1
    python benchmarks/run_cost.py --baseline ae3a8fd --cases circle:5 triangle:1
    python benchmarks/run_cost.py --baseline HEAD --cases circle:5 --repeat 5   # the noise of one tree

Each case (set-up and a_p at the paper's N and end time, the default method) runs in a fresh
single-threaded process per side, the two sides at once, one per core (pinned with taskset; which
side gets which core alternates from case to case).  A side first compiles everything on a small
run of the same set-up, then times the case; after it, it times one full far-field product on the
run's last configuration (best of 20, the same operator).  Printed per case and side: the wall time
[s], the far-field evaluations (``n_far``, the spectral estimate's subset products included as
fractions), the time outside them ``wall - n_far * t_product`` and the ratio ``wall / (n_far *
t_product)``; then the sums over the cases.  With ``--repeat R`` each case runs R times per side
(the cores alternating) and the table gives the medians, with the ratios' range: two sides of one
tree differ by up to 8 % in one try on this machine, so a target near 1.2 needs repeats.  The baseline is checked out in a temporary worktree.
Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CASES = [f"{s}:{a}" for s in ("circle", "rectangle", "triangle") for a in (1.0, 2.5, 5.0)]

CHILD = r"""
import json, sys, time
import numba
numba.set_num_threads(1)
import numpy as np
from powdercloud import runs
from powdercloud.mobility import make_mobility
setup, a_p, n, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
runs.start(setup, out + "-warm", overrides={"setup.n": 60, "physics.a_p_mm": a_p, "run.t_end_ms": 0.02 * a_p,
                                            "run.frame_interval_ms": 0.01 * a_p})
t0 = time.perf_counter()
run = runs.start(setup, out, overrides={"setup.n": n, "physics.a_p_mm": a_p})
wall = time.perf_counter() - t0
"""
LAST_PRODUCT = r"""
traj = run.trajectory()
pos, radii = traj.frames[-1].positions, traj.config.radii
op = make_mobility(radii, pos.shape[1], "paper", "auto", plane=traj.config.plane)
forces = np.random.default_rng(0).normal(size=pos.shape)
best = np.inf
for _ in range(20):
    t1 = time.perf_counter()
    op.apply(pos, forces)
    best = min(best, time.perf_counter() - t1)
print(json.dumps({"wall": wall, "n_far": float(run.observables()["n_far"][-1]), "t_product": best, **globals().get("extra", {})}))
"""
"""The end of a timing child: one product on the run ``run``'s last configuration (best of 20), and the
child's result as a JSON line (``wall`` set before it, and the entries of a dict ``extra`` if the child
made one)."""


def side(src: Path, case: str, n: int, core: int, out: Path) -> subprocess.Popen:
    setup, a_p = case.split(":")
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = ["taskset", "-c", str(core), sys.executable, "-c", CHILD + LAST_PRODUCT, setup, a_p, str(n), str(out)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=out.parent)


def result(proc: subprocess.Popen) -> dict:
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"a run failed:\n{stderr[-2000:]}")
    r = json.loads(stdout.strip().splitlines()[-1])
    r["outside"] = r["wall"] - r["n_far"] * r["t_product"]
    r["ratio"] = r["wall"] / (r["n_far"] * r["t_product"])
    return r


def median(tries: list[dict]) -> dict:
    """The median of each measure over the tries of one case and side."""
    return {key: float(np.median([t[key] for t in tries])) for key in tries[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD~1", help="git revision to compare against")
    ap.add_argument("--cases", nargs="*", default=CASES, metavar="SETUP:A_P_MM")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=1, help="runs per case and side (medians are printed)")
    args = ap.parse_args()
    if args.repeat < 1:
        raise SystemExit("--repeat must be at least 1")
    rev = subprocess.run(["git", "rev-parse", "--short", args.baseline], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; one thread per run; N = {args.n}; this tree against {rev}")
    print()
    print(
        "| case | wall [s]: before, after | evaluations: before, after | product [ms]: before, after | outside the product [s]: "
        "before, after | wall / evaluations: before, after | speed-up |"
    )
    print("|---|---|---|---|---|---|---|")
    totals = {"before": [0.0, 0.0], "after": [0.0, 0.0]}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), rev], cwd=ROOT, check=True, capture_output=True)
        try:
            for k, case in enumerate(args.cases):
                tries: dict[str, list[dict]] = {"before": [], "after": []}
                for rep in range(args.repeat):
                    cores = (0, 1) if (k + rep) % 2 == 0 else (1, 0)
                    tag = f"{k}-{rep}"
                    procs = {
                        "before": side(base / "src", case, args.n, cores[0], Path(tmp) / f"before-{tag}"),
                        "after": side(ROOT / "src", case, args.n, cores[1], Path(tmp) / f"after-{tag}"),
                    }
                    for name, p in procs.items():
                        tries[name].append(result(p))
                r = {name: median(t) for name, t in tries.items()}
                for name in totals:
                    totals[name][0] += r[name]["wall"]
                    totals[name][1] += r[name]["outside"]
                b, a = r["before"], r["after"]
                spread = "".join(
                    f" ({min(x['ratio'] for x in t):.2f}–{max(x['ratio'] for x in t):.2f})" if args.repeat > 1 else ""
                    for t in (tries["before"], tries["after"])
                )
                ratios = f"{b['ratio']:.2f}, {a['ratio']:.2f}" + (f";{spread}" if spread else "")
                print(
                    f"| {case} | {b['wall']:.0f}, {a['wall']:.0f} | {b['n_far']:.0f}, {a['n_far']:.0f} | "
                    f"{1e3 * b['t_product']:.2f}, {1e3 * a['t_product']:.2f} | {b['outside']:.0f}, {a['outside']:.0f} | "
                    f"{ratios} | {b['wall'] / a['wall']:.2f}x |",
                    flush=True,
                )
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True)
    (bw, bo), (aw, ao) = totals["before"], totals["after"]
    print(f"| all | {bw / 60:.1f} min, {aw / 60:.1f} min | | | {bo / 60:.1f} min, {ao / 60:.1f} min | | {bw / aw:.2f}x |")


if __name__ == "__main__":
    main()
