"""Why splitting the hydrodynamics by distance does not beat the stiff step (a study).

A multiple-time-step scheme would apply the near field (self + pairs closer than r_c) with the
contacts at every step and hold the far field ``u_far = M_far F`` fixed for an interval T.  That
lag is stable only if T < 2 / rho(M_far K), the spectral radius of the far part of the linearised
dynamics.  This script develops a circle (a_p = 5 mm, N = 500 by default) with explicit Euler, then
on that state computes, with dense matrices,

* rho(M K), rho(M_near K) and rho(M_far K) for several r_c, and the implied limits 2/rho;
* a direct test: the lagged-far-field scheme run from the developed state for several T,
  reporting the largest overlap (it explodes once T exceeds the limit).

    python benchmarks/far_field_stiffness.py [--n 500] [--t-dev 40000]
"""

from __future__ import annotations

import argparse

import numpy as np

from powdercloud import setups
from powdercloud.forces import contact_forces, contact_hessian_product
from powdercloud.mobility import mobility_matrix
from powdercloud.neighbors import pairs_within
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation


def dense_hessian(positions, radii, pairs, wall) -> np.ndarray:
    n, dim = positions.shape
    eye = np.eye(n * dim)
    return np.stack([contact_hessian_product(positions, radii, pairs, wall, e.reshape(n, dim)).ravel() for e in eye], axis=1)


def split(positions, radii, kernel, r_c):
    """Dense (ND x ND) mobility and its near part (self + pairs closer than r_c)."""
    n, dim = positions.shape
    m = mobility_matrix(positions, radii, kernel).reshape(n * dim, n * dim)
    r = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
    near_mask = np.repeat(np.repeat(r < r_c, dim, axis=0), dim, axis=1)
    return m, np.where(near_mask, m, 0.0)


def lagged_run(sim, positions, r_c, interval, t_run, dt):
    """Near field every step, far field refreshed every ``interval``; returns the largest overlap."""
    model = sim.model
    x = positions.copy()
    worst, t, since = 0.0, 0.0, np.inf
    u_far = None
    while t < t_run:
        pairs = pairs_within(x, model.contact_range + 0.5)
        f, ov = contact_forces(x, model.radii, pairs, model.wall)
        f += model.gravity
        if since >= interval:
            m, m_near = split(x, model.radii, model.kernel, r_c)
            u_far = ((m - m_near) @ f.ravel()).reshape(x.shape)
            since = 0.0
        else:
            _, m_near = split(x, model.radii, model.kernel, r_c)
        v = (m_near @ f.ravel()).reshape(x.shape) + u_far
        worst = max(worst, ov)
        if not np.isfinite(worst) or worst > 0.5:
            return float("inf")
        x += dt * v
        t += dt
        since += dt
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--t-dev", type=float, default=40_000.0, help="dimensionless time to develop the head")
    ap.add_argument("--cutoffs", type=float, nargs="*", default=[5.0, 10.0, 20.0])
    ap.add_argument("--intervals", type=float, nargs="*", default=[10.0, 20.0, 40.0, 80.0])
    ap.add_argument("--t-run", type=float, default=2000.0)
    args = ap.parse_args()
    params = PhysicalParams(a_p=5e-3)
    sim = Simulation(setups.circle(n=args.n, params=params, seed=3), params)
    sim.run(args.t_dev, args.t_dev)
    x = sim.positions.copy()
    pairs = pairs_within(x, sim.model.contact_range)
    k = dense_hessian(x, sim.model.radii, pairs, sim.model.wall)
    print(f"developed circle N={args.n} at t={args.t_dev:g}; contacts: {len(pairs)}")
    print("| r_c [a_p] | rho(M K) | rho(M_near K) | rho(M_far K) | 2/rho(M_far K) |")
    print("|---|---|---|---|---|")
    for r_c in args.cutoffs:
        m, m_near = split(x, sim.model.radii, sim.model.kernel, r_c)
        rho = [float(np.max(np.abs(np.linalg.eigvals(a @ k)))) for a in (m, m_near, m - m_near)]
        print(f"| {r_c:g} | {rho[0]:.4f} | {rho[1]:.4f} | {rho[2]:.4f} | {2 / rho[2]:.1f} |", flush=True)
    print()
    print(f"lagged far field from that state, dt = {sim.integrator.dt:g}, run {args.t_run:g}: largest overlap [a_p]")
    print("| r_c | " + " | ".join(f"T={T:g}" for T in args.intervals) + " |")
    print("|---|" + "---|" * len(args.intervals))
    for r_c in args.cutoffs[:2]:
        cells = [lagged_run(sim, x, r_c, T, args.t_run, sim.integrator.dt) for T in args.intervals]
        print(f"| {r_c:g} | " + " | ".join("unstable" if not np.isfinite(c) else f"{c:.4f}" for c in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
