"""The hydrodynamic kernels' cost side by side: one mobility product of each at the same particles.

    python benchmarks/kernels.py [--sizes 500 2000 8000] [--repeat 7] [--precision mixed double]

Kernels ``paper``, ``rpy`` and ``none`` through the direct numba sum, ``rpy-wall`` and
``rpy-wall-lub`` through the wall's direct sum (mobility/wall.py), in each precision, on the
monolayer of benchmarks/scaling.py resting on the slope (plane "xy") and on the 3D ball of that
script above it (lifted clear of the slope), with the machine's numba threads.  Prints the median of
``--repeat`` products of each and each kernel's cost relative to ``rpy`` in the same precision (the
wall kernels' goal: at most 3x), and the largest difference of the mixed-precision wall velocities
from double's relative to the largest velocity; run on an idle machine.
"""

from __future__ import annotations

import argparse
import os
import statistics

import numba
import numpy as np
from scaling import lattice, times_of

from powdercloud.mobility import make_mobility

KERNELS = ("paper", "rpy", "none", "rpy-wall", "rpy-wall-lub")
WALL_GOAL = 3.0
"""The wall kernels' products at most this many times the free-space RPY product."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 2000, 8000])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--precision", nargs="*", default=["mixed", "double"], choices=["mixed", "double"])
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}, median of {args.repeat}")
    heads = ["layout", "N", "precision"] + [f"{k} [ms]" for k in KERNELS] + [f"{k} / rpy" for k in KERNELS if k != "rpy"] + ["wall mixed error"]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for layout, plane, dim in (("monolayer", "xy", 2), ("ball", "xyz", 3)):
        for n in args.sizes:
            pos = lattice(n, layout, rng)
            if dim == 3:
                pos[:, 2] += 1.0 - pos[:, 2].min()  # above the slope
            radii = rng.uniform(0.9, 1.1, n)
            f = rng.normal(size=(n, dim))
            double = make_mobility(radii, dim, "rpy-wall", "numba", plane=plane, precision="double").apply(pos, f)
            mixed = make_mobility(radii, dim, "rpy-wall", "numba", plane=plane, precision="mixed").apply(pos, f)
            error = np.abs(mixed - double).max() / np.abs(double).max()
            for precision in args.precision:
                times = {}
                for kernel in KERNELS:
                    op = make_mobility(radii, dim, kernel, "numba", plane=plane, precision=precision)
                    op.apply(pos, f)  # compile
                    times[kernel] = statistics.median(times_of(lambda op=op: op.apply(pos, f), args.repeat))
                ratios = [f"{times[k] / times['rpy']:.2f}x" for k in KERNELS if k != "rpy"]
                row = [layout, str(n), precision] + [f"{1e3 * times[k]:.3g}" for k in KERNELS] + ratios + [f"{error:.1e}"]
                print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
