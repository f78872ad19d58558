"""The model's velocity field: forces (Eqs. 1-2) through the mobility (Eqs. 3-4), dimensionless.

A :class:`Model` binds what does not change during a run (radii, gravity, kernel, wall, external
forces) and evaluates ``v = M(r) . (F^g + F^r(r) + F^ext(r, t))`` for given positions and time (the
external forces of :mod:`powdercloud.external`, none by default).  It is what the integrators integrate, through
their protocol :class:`powdercloud.integrators.dynamics.Dynamics` (velocities, overlaps, contacts and
the stiffness product ``M K u`` of the spectral estimate).  Units are those of paper §4.4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import rows_at
from .external import ExternalForces, Force
from .forces import contact_forces, contact_hessian_product, gravity_forces, in_contact, max_overlap
from .friction import SlopeFriction
from .method import Method
from .mobility import MobilityOperator, make_mobility
from .neighbors import pairs_within
from .params import PhysicalParams
from .state import Configuration

__all__ = ["Model", "model_velocities"]


@dataclass(frozen=True)
class Model:
    """Everything fixed during a run: particles' radii, their weight, the wall and the mobility operator.

    Implements :class:`~powdercloud.integrators.dynamics.Dynamics`.

    Attributes
    ----------
    radii : ndarray, shape (N,)
        Radii in units of a_p.
    gravity : ndarray, shape (N, D)
        Buoyant weight of each particle in units of k_n a_p (Eq. 11).
    wall : bool
        Whether the slope (last coordinate = 0) repels.
    mobility : MobilityOperator
        The hydrodynamic operator, prepared for these radii (kernel and back end).
    external : ExternalForces or None
        Extra forces (:mod:`powdercloud.external`), converted to these units; None: none.
    friction : SlopeFriction or None
        The slope's Coulomb friction (:mod:`powdercloud.friction`); None: the paper's frictionless slope.
    """

    radii: NDArray[np.float64]
    gravity: NDArray[np.float64]
    wall: bool
    mobility: MobilityOperator
    external: ExternalForces | None = None
    friction: SlopeFriction | None = None
    _last_subset: list = field(default_factory=list, init=False, repr=False, compare=False)
    """[indices, operator] of the last subset the stiffness product took: contact sets often repeat
    from one step to the next, and the operator of a subset is prepared once."""

    @classmethod
    def for_configuration(cls, config: Configuration, params: PhysicalParams, method: Method | None = None, forces: Sequence[Force] = ()) -> Model:
        """The model of ``config`` with the parameters ``params``, the kernel and mobility back end
        (with its options) of ``method`` (default :class:`~powdercloud.method.Method`) and the external
        ``forces`` (:class:`~powdercloud.external.Force`, in SI; none by default)."""
        method = method or Method()
        radii = np.ascontiguousarray(config.radii)
        gravity = gravity_forces(radii, params.gamma, config.plane, params.theta)
        mobility = make_mobility(radii, config.geometry.dim, method.kernel, method.backend, plane=config.plane, **method.backend_options)
        external = ExternalForces(forces, params, config.plane) if forces else None
        friction = None
        if params.slope_friction > 0:
            weight = params.gamma * 4.0 / 3.0 * np.pi * radii**3
            friction = SlopeFriction.for_plane(params.slope_friction, config.plane, radii, weight, params.theta)
        return cls(radii, gravity, config.wall, mobility, external, friction)

    @property
    def kernel(self) -> str:
        """Name of the hydrodynamic kernel."""
        return self.mobility.kernel.name

    @cached_property
    def contact_range(self) -> float:
        """Largest centre distance at which two particles touch (units of a_p)."""
        return 2.0 * float(self.radii.max())

    @property
    def shape(self) -> tuple[int, int]:
        """``(N, D)``: the shape of positions, velocities and forces."""
        return self.gravity.shape

    @cached_property
    def max_weight(self) -> float:
        """Largest buoyant weight of a particle [k_n a_p] (the overlap it makes against one spring [a_p])."""
        return float(np.linalg.norm(self.gravity, axis=1).max())

    def forces(self, positions: NDArray[np.float64], pairs: NDArray[np.int64], time: float = 0.0) -> tuple[NDArray[np.float64], float]:
        """Total force F^{g+r+ext} on each particle at ``time`` [mu a_p / k_n] (units of k_n a_p), less the
        slope's friction where it has any, and the largest overlap (units of a_p).

        ``pairs`` must contain every touching pair (a Verlet list of range >= :attr:`contact_range`).
        """
        repulsion, overlap = contact_forces(positions, self.radii, pairs, self.wall)
        repulsion += self.gravity
        if self.external is not None:
            repulsion += self.external.forces_on(positions, self.radii, time)
        if self.friction is not None:
            self.friction.apply(positions, repulsion)
        return repulsion, overlap

    def velocities(
        self, positions: NDArray[np.float64], pairs: NDArray[np.int64], time: float = 0.0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """Velocities (Eq. 8) at ``time`` [mu a_p / k_n], the forces that drive them, and the largest overlap."""
        forces, overlap = self.forces(positions, pairs, time)
        return self.mobility.apply(positions, forces), forces, overlap

    def max_overlap(self, positions: NDArray[np.float64], pairs: NDArray[np.int64]) -> float:
        """Largest overlap at ``positions``, between particles or with the slope [a_p]."""
        return max_overlap(positions, self.radii, pairs, self.wall)

    def in_contact(self, positions: NDArray[np.float64], pairs: NDArray[np.int64], time: float = 0.0) -> NDArray[np.bool_]:
        """Mask of the particles that touch another one or the slope (:func:`~powdercloud.forces.in_contact`),
        or that a stiff external force pushes at ``time`` [mu a_p / k_n]."""
        mask = in_contact(positions, self.radii, pairs, self.wall)
        if self.external is not None:
            pushed = self.external.touching(positions, self.radii, time)
            if pushed is not None:
                mask |= pushed
        return mask

    def slope_gaps(self, positions: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """``z_i - a_i`` [a_p], the gap between each particle and the slope; None where no slope repels."""
        return positions[:, -1] - self.radii if self.wall else None

    def stiffness_product(
        self,
        positions: NDArray[np.float64],
        pairs: NDArray[np.int64],
        u: NDArray[np.float64],
        subset: NDArray[np.int64] | None = None,
        time: float = 0.0,
    ) -> NDArray[np.float64]:
        """``M K u``: the contact Hessian's product (:func:`~powdercloud.forces.contact_hessian_product`),
        with the stiff external forces' at ``time`` [mu a_p / k_n], through the mobility; with ``subset``
        (indices holding every particle in contact) through the mobility of the subset alone,
        ``M_CC (K u)_C`` there and zero elsewhere."""
        ku = contact_hessian_product(positions, self.radii, pairs, self.wall, u)
        if self.external is not None:
            ku += self.external.stiffness_product(positions, self.radii, time, u)
        if subset is None:
            return self.mobility.apply(positions, ku)
        on_subset = self._subset_operator(subset).apply(np.take(positions, subset, axis=0), np.take(ku, subset, axis=0))
        return rows_at(on_subset, subset, len(u))

    def _subset_operator(self, subset: NDArray[np.int64]) -> MobilityOperator:
        """The mobility of the particles ``subset`` alone (the same one as last time if the subset is)."""
        last = self._last_subset
        if not (last and np.array_equal(last[0], subset)):
            last[:] = [np.array(subset, copy=True), self.mobility.subset(subset)]
        return last[1]


def model_velocities(
    positions: ArrayLike, radii: ArrayLike, params: PhysicalParams, plane: str, method: Method | None = None, forces: Sequence[Force] = ()
) -> NDArray[np.float64]:
    """The model's particle velocities at one instant (t = 0): gravity, contacts and external forces
    computed, then Eq. (8).

    Parameters
    ----------
    positions : array_like, shape (N, 2) or (N, 3)
        Centres in units of a_p, in the coordinates of ``plane``.
    radii : array_like, shape (N,)
        Radii in units of a_p.
    params : PhysicalParams
        Gives gamma and the incline angle.
    plane : {"xy", "xz", "xyz", "free"}
        "xz" and "xyz" include the slope z = 0 as a wall.
    method : Method, optional
        Its kernel and mobility back end (default :class:`~powdercloud.method.Method`).
    forces : sequence of Force, optional
        External forces (:mod:`powdercloud.external`), evaluated at t = 0.

    Returns
    -------
    ndarray, shape (N, D)
        Velocities in units of k_n / mu (multiply by ``params.velocity_unit`` for m/s).
    """
    config = Configuration(np.ascontiguousarray(positions, dtype=np.float64), np.asarray(radii, dtype=np.float64), plane)
    model = Model.for_configuration(config, params, method, forces)
    pairs = pairs_within(config.positions, model.contact_range)
    return model.velocities(config.positions, pairs)[0]
