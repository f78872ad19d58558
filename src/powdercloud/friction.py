"""Coulomb friction of the slope contact (beyond the paper, whose slope is a frictionless spring).

A particle that touches the slope carries a normal load ``N_i`` on it, and the slope resists the
force that pushes the particle along it, ``F_t`` (its weight's component down the slope, the
contact springs of its neighbours, external forces), up to ``mu N_i`` (Amontons–Coulomb, coefficient
``mu``): the force that reaches the mobility is ``F_t' = F_t max(0, 1 - mu N_i / |F_t|)``, so a
particle whose load along the slope is below ``mu N_i`` stays where it is (static friction) and one
above it is driven by ``|F_t| - mu N_i`` (sliding, kinetic friction of the same coefficient). The
normal load is

* in the plane of the slope (``xy``), where the monolayer rests on it: the normal part of the buoyant
  weight, ``W_i cos(theta)``;
* with the slope as a wall (``xz``, ``xyz``): the slope's spring, ``k_n (a_i - z_i)`` where it
  touches (in the model's units, ``a_i - z_i``), which carries the weight of the particles above too.

A lone sphere on a slope of angle ``theta`` thus slides at ``1 - mu / tan(theta)`` of its
frictionless speed, and rests for ``mu >= tan(theta)``. Our reading and its limits (docs/model.md,
"Friction of the slope contact"): the law acts on the forces the particle carries, not on the drag
of the flow its neighbours make, and the spectral estimate of the RKC step keeps the frictionless
contact Hessian (the friction's Jacobian shrinks the tangential part and couples it to the normal
load one way only, so it does not enlarge the local eigenvalues).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .state import get_plane

__all__ = ["SlopeFriction"]


@dataclass(frozen=True)
class SlopeFriction:
    """The slope's Coulomb friction on one run's particles (module docstring).

    Attributes
    ----------
    coefficient : float
        The friction coefficient mu, > 0.
    along : int
        How many leading coordinates lie along the slope (2 in ``xy`` and ``xyz``, 1 in ``xz``).
    radii : ndarray, shape (N,)
        Radii in units of a_p.
    load : ndarray, shape (N,), or None
        The fixed normal loads [k_n a_p] in the plane of the slope; None: from the slope's spring.
    """

    coefficient: float
    along: int
    radii: NDArray[np.float64]
    load: NDArray[np.float64] | None = None

    @classmethod
    def for_plane(cls, coefficient: float, plane: str, radii: NDArray[np.float64], weight: NDArray[np.float64], theta: float) -> SlopeFriction:
        """The friction of particles with ``radii`` [a_p] and buoyant weights ``weight`` [k_n a_p] in
        ``plane`` on a slope of angle ``theta`` [rad].

        Raises
        ------
        ValueError
            If the coefficient is negative or not finite, or the plane has no slope to rub on.
        """
        coefficient = float(coefficient)
        if not (math.isfinite(coefficient) and coefficient > 0):
            raise ValueError(f"the slope's friction coefficient must be a positive number, got {coefficient!r}")
        geometry = get_plane(plane)
        if plane == "xy":
            return cls(coefficient, 2, radii, np.asarray(weight, dtype=np.float64) * math.cos(theta))
        if not geometry.wall:
            raise ValueError(f"plane {plane!r} has no slope for the particles to rub on; slope friction needs plane xy, xz or xyz")
        return cls(coefficient, len(geometry.axes) - 1, radii)

    def loads(self, positions: NDArray[np.float64]) -> NDArray[np.float64]:
        """The normal load of each particle on the slope [k_n a_p] at ``positions`` [a_p]."""
        if self.load is not None:
            return self.load
        return np.maximum(self.radii - positions[:, -1], 0.0)

    def apply(self, positions: NDArray[np.float64], forces: NDArray[np.float64]) -> NDArray[np.float64]:
        """``forces`` [k_n a_p] with the friction taken off their components along the slope, in place
        (and returned)."""
        along = forces[:, : self.along]
        size = np.sqrt(np.einsum("ij,ij->i", along, along))
        limit = self.coefficient * self.loads(positions)
        keep = np.where(size > limit, 1.0 - limit / np.where(size > 0.0, size, 1.0), 0.0)
        along *= keep[:, None]
        return forces
