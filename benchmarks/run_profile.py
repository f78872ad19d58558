"""Where a whole default run's time goes, by a sampling profiler: the far-field product (the stages'
and the spectral estimate's), contacts, neighbour lists, RKC's step control, recording, compilation.

    python benchmarks/run_profile.py                            # circle 5 mm, circle 1 mm, triangle 1 mm
    python benchmarks/run_profile.py --cases triangle:5 --n 2000

Each case (N = 2000, the paper's end time, the default method, one thread) runs under py-spy
(``pip install py-spy``) at 100 samples a second; every sample is put in the first category its
stack matches, in the order of the table (compilation first, so that it never counts as work).
Shares are of the samples after compilation; the last column is the whole run's wall time over its
far-field product time (the products' share inverted).  Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import collections
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CATEGORIES = (
    ("compilation and set-up", ("numba/core", "_compile_for_args", "packing.py", "importlib")),
    ("product: spectral estimate", ("power_update;",)),  # refined below: a product under power_update
    ("product: stages", ()),
    ("spectral estimate, besides its product", ("power_update",)),
    ("contact forces and overlaps", ("forces.py",)),
    ("neighbour lists", ("neighbors.py",)),
    ("RKC step control and stage updates", ("rkc.py", "integrators/base.py")),
    ("recording (frames, table, checkpoints)", ("recorder.py", "checkpoint.py", "trajectory.py", "observables.py")),
    ("other", ("",)),
)
PRODUCT = "DirectMobility._product"

CHILD = r"""
import sys, numba
numba.set_num_threads(1)
from powdercloud import runs
setup, a_p, n, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
runs.start(setup, out, overrides={"setup.n": n, "physics.a_p_mm": a_p})
"""


def category(stack: str) -> str:
    """The category of one sampled stack (py-spy's raw format: frames joined by ';')."""
    if any(k in stack for k in CATEGORIES[0][1]):
        return CATEGORIES[0][0]
    if PRODUCT in stack:
        return "product: spectral estimate" if "power_update" in stack else "product: stages"
    for name, keys in CATEGORIES[3:]:
        if any(k in stack for k in keys):
            return name
    return "other"


def profile(case: str, n: int, tmp: Path) -> collections.Counter:
    setup, a_p = case.split(":")
    raw = tmp / f"{setup}-{a_p}.txt"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [
        shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy")),
        "record",
        "--format",
        "raw",
        "-r",
        "100",
        "-o",
        str(raw),
        "--",
        sys.executable,
        "-c",
        CHILD,
        setup,
        a_p,
        str(n),
        str(tmp / f"run-{setup}-{a_p}"),
    ]
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    counts: collections.Counter = collections.Counter()
    for line in raw.read_text().splitlines():
        stack, _, k = line.rpartition(" ")
        counts[category(stack)] += int(k)
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=["circle:5", "circle:1", "triangle:1"], metavar="SETUP:A_P_MM")
    ap.add_argument("--n", type=int, default=2000)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; one thread; N = {args.n}; py-spy at 100 Hz")
    print()
    names = [name for name, _ in CATEGORIES[1:]]
    print("| case | compilation [s] | " + " | ".join(names) + " | wall / products |")
    print("|---|---|" + "---|" * len(names) + "---|")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            c = profile(case, args.n, Path(tmp))
            work = sum(c[name] for name in names)
            products = c["product: spectral estimate"] + c["product: stages"]
            shares = " | ".join(f"{100 * c[name] / work:.1f} %" for name in names)
            print(f"| {case} | {c[CATEGORIES[0][0]] / 100:.1f} | {shares} | {work / products:.2f} |", flush=True)


if __name__ == "__main__":
    main()
