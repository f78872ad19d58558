"""Measure the explicit-Euler stability limit 2 / lambda_max(M K) on developed states of each set-up.

Runs each paper set-up (a_p = 5 mm, N = 2000 unless --n) with a small step, and at several times
computes lambda_max of the linearised dynamics by power iteration (powdercloud.integrators.stability).
Prints a table; the defaults in powdercloud.integrators.euler.STABLE_DT come from it.

    python benchmarks/stability.py [--n 2000] [--t-end 150000] [--dt 4]
"""

from __future__ import annotations

import argparse

from powdercloud import facts, setups
from powdercloud.integrators.stability import max_rate
from powdercloud.method import Method
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=facts.N)
    ap.add_argument("--a-p-mm", type=float, default=5.0)
    ap.add_argument("--t-end", type=float, default=150_000.0, help="dimensionless run length")
    ap.add_argument("--dt", type=float, default=4.0, help="dimensionless step of the probe runs")
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--setups", nargs="*", default=list(setups.SETUPS))
    ap.add_argument("--kernel", default="paper")
    args = ap.parse_args()
    params = PhysicalParams(a_p=args.a_p_mm * 1e-3)
    print(f"{'set-up':10s} {'t':>10s} {'max overlap':>12s} {'lambda_max':>11s} {'2/lambda':>9s}")
    for name in args.setups:
        sim = Simulation(
            setups.make_setup(name, n=args.n, params=params, seed=1), params, Method(kernel=args.kernel, dt_s=args.dt * params.time_unit)
        )
        worst = 0.0

        def probe(frame) -> None:
            nonlocal worst
            pairs = sim.integrator.contacts.update(frame.positions)
            lam = max_rate(sim.model, frame.positions, pairs)
            worst = max(worst, lam)
            limit = 2 / lam if lam > 0 else float("inf")
            print(f"{name:10s} {frame.time:10.0f} {frame.max_overlap:12.4f} {lam:11.4f} {limit:9.2f}", flush=True)

        sim.run(args.t_end, args.t_end / args.frames, writers=[probe])
        print(f"{name:10s} {'worst':>10s} {'':12s} {worst:11.4f} {2 / worst:9.2f}")


if __name__ == "__main__":
    main()
