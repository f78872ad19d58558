"""Linear stability of explicit stepping: the largest rate lambda_max of the linearised dynamics.

Near a state, dr/dt = M(r) F(r) linearises to d(dr)/dt = -M K dr with K the Hessian of the contact
energy (the weak dependence of M on r multiplies the small forces and is dropped).  Explicit Euler
is stable for dt < 2 / lambda_max(M K).  M is symmetric positive definite for the RPY kernel and
K is symmetric, so M K has real eigenvalues; lambda_max is found by power iteration with the fast
mobility product, O(N^2) per iteration, through the model's :meth:`~.dynamics.Dynamics.stiffness_product`
(the Hessian product itself is :func:`powdercloud.forces.contact_hessian_product`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .dynamics import Dynamics

__all__ = ["max_rate"]


def max_rate(model: Dynamics, positions: NDArray[np.float64], pairs: NDArray[np.int64], iterations: int = 200, seed: int = 0) -> float:
    """Largest eigenvalue of M K at ``positions``, by power iteration.

    Parameters
    ----------
    model : Dynamics
        The model (its :meth:`~.dynamics.Dynamics.stiffness_product`).
    positions : ndarray, shape (N, D)
        Centres [a_p].
    pairs : ndarray of int, shape (P, 2)
        Candidate pairs containing every touching one.
    iterations : int
        Most products.
    seed : int
        Seed of the first vector.

    Returns
    -------
    float
        lambda_max [k_n / (mu a_p)]; 0 when nothing touches.
    """
    rng = np.random.default_rng(seed)
    u = rng.normal(size=positions.shape)
    lam = 0.0
    for _ in range(iterations):
        w = model.stiffness_product(positions, pairs, u)
        norm = float(np.linalg.norm(w))
        if norm == 0.0:
            return 0.0
        lam_new = float(np.vdot(u, w) / np.vdot(u, u))
        u = w / norm
        if abs(lam_new - lam) < 1e-6 * abs(lam_new):
            return lam_new
        lam = lam_new
    return lam
