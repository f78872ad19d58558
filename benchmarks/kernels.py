"""The hydrodynamic kernels' cost side by side: one mobility product of each at the same particles.

    python benchmarks/kernels.py [--sizes 500 2000 8000] [--repeat 5]

Kernels ``paper``, ``rpy`` and ``none`` through the direct numba sum, ``rpy-wall`` through its own
direct sum (mobility/wall.py), on the monolayer of benchmarks/scaling.py resting on the slope
(plane "xy") and on the 3D ball of that script above it (lifted clear of the slope), with the
machine's numba threads.  Prints best-of-``--repeat`` times and each kernel's cost relative to the
paper's; run on an idle machine.
"""

from __future__ import annotations

import argparse
import os

import numba
import numpy as np
from scaling import best, lattice

from powdercloud.mobility import make_mobility

KERNELS = ("paper", "rpy", "none", "rpy-wall")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 2000, 8000])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}")
    heads = ["layout", "N"] + [f"{k} [ms]" for k in KERNELS] + [f"{k} / paper" for k in KERNELS[1:]]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for layout, plane, dim in (("monolayer", "xy", 2), ("ball", "xyz", 3)):
        for n in args.sizes:
            pos = lattice(n, layout, rng)
            if dim == 3:
                pos[:, 2] += 1.0 - pos[:, 2].min()  # above the slope
            radii = rng.uniform(0.9, 1.1, n)
            f = rng.normal(size=(n, dim))
            times = {}
            for kernel in KERNELS:
                op = make_mobility(radii, dim, kernel, "numba", plane=plane, precision="double")
                op.apply(pos, f)  # compile
                times[kernel] = best(lambda: op.apply(pos, f), args.repeat)
            row = [layout, str(n)] + [f"{1e3 * times[k]:.3g}" for k in KERNELS] + [f"{times[k] / times['paper']:.1f}x" for k in KERNELS[1:]]
            print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
