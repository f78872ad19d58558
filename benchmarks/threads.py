"""One far-field product, and a whole default run, with one numba thread against two, by N.

    python benchmarks/threads.py                 # products: N = 100 ... 5000, a 3D sphere, the paper kernel
    python benchmarks/threads.py --n 300 2000
    python benchmarks/threads.py --runs          # whole runs: the 5 mm circle to 1 ms, N = 500 ... 4000
    python benchmarks/threads.py --runs --n 2000 --repeat 3

Products: the median of 30 per thread count after one untimed call.  Runs: each in a fresh process
with that many numba threads, after a run of the same N to 0.02 ms that compiles everything; the
table gives the wall time, the far-field evaluations (``n_far``, the spectral estimate's subset
products as fractions), one product on the run's last configuration with the same threads (best of
20) and the ratio ``wall / (n_far × t_product)``: how much of the run is not the products; and
the ratio of the wall time to the time the run spent inside its products, timed as they ran (the
same question asked in the same seconds, so a machine that slows down for a while slows both; with
``--repeat R``, the medians and the ratios' ranges).  Run it on an idle machine: on cores that
another process already uses, the second thread is a loss (docs/performance.md), and this benchmark
then measures that instead.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from run_cost import LAST_PRODUCT  # benchmarks/ is the script's folder

from powdercloud import setups
from powdercloud.mobility import make_mobility


def product_time(op, positions: np.ndarray, forces: np.ndarray, threads: int, repeats: int = 30) -> float:
    """Median wall time [s] of one product with ``threads`` numba threads."""
    numba.set_num_threads(threads)
    op.apply(positions, forces)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        op.apply(positions, forces)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


RUN = (
    r"""
import json, sys, time
import numba
import numpy as np
from powdercloud import runs
from powdercloud.mobility import make_mobility
threads, n, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
numba.set_num_threads(threads)
case = {"setup.n": n, "physics.a_p_mm": 5.0}
runs.start("circle", out + "-warm", overrides={**case, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01})
from powdercloud.mobility.base import MobilityOperator
plain, spent = MobilityOperator.apply, [0.0]
def timed(self, positions, forces):  # the time inside the run's products, measured as they run
    t1 = time.perf_counter()
    try:
        return plain(self, positions, forces)
    finally:
        spent[0] += time.perf_counter() - t1
MobilityOperator.apply = timed
t0 = time.perf_counter()
run = runs.start("circle", out, overrides={**case, "run.t_end_ms": 1.0, "run.frame_interval_ms": 0.05})
wall = time.perf_counter() - t0
MobilityOperator.apply = plain
extra = {"in_products": spent[0]}
"""
    + LAST_PRODUCT
)


def whole_run(threads: int, n: int, tmp: Path) -> dict:
    """One run of the 5 mm circle to 1 ms in a fresh process with ``threads`` numba threads."""
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-c", RUN, str(threads), str(n), str(tmp / f"run-{threads}-{n}-{time.monotonic_ns()}")],
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise SystemExit(f"a run failed:\n{done.stderr[-2000:]}")
    r = json.loads(done.stdout.strip().splitlines()[-1])
    return {**r, "ratio": r["wall"] / (r["n_far"] * r["t_product"]), "in_run": r["wall"] / r["in_products"]}


def runs_table(sizes: list[int], repeat: int) -> None:
    most = min(2, os.cpu_count() or 1)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; circle 5 mm to 1 ms, default method, mixed precision")
    print()
    print("| N | threads | wall [s] | evaluations | product [ms] | wall / evaluations | wall / its products | run speed-up |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            walls = {}
            for threads in sorted({1, most}):
                tries = [whole_run(threads, n, Path(tmp)) for _ in range(repeat)]
                med = {k: float(np.median([t[k] for t in tries])) for k in tries[0]}
                spread = f" ({min(t['ratio'] for t in tries):.2f}–{max(t['ratio'] for t in tries):.2f})" if repeat > 1 else ""
                spread_in = f" ({min(t['in_run'] for t in tries):.2f}–{max(t['in_run'] for t in tries):.2f})" if repeat > 1 else ""
                walls[threads] = med["wall"]
                speed = f"{walls[1] / med['wall']:.2f}x" if threads > 1 else ""
                print(
                    f"| {n} | {threads} | {med['wall']:.2f} | {med['n_far']:.0f} | {1e3 * med['t_product']:.3f} | {med['ratio']:.2f}{spread} "
                    f"| {med['in_run']:.2f}{spread_in} | {speed} |",
                    flush=True,
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="*", default=None, help="sizes (default 100 ... 5000 products, 500 ... 4000 runs)")
    ap.add_argument("--runs", action="store_true", help="whole runs instead of single products")
    ap.add_argument("--repeat", type=int, default=1, help="runs per size and thread count (medians printed)")
    args = ap.parse_args()
    if args.runs:
        runs_table(args.n or [500, 1000, 2000, 4000], max(1, args.repeat))
        return
    args.n = args.n or [100, 300, 1000, 2000, 5000]
    most = min(2, numba.config.NUMBA_NUM_THREADS)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; paper kernel, mixed precision, 3D sphere")
    print()
    print(f"| N | 1 thread [ms] | {most} threads [ms] | speed-up |")
    print("|---|---|---|---|")
    for n in args.n:
        cfg = setups.sphere(n, seed=0)
        op = make_mobility(cfg.radii, 3, "paper", "auto", plane="free")
        forces = np.random.default_rng(0).normal(size=cfg.positions.shape)
        one, two = (product_time(op, cfg.positions, forces, t) for t in (1, most))
        print(f"| {n} | {1e3 * one:.3f} | {1e3 * two:.3f} | {one / two:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
