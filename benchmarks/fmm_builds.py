"""The FMM back end with two builds of fmm3dpy side by side: the PyPI wheel and a build with OpenMP.

    python benchmarks/fmm_builds.py --python .venv/bin/python --python /path/to/omp-venv/bin/python

Each interpreter has powdercloud installed and its own fmm3dpy (tools/build_fmm3dpy_openmp.sh makes
the OpenMP one).  For each N the builds are timed one after the other on the same particles (the
monolayer of benchmarks/scaling.py, paper kernel, random forces): one velocity evaluation through
powdercloud's ``fmm`` operator, best of ``--repeat``, in a fresh process with ``OMP_NUM_THREADS``
threads.  The velocities are compared between the builds, and against the direct sum: over all
particles up to ``--max-direct``, over 500 sampled particles above.  Prints a table; quote the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

CHILD = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, {bench!r})
from scaling import exact_rows, lattice
from powdercloud.mobility import make_mobility
import fmm3dpy
n, tol, repeat, direct = {n}, {tol}, {repeat}, {direct}
rng = np.random.default_rng(0)
pos = lattice(n, "monolayer", rng)
radii = np.ones(n)
f = rng.normal(size=(n, 2))
op = make_mobility(radii, 2, "paper", "fmm", tolerance=tol)
times = []
for _ in range(repeat):
    t0 = time.perf_counter()
    v = op.apply(pos, f)
    times.append(time.perf_counter() - t0)
if direct:
    ref = make_mobility(radii, 2, "paper", "numba", precision="double").apply(pos, f)
    err = float(np.linalg.norm(v - ref) / np.linalg.norm(ref))
else:  # the exact sum at 500 sampled particles
    rows = rng.choice(n, 500, replace=False)
    ref = exact_rows(pos, radii, f, rows, "paper")
    err = float(np.linalg.norm(v[rows] - ref) / np.linalg.norm(ref))
np.save({out!r}, v)
print(json.dumps({{"t": min(times), "err": err, "fmm3dpy": fmm3dpy.__file__}}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", action="append", required=True, help="an interpreter (repeat: one per build)")
    ap.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument(
        "--max-direct", type=int, default=100_000, help="compare with the direct sum over all particles up to this N, over 500 sampled ones above"
    )
    ap.add_argument("--scratch", type=Path, default=Path("/tmp"))
    args = ap.parse_args()
    bench = str(Path(__file__).resolve().parent)
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
    print(f"{os.cpu_count()} cores, OMP_NUM_THREADS = {args.threads}; tolerance {args.tolerance:g}; monolayer, paper kernel")
    for k, py in enumerate(args.python):
        print(f"build {k}: {py}")
    heads = (
        ["N"]
        + [f"build {k} [s]" for k in range(len(args.python))]
        + [f"build 0 / build {k}" for k in range(1, len(args.python))]
        + [f"build {k} err vs direct" for k in range(len(args.python))]
        + ["max diff between builds"]
    )
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for n in args.sizes:
        res, vels = [], []
        for k, py in enumerate(args.python):
            out = str(args.scratch / f"fmm_builds_{k}.npy")
            code = CHILD.format(bench=bench, n=n, tol=args.tolerance, repeat=args.repeat, direct=n <= args.max_direct, out=out)
            done = subprocess.run([py, "-c", code], capture_output=True, text=True, env=env, check=True)
            res.append(json.loads(done.stdout.strip().splitlines()[-1]))
            vels.append(np.load(out))
        diff = max(float(np.abs(v - vels[0]).max() / np.abs(vels[0]).max()) for v in vels)
        row = (
            [str(n)]
            + [f"{r['t']:.3g}" for r in res]
            + [f"{res[0]['t'] / r['t']:.2f}x" for r in res[1:]]
            + [f"{r['err']:.1e}" if r["err"] is not None else "-" for r in res]
            + [f"{diff:.1e}"]
        )
        print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
