"""Hydrodynamic mobility operators: velocities = M(positions, radii) . forces, dimensionless.

Kernels (:mod:`.kernels`, :data:`KERNELS`):

==================  ===============================================================================
``"paper"``         the paper's Rotne-Prager form, Eq. (3c), with the source radius a_j (default)
``"rpy"``           the symmetric Rotne-Prager-Yamakawa tensor for unequal spheres with overlap branches
``"none"``          Stokes drag only, F_i / (6 pi a_i): the paper's no-drag control
``"rpy-wall"``      RPY corrected for the no-slip slope, which it needs the plane for (:mod:`.wall`)
``"rpy-wall-lub"``  rpy-wall with the exact near-wall self-mobilities, its pairs damped (:mod:`.wall_lub`)
==================  ===============================================================================

Back ends (:mod:`.registry`, :data:`BACKENDS`; the interface :mod:`.base`):

==============  ===================================================================================
``"numba"``     direct O(N^2) sum, compiled and threaded, float64 or mixed precision (:mod:`.direct`;
                ``rpy-wall``: :mod:`.wall`, ``rpy-wall-lub``: :mod:`.wall_lub`)
``"numpy"``     dense vectorised reference, for tests and small N (:mod:`.reference`)
``"fmm"``       fast multipole method (fmm3dpy), O(N), a requested tolerance (:mod:`.fmm`)
``"jax"``       jit-compiled tiled pair sum in JAX, CPU or GPU (:mod:`.jaxback`)
``"auto"``      numba below a measured crossover N, fmm above it (:mod:`.auto`; the runs' default;
                the wall kernels: :mod:`.wall`, :mod:`.wall_lub`)
==============  ===================================================================================

A run prepares one :class:`MobilityOperator` (:func:`make_mobility`) and applies it at every
evaluation; :func:`mobility_product` is the one-off convenience.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import MobilityOperator
from .kernels import FREE_SPACE_KERNELS, KERNELS, Kernel, free_space_kernel, get_kernel
from .reference import mobility_matrix
from .registry import BACKENDS, DEFAULT_BACKEND, backend_class, backend_option_names, make_mobility, resolved_options

__all__ = [
    "KERNELS",
    "FREE_SPACE_KERNELS",
    "BACKENDS",
    "DEFAULT_BACKEND",
    "Kernel",
    "MobilityOperator",
    "get_kernel",
    "free_space_kernel",
    "backend_class",
    "backend_option_names",
    "make_mobility",
    "resolved_options",
    "mobility_product",
    "mobility_product_si",
    "mobility_matrix",
]


def mobility_product(
    positions: ArrayLike, radii: ArrayLike, forces: ArrayLike, kernel: str = "paper", backend: str = DEFAULT_BACKEND, **options: Any
) -> NDArray[np.float64]:
    """Particle velocities induced by given forces through the fluid (paper Eqs. 4 and 8-9).

    ``v_i = F_i / (6 pi a_i) + sum_{j != i} (1/8 pi) J(r_i - r_j) . F_j`` in the dimensionless units of
    §4.4 (lengths in a_p, forces in k_n a_p, velocities in k_n / mu).  Prepares an operator for one
    product; a run prepares it once (:func:`make_mobility`).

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
    backend : str
        Implementation (:data:`BACKENDS`).
    **options
        Its options, e.g. ``precision="double"`` for ``numba``.

    Returns
    -------
    ndarray, shape (N, D)
        Velocities in units of k_n / mu.
    """
    free_space_kernel(kernel)
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {pos.shape}")
    a = np.asarray(radii, dtype=np.float64)
    if a.shape != (pos.shape[0],):
        raise ValueError(f"radii must have shape ({pos.shape[0]},), got {a.shape}")
    return make_mobility(a, pos.shape[1], kernel, backend, **options).apply(pos, forces)


def mobility_product_si(
    positions_m: ArrayLike,
    radii_m: ArrayLike,
    forces_n: ArrayLike,
    mu: float,
    kernel: str = "paper",
    plane: str | None = None,
    backend: str = DEFAULT_BACKEND,
    **options: Any,
) -> NDArray[np.float64]:
    """Particle velocities induced by given forces through a fluid of viscosity ``mu``, in SI.

    The same sum as :func:`mobility_product`, for users of PyStokes or libMobility who work in SI:
    ``v_i = F_i / (6 pi mu a_i) + sum_{j != i} (1/(8 pi mu)) J(r_i - r_j) . F_j`` (Eqs. 3-4) and its
    other kernels.  It is the dimensionless operator on lengths in units of the mean radius L:
    ``v = M~(r / L, a / L) F / (mu L)`` (the contact stiffness of the dimensionless units cancels).

    Parameters
    ----------
    positions_m : array_like, shape (N, 2) or (N, 3)
        Centres [m]; (N, 2) is a monolayer in ``plane`` (the slope's "xy" or the cross-section's "xz").
    radii_m : array_like, shape (N,)
        Radii [m], positive.
    forces_n : array_like, same shape as ``positions_m``
        Force on each particle [N].
    mu : float
        Dynamic viscosity of the fluid [Pa s], positive.
    kernel : str
        Any of :data:`KERNELS`; the wall kernels need ``plane`` (their wall is z = 0 there).
    plane : str, optional
        The coordinates' plane (:data:`powdercloud.state.PLANES`), which the wall kernels need.
    backend : str
        Implementation (:data:`BACKENDS`).
    **options
        Its options, e.g. ``precision="double"``.

    Returns
    -------
    ndarray, shape (N, D)
        Velocities [m/s].

    Raises
    ------
    ValueError
        For shapes that do not match, non-positive radii or viscosity, or a kernel the plane cannot take.
    """
    if not (np.isfinite(mu) and mu > 0):
        raise ValueError(f"mu must be a positive viscosity [Pa s], got {mu!r}")
    pos = np.asarray(positions_m, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3) [m], got {pos.shape}")
    a = np.asarray(radii_m, dtype=np.float64)
    if a.shape != (pos.shape[0],) or not np.all(a > 0):
        raise ValueError(f"radii must be {pos.shape[0]} positive lengths [m], got shape {a.shape}")
    f = np.asarray(forces_n, dtype=np.float64)
    if f.shape != pos.shape:
        raise ValueError(f"forces must have the shape of positions {pos.shape} [N], got {f.shape}")
    length = float(a.mean())
    op = make_mobility(a / length, pos.shape[1], kernel, backend, plane=plane, **options)
    return op.apply(pos / length, f) / (mu * length)
