"""Hydrodynamic mobility operators: velocities = M(positions, radii) . forces, dimensionless.

One interface, several kernels and back ends:

kernels
    ``"paper"``  the paper's Rotne-Prager form, Eq. (3c), with the source radius a_j (default);
    ``"rpy"``    the symmetric Rotne-Prager-Yamakawa tensor for unequal spheres with overlap branches;
    ``"none"``   Stokes drag only, F_i / (6 pi a_i): the paper's no-drag control.
back ends
    ``"numba"``  direct O(N^2) sum, compiled and threaded (default);
    ``"numpy"``  dense vectorised reference, for tests and small N.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .direct import direct_product
from .reference import mobility_matrix, reference_product

__all__ = ["KERNELS", "BACKENDS", "mobility_product", "mobility_matrix", "check_kernel"]

KERNELS: tuple[str, ...] = ("paper", "rpy", "none")
BACKENDS = {"numba": direct_product, "numpy": reference_product}


def check_kernel(kernel: str) -> str:
    """Return ``kernel`` if it is known, else raise a ValueError that lists the choices."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown hydrodynamic kernel {kernel!r}; choose one of {', '.join(KERNELS)}")
    return kernel


def mobility_product(
    positions: ArrayLike,
    radii: ArrayLike,
    forces: ArrayLike,
    kernel: str = "paper",
    backend: str = "numba",
) -> NDArray[np.float64]:
    """Particle velocities induced by given forces through the fluid (paper Eqs. 4 and 8-9).

    ``v_i = F_i / (6 pi a_i) + sum_{j != i} (1/8 pi) J(r_i - r_j) . F_j`` in the dimensionless units of
    §4.4 (lengths in a_p, forces in k_n a_p, velocities in k_n / mu).

    Parameters
    ----------
    positions : array_like, shape (N, 2) or (N, 3)
        Centres in units of a_p; (N, 2) is a monolayer, its two coordinates a plane of 3D space.
    radii : array_like, shape (N,)
        Radii in units of a_p, positive.
    forces : array_like, same shape as ``positions``
        Force on each particle in units of k_n a_p.
    kernel : {"paper", "rpy", "none"}
        Pair tensor; see the module docstring.
    backend : {"numba", "numpy"}
        Implementation.

    Returns
    -------
    ndarray, shape (N, D)
        Velocities in units of k_n / mu.
    """
    check_kernel(kernel)
    if backend not in BACKENDS:
        raise ValueError(f"unknown mobility back end {backend!r}; choose one of {', '.join(BACKENDS)}")
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    a = np.ascontiguousarray(radii, dtype=np.float64)
    f = np.ascontiguousarray(forces, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {pos.shape}")
    if f.shape != pos.shape:
        raise ValueError(f"forces must have the shape of positions {pos.shape}, got {f.shape}")
    if a.shape != (pos.shape[0],):
        raise ValueError(f"radii must have shape ({pos.shape[0]},), got {a.shape}")
    if not np.all(a > 0):
        raise ValueError("radii must all be positive")
    return BACKENDS[backend](pos, a, f, kernel)
