"""Velocity-evaluation time against N for every mobility back end, side by side in one run.

    python benchmarks/scaling.py                              # N = 10^3 ... 10^6, monolayer
    python benchmarks/scaling.py --layout ball --sizes 1000 100000

Back ends: the direct numba sum in float64 and in mixed precision, the FMM (fmm3dpy; tolerances
1e-4 and 1e-6), and PyStokes's ``mobilityTT`` (RPY, float64; ``pip install -e .[bench]``) where it
is installed; the direct sums and PyStokes stop where they would take longer than ``--max-direct-s``
(PyStokes also above N = 10^4: its ``Rbm`` allocates a dense 3N x 3N matrix).
Each time is the best of ``--repeat`` calls of the prepared operator (the FMM: one call).  Errors are
against the direct float64 sum: over all particles up to 10^5, over 500 sampled particles above
(their velocities summed exactly in NumPy).  Then the full evaluation at N = 2000 (contacts,
gravity and the mobility), the exponent of the FMM's time from N = 10^5 (least squares in log-log),
and the N from which the FMM is faster than each direct sum: measured, and where the fitted laws
(c N^2 for the direct sums) cross.

Particles: unit spheres on a jittered triangular lattice at spacing 2.3 (a monolayer, area fraction
0.69 x (2/2.3)^2) or a jittered cubic one (a ball), with random forces.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numba
import numpy as np

from powdercloud.mobility import make_mobility
from powdercloud.model import Model
from powdercloud.neighbors import VerletList

try:  # pragma: no cover - optional peer
    from pystokes.unbounded import Rbm
except ImportError:  # pragma: no cover
    Rbm = None


PYSTOKES_MAX_N = 10_000
"""PyStokes's ``Rbm`` allocates a dense 3N x 3N matrix at construction (27 GiB at N = 20 000)."""


def lattice(n: int, layout: str, rng: np.random.Generator) -> np.ndarray:
    if layout == "monolayer":
        k = int(math.ceil(math.sqrt(n / 0.866))) + 1
        i, j = np.meshgrid(np.arange(k), np.arange(k))
        pts = np.column_stack([(i + 0.5 * (j % 2)).ravel(), (j * math.sqrt(3) / 2).ravel()]) * 2.3
    else:
        k = int(math.ceil(n ** (1 / 3))) + 1
        pts = np.stack(np.meshgrid(*[np.arange(k)] * 3), -1).reshape(-1, 3) * 2.3
    pts = pts[:n] - pts[:n].mean(axis=0)
    return pts + rng.uniform(-0.1, 0.1, pts.shape)


def times_of(fn, repeat: int) -> list[float]:
    """The wall times of ``repeat`` calls of ``fn`` [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def best(fn, repeat: int) -> float:
    """The shortest of ``repeat`` calls of ``fn`` [s]."""
    return min(times_of(fn, repeat))


def exact_rows(pos, radii, f, rows, kernel) -> np.ndarray:
    """Velocities of particles ``rows`` by direct NumPy summation over all sources (blocks of rows)."""
    from powdercloud.mobility.reference import pair_coefficients

    out = np.empty((len(rows), pos.shape[1]))
    for k, i in enumerate(rows):
        d = pos[i] - pos
        r = np.linalg.norm(d, axis=1)
        r[i] = np.inf
        a, b = pair_coefficients(r, radii[i], radii, kernel)
        a[i] = b[i] = 0.0
        out[k] = f[i] / (6 * np.pi * radii[i]) + (a[:, None] * f + (b * np.einsum("jk,jk->j", d, f))[:, None] * d).sum(axis=0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 5000, 10000, 20000, 50000, 100000, 200000, 500000, 1000000])
    ap.add_argument("--layout", choices=["monolayer", "ball"], default="monolayer")
    ap.add_argument("--kernel", default="paper")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-direct-s", type=float, default=20.0, help="skip a direct back end once a call exceeds this")
    ap.add_argument("--tolerances", type=float, nargs="*", default=[1e-4, 1e-6])
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    dim = 2 if args.layout == "monolayer" else 3
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}; "
        f"numpy {np.__version__}, numba {numba.__version__}; layout {args.layout}, kernel {args.kernel}; "
        f"pystokes {'installed' if Rbm else 'not installed'}"
    )
    print()
    heads = (
        ["N", "direct f64 [s]", "direct mixed [s]", "mixed err"]
        + [f"fmm {t:g} [s]" for t in args.tolerances]
        + [f"fmm {t:g} err" for t in args.tolerances]
        + ["pystokes [s]"]
    )
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    slow = {"double": False, "mixed": False, "pystokes": False}
    fmm_times: dict[float, list[tuple[int, float]]] = {t: [] for t in args.tolerances}
    direct_times: dict[str, list[tuple[int, float]]] = {"double": [], "mixed": []}
    for n in args.sizes:
        pos = lattice(n, args.layout, rng)
        radii = np.ones(n)
        f = rng.normal(size=(n, dim))
        row: dict[str, str] = {"N": str(n)}
        ref = None
        for prec in ("double", "mixed"):
            if slow[prec]:
                row[f"direct {'f64' if prec == 'double' else 'mixed'} [s]"] = "-"
                continue
            op = make_mobility(radii, dim, args.kernel, "numba", precision=prec)
            op.apply(pos, f)  # compile
            t = best(lambda: op.apply(pos, f), args.repeat if n <= 20000 else 1)
            v = op.apply(pos, f)
            direct_times[prec].append((n, t))
            if prec == "double":
                ref = v
            else:
                row["mixed err"] = f"{np.abs(v - ref).max() / np.abs(ref).max():.1e}" if ref is not None else "-"
            row[f"direct {'f64' if prec == 'double' else 'mixed'} [s]"] = f"{t:.3g}"
            slow[prec] = t > args.max_direct_s
        rows = None if ref is not None and n <= 100000 else rng.choice(n, size=min(n, 500), replace=False)
        exact = ref if rows is None else exact_rows(pos, radii, f, rows, args.kernel)
        for tol in args.tolerances:
            op = make_mobility(radii, dim, args.kernel, "fmm", tolerance=tol)
            t0 = time.perf_counter()
            v = op.apply(pos, f)
            t = time.perf_counter() - t0
            fmm_times[tol].append((n, t))
            got = v if rows is None else v[rows]
            row[f"fmm {tol:g} [s]"] = f"{t:.3g}"
            row[f"fmm {tol:g} err"] = f"{np.linalg.norm(got - exact) / np.linalg.norm(exact):.1e}"
        if Rbm is not None and not slow["pystokes"] and n <= PYSTOKES_MAX_N:
            pos3 = np.zeros((n, 3))
            pos3[:, :dim] = pos
            f3 = np.zeros((n, 3))
            f3[:, :dim] = f
            r_flat, f_flat = np.ascontiguousarray(pos3.T).ravel(), np.ascontiguousarray(f3.T).ravel()
            rbm = Rbm(radius=1.0, particles=n, viscosity=1.0)
            t = best(lambda: rbm.mobilityTT(np.zeros(3 * n), r_flat, f_flat), max(1, args.repeat // 2) if n <= 20000 else 1)
            row["pystokes [s]"] = f"{t:.3g}"
            slow["pystokes"] = t > args.max_direct_s
        print("| " + " | ".join(row.get(h, "-") for h in heads) + " |", flush=True)

    # the full evaluation at the paper's N, against PyStokes
    n = 2000
    pos = lattice(n, args.layout, rng)
    radii = np.ones(n)
    gravity = np.zeros((n, dim))
    gravity[:, 0] = 1e-3
    print()
    print("| full evaluation, N = 2000 | time [ms] | pystokes / it |")
    print("|---|---|---|")
    t_ps = math.nan
    if Rbm is not None:
        pos3 = np.zeros((n, 3))
        pos3[:, :dim] = pos
        r_flat, f_flat = np.ascontiguousarray(pos3.T).ravel(), np.ascontiguousarray(np.zeros((3, n))).ravel()
        rbm = Rbm(radius=1.0, particles=n, viscosity=1.0)
        t_ps = best(lambda: rbm.mobilityTT(np.zeros(3 * n), r_flat, f_flat), args.repeat)
    for prec in ("double", "mixed"):
        model = Model(radii, gravity, wall=False, mobility=make_mobility(radii, dim, args.kernel, "numba", precision=prec))
        verlet = VerletList(model.contact_range, 1.0)
        model.velocities(pos, verlet.update(pos))
        t = best(lambda: model.velocities(pos, verlet.update(pos)), 3 * args.repeat)
        print(f"| numba {prec} | {t * 1e3:.3f} | {t_ps / t:.1f}x |")
    if Rbm is not None:
        print(f"| pystokes mobilityTT (RPY only) | {t_ps * 1e3:.3f} | 1.0x |")

    # crossover and exponent
    print()
    for tol, pts in fmm_times.items():
        big = [(n, t) for n, t in pts if n >= 100_000] or pts[-4:]
        slope, log_a = np.polyfit(np.log([n for n, _ in big]), np.log([t for _, t in big]), 1)
        print(f"fmm {tol:g}: time ~ N^{slope:.2f} over N = {big[0][0]}..{big[-1][0]}")
        for prec, times in direct_times.items():
            measured = next((n for (n, t), (_, td) in zip(pts, times) if t < td), None)
            # the direct sum is N^2 exactly: its constant from the points above 10^4 (cache effects below)
            c = float(np.median([t / n**2 for n, t in times if n >= 10_000] or [t / n**2 for n, t in times]))
            fitted = (math.exp(log_a) / c) ** (1.0 / (2.0 - slope))
            print(
                f"    against the direct {prec} sum: faster from N = {measured or '(beyond the direct range)'} measured, "
                f"N = {fitted:.3g} where the fitted laws cross"
            )


if __name__ == "__main__":
    main()
