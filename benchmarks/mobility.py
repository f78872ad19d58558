"""Mobility and full-velocity throughput: numba back end vs NumPy reference vs PyStokes, side by side.

For N = 500, 2000, 8000 monodisperse spheres (radius 1) packed at area fraction 0.4 in a monolayer
(the paper's set-up) and at volume fraction 0.2 in a 3D ball, times in the same run:

* ``full``     powdercloud's full velocity evaluation (neighbour list, contacts, gravity, paper kernel),
  in float64 and in mixed precision (``precision = "mixed"``);
* ``numba``    the mobility product alone (paper kernel), our production back end;
* ``numpy``    the vectorised NumPy reference product;
* ``pystokes`` ``pystokes.unbounded.Rbm.mobilityTT`` on the same particles (3D, single radius; the
  monolayer is placed at z = 0), install with ``pip install -e .[bench]``.

and prints a Markdown table of best-of-k times, directed pair interactions per second, N(N-1)/t,
and speed ratios.  The RPY kernel is checked against PyStokes on the same particles (their mobility
is the equal-radius RPY tensor).  Run on an idle machine:

    python benchmarks/mobility.py [--sizes 500 2000 8000] [--repeat 25]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np

from powdercloud.mobility import make_mobility, mobility_product
from powdercloud.model import Model
from powdercloud.neighbors import VerletList
from powdercloud.setups import random_packing

try:
    from pystokes.unbounded import Rbm
except ImportError:  # optional extra
    Rbm = None


def best_time(fn, repeat: int, budget: float = 20.0) -> float:
    """Best wall time of ``fn()`` over ``repeat`` calls (fewer if they exceed ``budget`` seconds)."""
    fn()  # warm-up (compilation, caches)
    best, spent = float("inf"), 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best, spent = min(best, dt), spent + dt
        if spent > budget:
            break
    return best


def packing(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """N unit spheres: a disk at area fraction 0.4 (dim 2) or a ball at volume fraction 0.2 (dim 3)."""
    radii = np.ones(n)
    rad = np.sqrt(n / 0.4) if dim == 2 else (n / 0.2) ** (1 / 3)  # N a^D / R^D = fraction
    pos = random_packing(lambda p: np.einsum("ij,ij->i", p, p) <= rad**2, np.full(dim, -rad), np.full(dim, rad), radii, rng)
    return pos


def full_evaluation(pos: np.ndarray, model: Model):
    """The full velocity evaluation of ``model`` at ``pos``, as the integrators call it (with its Verlet list)."""
    verlet = VerletList(model.contact_range, 0.5)
    return lambda: model.velocities(pos, verlet.update(pos))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 2000, 8000])
    ap.add_argument("--repeat", type=int, default=25)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}")
    print(f"numpy {np.__version__}, numba {numba.__version__}, pystokes {'installed' if Rbm else 'NOT installed'}")
    print()
    print(
        "| layout | N | full [ms] | full mixed [ms] | numba [ms] | numpy [ms] | pystokes [ms] | numba pairs/s | numpy/numba | "
        "pystokes/full | pystokes/full mixed | pystokes/numba | RPY vs PyStokes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for dim, layout in ((2, "monolayer"), (3, "3D ball")):
        for n in args.sizes:
            pos = packing(n, dim, rng)
            radii = np.ones(n)
            forces = rng.normal(size=(n, dim))
            gravity = np.zeros((n, dim))
            gravity[:, 0] = 1e-3
            direct = make_mobility(radii, dim, "paper", "numba", precision="double")
            dense = make_mobility(radii, dim, "paper", "numpy")
            t_full, t_mixed = (
                best_time(full_evaluation(pos, Model(radii, gravity, wall=False, mobility=mobility)), args.repeat)
                for mobility in (direct, make_mobility(radii, dim, "paper", "numba", precision="mixed"))
            )
            t_numba = best_time(lambda: direct.apply(pos, forces), args.repeat)
            t_numpy = best_time(lambda: dense.apply(pos, forces), max(1, args.repeat // 3))
            t_ps, agree = float("nan"), float("nan")
            if Rbm is not None:
                pos3 = np.zeros((n, 3))
                pos3[:, :dim] = pos
                f3 = np.zeros((n, 3))
                f3[:, :dim] = forces
                r_flat = np.ascontiguousarray(pos3.T).ravel()
                f_flat = np.ascontiguousarray(f3.T).ravel()
                rbm = Rbm(radius=1.0, particles=n, viscosity=1.0)

                def ps() -> np.ndarray:
                    v = np.zeros(3 * n)
                    rbm.mobilityTT(v, r_flat, f_flat)
                    return v

                t_ps = best_time(ps, max(1, args.repeat // 2))
                v_ps = ps().reshape(3, n).T[:, :dim]
                v_ours = mobility_product(pos, radii, forces, "rpy")
                agree = float(np.abs(v_ps - v_ours).max() / np.abs(v_ours).max())
            rate = n * (n - 1) / t_numba
            print(
                f"| {layout} | {n} | {t_full * 1e3:.3f} | {t_mixed * 1e3:.3f} | {t_numba * 1e3:.3f} | {t_numpy * 1e3:.1f} | "
                f"{t_ps * 1e3:.1f} | {rate:.3g} | {t_numpy / t_numba:.0f}x | {t_ps / t_full:.1f}x | {t_ps / t_mixed:.1f}x | "
                f"{t_ps / t_numba:.1f}x | {agree:.1e} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
